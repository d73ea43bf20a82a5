"""Packing source ``yade``: YADE's text export of spheres with an interactions table.

Spheres: ``yade.export.text(file)`` or ``yade.export.textExt(file, format)`` (YADE's
``py/export.py``): a first line ``#format <name>``, optionally ``# <comment>`` lines, then one
tab-separated line per sphere, for the formats ``x_y_z_r``, ``x_y_z_r_matId`` and
``id_x_y_z_r_matId``. Grain ids are YADE body ids: the ``id`` column of ``id_x_y_z_r_matId``,
the one format with one. ``export.text`` (``x_y_z_r``) and ``x_y_z_r_matId`` have no id
column: their spheres are numbered 0, 1, 2, ... in file order, which are the body ids only
when the spheres were the first bodies created; with an interactions file the report warns
of it, and export ``textExt(file, format="id_x_y_z_r_matId")`` to be sure.

Interactions (``interactions``): YADE has no text export of them; the few-line script in the
README writes one line per real interaction, ``id1 id2 fx fy fz cx cy cz``, with ``f`` the
force on body id1 (``-(i.phys.normalForce + i.phys.shearForce)``, as the contact laws apply it,
e.g. ``Law2_ScGeom_FrictPhys_CundallStrack::go``) and ``c`` the contact point. A body id that
is not a sphere of the spheres file is a wall (a box wall or facet): each such body becomes
one straight Wall at its mean contact point with the mean inward normal.

``plane`` picks the two coordinates kept (``xy`` by default); the third goes through the one
planarity check (:mod:`._planar`): a 3D packing is refused with its spread, or cut to
``slab``. The slow engine test runs YADE 2023.02a and reads what this recipe writes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np

from workbench import Context, PackingSource, hookimpl
from workbench.grains.packing import Packing, Wall

from ._planar import SlabParams, planar
from ._text import (
    fail,
    first_of_pairs,
    head_lines,
    integer_column,
    parse_block,
    read_lines,
    unique_ids,
)

FORMATS = {"x_y_z_r": ("x", "y", "z", "r"), "x_y_z_r_matId": ("x", "y", "z", "r", "matId"),
           "id_x_y_z_r_matId": ("id", "x", "y", "z", "r", "matId")}
INTERACTIONS = ("id1", "id2", "fx", "fy", "fz", "cx", "cy", "cz")
_PLANES = {"xy": (0, 1, 2), "xz": (0, 2, 1), "yz": (1, 2, 0)}


class YadeParams(SlabParams):
    spheres: str
    interactions: str | None = None
    plane: Literal["xy", "xz", "yz"] = "xy"
    mu: float | None = None


def _body(path: Path, lines: list[str]) -> tuple[list[str], list[int]]:
    rows = [(k, ln) for k, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#")]
    return [ln for _, ln in rows], [k + 1 for k, _ in rows]


def read_spheres(path: Path) -> dict:
    lines = read_lines(path)
    if not lines or not lines[0].startswith("#format"):
        raise fail(path, "expected a YADE text export starting with '#format x_y_z_r' (or "
                         f"{', '.join(list(FORMATS)[1:])}), as yade.export.textExt writes it",
                   1)
    fmt = lines[0].split()[1] if len(lines[0].split()) > 1 else ""
    if fmt not in FORMATS:
        raise fail(path, f"unknown format {fmt!r}; the spheres formats are "
                         f"{', '.join(FORMATS)}", 1)
    names = FORMATS[fmt]
    body, linenos = _body(path, lines)
    if not body:
        raise fail(path, "no sphere lines after the '#format' line", len(lines))
    data = parse_block(body, linenos[0], names, path, "sphere", delimiter=None, linenos=linenos)
    offs = np.asarray(linenos) - linenos[0]
    if "id" in names:
        ids = integer_column(data[:, 0], "id", path, linenos[0], offs)
    else:
        ids = np.arange(len(data), dtype=np.int64)
    order = unique_ids(ids, path, linenos[0], "body id", offs)
    xyz = data[:, [names.index(a) for a in "xyz"]]
    return {"ids": ids[order], "xyz": xyz[order], "radii": data[order, names.index("r")],
            "format": fmt}


def read_interactions(path: Path, ids: np.ndarray, centers: np.ndarray, plane: str,
                      has_ids: bool = True) -> dict:
    lines = read_lines(path)
    body, linenos = _body(path, lines)
    if not body:
        return {"contacts": np.zeros((0, 2), np.int64), "forces": np.zeros((0, 2)),
                "walls": (), "duplicates": 0}
    data = parse_block(body, linenos[0], INTERACTIONS, path, "interaction", linenos=linenos)
    offs = np.asarray(linenos) - linenos[0]
    a = integer_column(data[:, 0], "id1", path, linenos[0], offs)
    b = integer_column(data[:, 1], "id2", path, linenos[0], offs)
    ax = _PLANES[plane][:2]
    f = data[:, [2 + ax[0], 2 + ax[1]]]
    p = data[:, [5 + ax[0], 5 + ax[1]]]
    pa, pb = np.searchsorted(ids, a), np.searchsorted(ids, b)
    ina = (pa < len(ids)) & (ids[np.minimum(pa, len(ids) - 1)] == a)
    inb = (pb < len(ids)) & (ids[np.minimum(pb, len(ids) - 1)] == b)
    if np.any(~ina & ~inb):
        k = int(np.argmax(~ina & ~inb))
        hint = "" if has_ids else (
            "; the spheres file has no id column (export.text writes x_y_z_r), so its "
            "spheres were numbered 0, 1, ... in file order: export them with "
            "textExt(file, format=\"id_x_y_z_r_matId\"), which writes the body ids")
        raise fail(path, f"interaction between bodies {int(a[k])} and {int(b[k])}, neither of "
                         f"which is a sphere of the spheres file{hint}", linenos[k])
    # put the sphere first; the force on it is -f when it was id2
    swap = ~ina
    g = np.where(swap, pb, pa)
    other = np.where(swap, a, b)
    f = np.where(swap[:, None], -f, f)
    wall = ~(ina & inb)
    partner = np.where(wall, 0, np.where(swap, pa, pb))
    walls: list[Wall] = []
    wk = np.zeros(len(g), np.int64)
    for k, body_id in enumerate(np.unique(other[wall])):
        sel = wall & (other == body_id)
        n = (centers[g[sel]] - p[sel]).mean(axis=0)
        n = n / np.hypot(*n)
        pt = p[sel].mean(axis=0)
        walls.append(Wall(f"yade body {int(body_id)}", (float(pt[0]), float(pt[1])),
                          (float(n[0]), float(n[1]))))
        wk[sel] = k
    ij = np.stack([g, np.where(wall, -1 - wk, partner)], 1)
    keep = first_of_pairs(ij)
    return {"contacts": ij[keep], "forces": f[keep], "contact_points": p[keep],
            "walls": tuple(walls), "duplicates": int(len(ij) - len(keep))}


class YadeSource(PackingSource):
    name = "yade"
    description = "YADE text export of spheres (export.text / textExt) with an interactions table"
    Params = YadeParams
    file_key = "spheres"
    contacts_key = "interactions"
    generic = False

    @classmethod
    def can_open(cls, path: Path) -> bool:
        lines = head_lines(path, 2)
        return bool(lines) and lines[0].split()[:1] == ["#format"] and \
            len(lines[0].split()) > 1 and lines[0].split()[1] in FORMATS

    def load(self, params: YadeParams, context: Context) -> Packing:
        path = context.resolve(params.spheres)
        s = read_spheres(path)
        i, j, out = _PLANES[params.plane]
        centers = s["xyz"][:, [i, j]]
        prov = {"file": str(path), "source": self.name, "format": s["format"], "ids": s["ids"],
                "plane": params.plane, "warnings": []}
        has_ids = "id" in FORMATS[s["format"]]
        fields: dict = {}
        walls: tuple = ()
        if params.interactions is not None:
            ipath = context.resolve(params.interactions)
            it = read_interactions(ipath, s["ids"], centers, params.plane, has_ids)
            if not has_ids:
                prov["warnings"].append(
                    f"{path.name} ({s['format']}) has no id column: its spheres are taken as "
                    "bodies 0, 1, ... in file order, right only if they were created first; "
                    "textExt(file, format=\"id_x_y_z_r_matId\") writes the ids")
            walls = it["walls"]
            fields = {k: it[k] for k in ("contacts", "forces", "contact_points") if k in it}
            prov["contacts_file"] = str(ipath)
            prov["dropped_entries"] = {"duplicate": it["duplicates"]}
        return planar(Packing(centers=centers, radii=s["radii"], walls=walls, mu=params.mu,
                              provenance=prov, **fields), s["xyz"][:, out], params, "xyz"[out])


@hookimpl
def stressgeo_packing_sources():
    return [YadeSource]
