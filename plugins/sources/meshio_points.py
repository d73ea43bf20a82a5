"""Packing source ``meshio``: grain centres from any point cloud that meshio reads.

Meant for VTK legacy (``.vtk``) and VTK XML (``.vtu``) particle files, as LIGGGHTS, Yade,
MercuryDPM's data2pvd and ParaView write them; other meshio formats work the same way. Each
point is a grain; its radius comes from a point-data array (``radius``, default: the first of
``radius``, ``Radius``, ``radii``, ``r``; or a ``diameter`` array, halved). When the file also
has line cells (VTK_LINE), each line joins two touching grains and becomes a contact; with
``force`` naming a cell-data array of those lines, its first two components are the force on
the line's first point. The plane (``xy``, ``xz`` or ``yz``) picks the two coordinates kept;
the third goes through the one planarity check (:mod:`._planar`: a 3D cloud is refused with
its spread, or cut to ``slab``). Grain k is point k of the file; its id is the ``id`` point
data when there is one (LIGGGHTS writes it), else k.

LIGGGHTS' ``dump custom/vtk`` writes legacy POLYDATA to a ``.vtk`` name, which meshio does not
read, and an unstructured grid to a ``.vtu`` name, which it does: dump to ``.vtu``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np

from workbench import Context, PackingSource, hookimpl
from workbench.grains.packing import Packing

from ._planar import SlabParams, planar
from ._text import fail, first_of_pairs

_RADIUS_NAMES = ("radius", "Radius", "radii", "r")
_DIAMETER_NAMES = ("diameter", "Diameter", "d")
_PLANES = {"xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}
#: extensions meshio knows that are too generic to claim without looking inside
_AMBIGUOUS = {".dat", ".txt", ".csv", ".data", ".xml", ".dato", ".dato.gz"}


class MeshioParams(SlabParams):
    file: str
    radius: str | None = None
    diameter: str | None = None
    plane: Literal["xy", "xz", "yz"] = "xy"
    contacts_from_lines: bool = True
    force: str | None = None
    box: list[float] | None = None
    mu: float | None = None


def _sniff(path: Path) -> str | None:
    try:
        with open(path, "rb") as fh:
            raw = fh.read(4096)
    except OSError:
        return None
    if raw.startswith(b"# vtk DataFile Version"):
        return "vtk"
    if b"<VTKFile" in raw and b'type="UnstructuredGrid"' in raw:
        return "vtu"
    return None


class MeshioSource(PackingSource):
    """Point clouds read with meshio: centres, radii from point data, contacts from lines."""

    name = "meshio"
    description = "particle centres from a meshio point cloud (VTK, VTU), radius from point data"
    Params = MeshioParams
    file_key = "file"
    contacts_key = None
    generic = False

    @classmethod
    def can_open(cls, path: Path) -> bool:
        if _sniff(path) is not None:
            return True
        import meshio

        suffix = "".join(Path(path).suffixes[-2:]).lower()
        ext = suffix if suffix in meshio.extension_to_filetypes else Path(path).suffix.lower()
        return (ext in meshio.extension_to_filetypes and ext not in _AMBIGUOUS
                and ext not in (".vtk", ".vtu"))   # these two were sniffed above

    def load(self, params: MeshioParams, context: Context) -> Packing:
        import meshio

        path = context.resolve(params.file)
        if not path.is_file():
            raise fail(path, "file not found")
        with open(path, "rb") as fh:
            head = fh.read(4096)
        if b"DATASET POLYDATA" in head or b'type="PolyData"' in head:
            raise fail(path, "VTK PolyData (legacy POLYDATA or .vtp) is not read by meshio; "
                             "write the particles as an XML unstructured grid (.vtu): LIGGGHTS "
                             "dump custom/vtk with a .vtu file name (to a .vtk name it writes "
                             "this POLYDATA), YADE VTKRecorder's spheres .vtu")
        try:
            mesh = meshio.read(path)
        except (Exception, SystemExit) as exc:  # meshio raises many kinds (and may exit)
            raise fail(path, f"meshio cannot read it ({type(exc).__name__}: {exc}); expected a "
                             "point cloud in a format meshio reads (VTK, VTU, ...)") from None
        pts = np.asarray(mesh.points, dtype=float)
        if pts.ndim != 2 or len(pts) == 0:
            raise fail(path, "the file has no points, expected one point per grain")
        a, b = _PLANES[params.plane]
        if max(a, b) >= pts.shape[1]:
            raise fail(path, f"plane = {params.plane!r} needs 3D points, the file has "
                             f"{pts.shape[1]} coordinates")
        centers = pts[:, [a, b]]
        radii = self._radii(mesh, params, path, len(pts))
        ids = np.asarray(mesh.point_data.get("id", np.arange(len(pts)))).reshape(-1)
        prov = {"file": str(path), "source": self.name, "plane": params.plane,
                "ids": ids.astype(np.int64) if ids.shape == (len(pts),) else np.arange(len(pts))}
        fields: dict = {}
        if params.contacts_from_lines:
            fields = self._lines(mesh, params, path, len(pts))
        out = pts[:, 3 - a - b] if pts.shape[1] > 2 else None
        return planar(Packing(centers=centers, radii=radii,
                              box=tuple(params.box) if params.box else None, mu=params.mu,
                              provenance=prov, **fields), out, params, "xyz"[3 - a - b])

    @staticmethod
    def _radii(mesh, params: MeshioParams, path: Path, n: int) -> np.ndarray | None:
        data = mesh.point_data
        arrays = ", ".join(data) or "none"
        if params.radius is not None and params.diameter is not None:
            raise fail(path, "give radius or diameter, not both")
        name, scale = params.radius, 1.0
        if params.diameter is not None:
            name, scale = params.diameter, 0.5
        if name is None:
            name = next((k for k in _RADIUS_NAMES if k in data), None)
            if name is None:
                name = next((k for k in _DIAMETER_NAMES if k in data), None)
                scale = 0.5
        if name is None:
            raise fail(path, "no radius array in the point data (looked for "
                             f"{', '.join(_RADIUS_NAMES + _DIAMETER_NAMES)}); the file has: "
                             f"{arrays}; name one with radius = ... or diameter = ...")
        if name not in data:
            raise fail(path, f"unknown point-data array {name!r}; the file has: {arrays}")
        r = np.asarray(data[name], dtype=float)
        if r.ndim == 2 and r.shape[1] == 1:
            r = r[:, 0]
        if r.shape != (n,):
            raise fail(path, f"point-data array {name!r} has shape {r.shape}, expected one "
                             f"value per point ({n},)")
        return r * scale

    @staticmethod
    def _lines(mesh, params: MeshioParams, path: Path, n: int) -> dict:
        pairs, forces = [], []
        for k, block in enumerate(mesh.cells):
            if block.type != "line":
                continue
            pairs.append(np.asarray(block.data, dtype=np.int64))
            if params.force is not None:
                if params.force not in mesh.cell_data:
                    raise fail(path, f"unknown cell-data array {params.force!r} for the force; "
                                     f"the file has: {', '.join(mesh.cell_data) or 'none'}")
                f = np.asarray(mesh.cell_data[params.force][k], dtype=float)
                if f.ndim != 2 or f.shape[1] < 2:
                    raise fail(path, f"cell-data array {params.force!r} must be a vector per "
                                     f"line, got shape {f.shape}")
                forces.append(f[:, :2])
        if not pairs:
            if params.force is not None:
                raise fail(path, f"force = {params.force!r} names line data, but the file has "
                                 "no line cells (contacts)")
            return {}
        ij = np.vstack(pairs)
        keep = first_of_pairs(ij)
        out = {"contacts": ij[keep]}
        if forces:
            out["forces"] = np.vstack(forces)[keep]
        return out


@hookimpl
def stressgeo_packing_sources():
    return [MeshioSource]
