"""Domain readers: ``[domain] shape = "file"`` from a mesh file (meshio) or a gmsh script.

Any format meshio reads works (gmsh ``.msh`` physical groups name the boundary parts,
otherwise the boundary is one part, "boundary"); a gmsh ``.geo`` script is meshed along its
boundary curves first (gmsh, imported only here). The boundary edges are chained into loops
by the core (workbench.geometry.domain.domain_from_edges).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from workbench import DomainReader, hookimpl
from workbench.errors import CaseError, abbreviate
from workbench.geometry.boundary import boundary_edges
from workbench.geometry.domain import Domain, domain_from_edges


def _mesh_edges(mesh) -> tuple[np.ndarray, list]:
    """Boundary edges of a meshio mesh and their physical tags (None where untagged): its line
    cells, or else the boundary of its triangles."""
    lines = [(k, b.data) for k, b in enumerate(mesh.cells) if b.type == "line"]
    phys = mesh.cell_data.get("gmsh:physical")
    if lines:
        edges = np.concatenate([d for _, d in lines])
        tags = (np.concatenate([phys[k] for k, _ in lines]).tolist() if phys is not None
                else [None] * len(edges))
        return edges, tags
    tris = [b.data for b in mesh.cells if b.type == "triangle"]
    if not tris:
        return np.zeros((0, 2), dtype=int), []
    edges = boundary_edges(np.concatenate(tris))
    return edges, [None] * len(edges)


def _domain_of_mesh(mesh, path: Path) -> Domain:
    pts = np.asarray(mesh.points)
    if pts.ndim != 2 or pts.shape[1] < 2 or not len(pts) or \
            not np.issubdtype(pts.dtype, np.number) or not np.isfinite(pts).all():
        raise CaseError(f"the mesh in {str(path)!r} has no usable points (expected finite "
                        f"coordinates, got an array of shape {pts.shape})", key="domain.file")
    try:
        names = {int(v[0]): k for k, v in (mesh.field_data or {}).items() if int(v[1]) == 1}
    except (TypeError, ValueError, IndexError):
        names = {}   # unreadable group names: the boundary is one part
    edges, tags = _mesh_edges(mesh)
    edges = np.asarray(edges)
    if edges.size and (edges.ndim != 2 or edges.shape[1] != 2
                       or not np.issubdtype(edges.dtype, np.integer)
                       or edges.min() < 0 or edges.max() >= len(pts)):
        raise CaseError(f"the mesh in {str(path)!r} has boundary edges that name points it "
                        f"does not have ({len(pts)} points)", key="domain.file")
    return domain_from_edges(mesh.points, edges, tags, names, str(path))


class MeshioDomainReader(DomainReader):
    name = "meshio"
    description = "a domain's boundary from any mesh file meshio reads (.msh parts by name)"
    suffixes = (".msh", ".vtk", ".vtu", ".xdmf", ".xmf", ".mesh", ".med", ".inp", ".obj",
                ".off", ".ply", ".stl", ".dat", ".su2", ".h5m", ".f3grid", ".avs")

    def read(self, path: Path) -> Domain:
        return _domain_of_mesh(read_mesh(path), path)


class GmshScriptReader(DomainReader):
    name = "gmsh-geo"
    description = "a domain's boundary from a gmsh .geo script (meshed along its curves)"
    suffixes = (".geo",)
    requires = {"gmsh": "pip install 'stressgeo[mfem]'"}

    def read(self, path: Path) -> Domain:
        """The script checked through the allow-list first (geometry only, bounded loops:
        :mod:`.geo_script`), then meshed within the run's meshing time limit."""
        from workbench.services.sizes import within_mesh_time_limit

        from .geo_script import read_script

        read_script(path)   # refused here, before gmsh sees it
        return within_mesh_time_limit(lambda: self._read(path),
                                      what=f"reading the domain script {str(path)!r}",
                                      hint="simplify the script (its loops, its mesh sizes)")

    def _read(self, path: Path) -> Domain:
        import meshio

        try:
            import gmsh
        except ImportError:
            raise CaseError(f"reading the gmsh script {str(path)!r} needs the Python package "
                            "gmsh (pip install 'stressgeo[mfem]')", key="domain.file") from None
        from .geo_script import checked_copy

        gmsh.initialize(["-noenv"])
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            with checked_copy(path) as copy:
                try:
                    gmsh.open(str(copy))
                except Exception as exc:  # gmsh raises a bare Exception with its parser's words
                    why = str(exc).replace(f"'{copy}', ", "").replace(str(copy), str(path))
                    raise CaseError(f"gmsh rejects the script {str(path)!r}: "
                                    f"{abbreviate(why, 160)}", key="domain.file") from None
            if not gmsh.model.getEntities(1):
                raise CaseError(f"the gmsh script {str(path)!r} defines no curves (a domain "
                                "needs closed boundary curves)", key="domain.file")
            x0, y0, _, x1, y1, _ = gmsh.model.getBoundingBox(-1, -1)
            # the script's own sizes (a point's size of 1e-9, a size factor) are overridden
            size = max(x1 - x0, y1 - y0) / 2000
            gmsh.option.setNumber("Mesh.MeshSizeFactor", 1.0)
            gmsh.option.setNumber("Mesh.MeshSizeMin", size)
            gmsh.option.setNumber("Mesh.MeshSizeMax", size)
            try:
                gmsh.model.mesh.generate(1)
            except Exception as exc:
                raise CaseError(f"gmsh cannot mesh the curves of {str(path)!r}: "
                                f"{abbreviate(str(exc), 160)}", key="domain.file") from None
            with tempfile.TemporaryDirectory() as tmp:
                out = Path(tmp) / "boundary.msh"
                gmsh.option.setNumber("Mesh.SaveAll", 0)
                gmsh.write(str(out))
                mesh = meshio.read(out)
        finally:
            gmsh.finalize()
        return _domain_of_mesh(mesh, path)


def read_mesh(path: Path, key: str = "domain.file", what: str = "domain file"):
    """meshio.read, with every failure (meshio also prints and calls sys.exit when no format
    fits) turned into one CaseError naming the file."""
    import contextlib
    import io

    import meshio

    quiet = io.StringIO()
    try:
        with contextlib.redirect_stderr(quiet), contextlib.redirect_stdout(quiet):
            return meshio.read(path)
    except (Exception, SystemExit) as exc:  # meshio raises many types for unreadable files
        why = str(exc) if not isinstance(exc, SystemExit) else " ".join(quiet.getvalue().split())
        raise CaseError(f"meshio cannot read the {what} {str(path)!r}: "
                        f"{abbreviate(why.removeprefix('Error: ') or type(exc).__name__, 160)}",
                        key=key) from None


@hookimpl
def stressgeo_domain_readers():
    return [MeshioDomainReader, GmshScriptReader]
