"""Linear triangle meshes of workbench domains with gmsh, with named boundary parts.

A :class:`GmshMesher` meshes a :class:`workbench.geometry.domain.Domain` (rectangle, polygon, disk,
annulus, or a gmsh ``.geo``/``.msh`` file) into straight triangles and boundary edges that
carry the domain's part names (docs/theory.md §5: loads act per part). High-order backends curve
the boundary themselves: :meth:`GmshMesher.project` maps points near a boundary edge onto the
true boundary (the domain's exact circles and segments, or the CAD curve of a ``.geo`` file),
so a circle is never replaced by a polygon.

gmsh is imported only inside the mesher (a run that does not mesh never loads it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from workbench.errors import CaseError, SolverError
from workbench.geometry.boundary import boundary_edges
from workbench.geometry.domain import Arc, Domain
from workbench.services.sizes import estimate_triangles, within_mesh_time_limit

#: meshes expected to have fewer triangles (about 0.25 s of gmsh) are made in this process:
#: enforcing the meshing time limit in a child process costs about 10 ms of CPU per mesh
IN_PROCESS_TRIANGLES = 20_000


@dataclass
class LinearMesh:
    """Straight-sided triangles and the boundary edges, with part names.

    vertices (N, 2); triangles (M, 3), counter-clockwise; edges (B, 2) vertex pairs of the
    boundary; edge_part (B,) index into ``parts``; edge_entity (B,) gmsh curve tag of each
    edge (for projection onto CAD curves of file domains).
    """

    vertices: np.ndarray
    triangles: np.ndarray
    edges: np.ndarray
    edge_part: np.ndarray
    parts: list[str]
    edge_entity: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))


class GmshMesher:
    """Context manager: meshes the domain on entry, keeps gmsh open for CAD projection.

    h: target mesh size; refine: points near which the size drops to refine_h (growing
    linearly with distance at rate refine_grade back to h).
    """

    def __init__(self, domain: Domain, h: float, refine: list | None = None,
                 refine_h: float | None = None, refine_grade: float = 0.5,
                 structured: bool = False):
        self.domain = domain
        self.structured = structured
        self.h = float(h)
        self.refine = [tuple(map(float, p)) for p in (refine or [])]
        self.refine_h = float(refine_h) if refine_h is not None else self.h / 4
        self.refine_grade = float(refine_grade)
        self.mesh: LinearMesh | None = None
        self._gmsh = None
        self._cad = False
        self._points: dict[tuple[float, float], int] = {}

    # -- context -----------------------------------------------------------------------------
    def __enter__(self) -> GmshMesher:
        # within a run's meshing time limit, gmsh meshes in a child process stopped at the
        # limit (unless the mesh is small); this process then opens a .geo file's CAD curves
        # alone, for projection
        from workbench.services.cache import reusable

        def make():
            return self._mesh_here() if self._small() else \
                within_mesh_time_limit(self._mesh_apart, here=self._mesh_here)

        key = self._cache_key()
        # a reused mesh leaves gmsh closed: projection reads the domain (never a .geo here)
        self.mesh, self._cad = make() if key is None else reusable("mesh", key, make)
        if self._gmsh is None and self._cad and self.domain.shape == "file":
            self._start()
            self._open(Path(self.domain.params["file"]))
        return self

    def _open(self, path: Path) -> None:
        """gmsh opens the file; a .geo script only as a copy checked by the allow-list."""
        if path.suffix.lower() != ".geo":
            self._gmsh.open(str(path))
            return
        from .geo_script import checked_copy

        try:
            with checked_copy(path) as copy:
                self._gmsh.open(str(copy))
        except CaseError as exc:
            raise SolverError(f"mfem: {exc.detail}") from None

    def _cache_key(self) -> str | None:
        """The mesh's key in the stage cache: the domain's geometry (a mesh file by its bytes),
        the mesh options, gmsh's version and this module's code. None for a ``.geo`` domain,
        whose boundary projection needs gmsh's CAD model open, and for a gmsh of unknown
        version."""
        from importlib.metadata import PackageNotFoundError, version

        from workbench.services.cache import code_fingerprint, content_key

        d = self.domain
        file = d.params.get("file") if d.shape == "file" else None
        if file is not None and Path(file).suffix.lower() == ".geo":
            return None
        try:
            gmsh_version = version("gmsh")
        except PackageNotFoundError:   # a gmsh without package metadata: no known version
            return None
        spec = {"shape": d.shape, "file": str(file) if file is not None else None,
                "loops": repr(d.loops), "holes": repr(d.holes), "h": self.h,
                "refine": self.refine, "refine_h": self.refine_h,
                "refine_grade": self.refine_grade, "structured": self.structured}
        return content_key("mesh", spec, base_dir=Path.cwd(),
                           versions=(code_fingerprint("workbench", __name__), gmsh_version))

    def _small(self) -> bool:
        """A shape without refine points whose mesh has fewer than IN_PROCESS_TRIANGLES
        triangles: its meshing time is bounded, and a child process would cost more than it
        saves."""
        if self.domain.shape == "file" or self.refine:
            return False
        return estimate_triangles(self.domain, self.h) < IN_PROCESS_TRIANGLES

    def _start(self) -> None:
        import gmsh

        self._gmsh = gmsh
        if gmsh.isInitialized():  # pragma: no cover - another user of gmsh in this process
            gmsh.finalize()
        gmsh.initialize(readConfigFiles=False)
        gmsh.option.setNumber("General.Terminal", 0)

    def _mesh_here(self) -> tuple[LinearMesh, bool]:
        self._start()
        try:
            return self._build(), self._cad
        except Exception:
            self._gmsh.finalize()
            raise

    def _mesh_apart(self) -> tuple[LinearMesh, bool]:
        out = self._mesh_here()
        self._gmsh.finalize()
        return out

    def __exit__(self, *exc) -> None:
        if self._gmsh is not None and self._gmsh.isInitialized():
            self._gmsh.finalize()

    # -- geometry ----------------------------------------------------------------------------
    def _build(self) -> LinearMesh:
        gmsh = self._gmsh
        d = self.domain
        gmsh.model.add("stressgeo")
        gmsh.option.setNumber("Mesh.MeshSizeMax", self.h)
        if d.shape == "file":
            return self._from_file(Path(d.params["file"]))
        geo = gmsh.model.geo
        loops, groups = [], {}
        for loop in d.loops:
            curves = []
            for piece in loop:
                if isinstance(piece, Arc):
                    tags = self._arc(piece)
                else:
                    tags = [geo.addLine(self._point(piece.start), self._point(piece.end))]
                curves += tags
                groups.setdefault(piece.part, []).extend(tags)
            loops.append(geo.addCurveLoop(curves, reorient=True))
        surface = geo.addPlaneSurface(loops)
        geo.synchronize()
        if self.structured:
            self._transfinite(surface, [t for tags in groups.values() for t in tags])
        for name, tags in groups.items():
            gmsh.model.addPhysicalGroup(1, tags, name=name)
        gmsh.model.addPhysicalGroup(2, [surface], name="domain")
        self._size_field()
        gmsh.model.mesh.generate(2)
        self._cad = True
        return self._extract(list(groups))

    def _transfinite(self, surface: int, curves: list[int]) -> None:
        """A structured grid of right triangles (rectangles only): n = round(side/h) cells a
        side, each cell split along one diagonal."""
        if self.domain.shape != "rectangle":
            raise SolverError("mfem: structured = true applies to rectangles only")
        gmsh = self._gmsh
        for piece, tag in zip(self.domain.pieces, curves, strict=True):
            n = max(int(round(piece.length / self.h)), 1)
            gmsh.model.mesh.setTransfiniteCurve(tag, n + 1)
        gmsh.model.mesh.setTransfiniteSurface(surface)

    def _point(self, xy) -> int:
        """A geometry point, shared between pieces that meet there."""
        key = (round(float(xy[0]), 12), round(float(xy[1]), 12))
        if key not in self._points:
            self._points[key] = self._gmsh.model.geo.addPoint(key[0], key[1], 0.0, self.h)
        return self._points[key]

    def _arc(self, arc: Arc) -> list[int]:
        """The arc as circle arcs of at most a quarter turn (gmsh needs arcs < π)."""
        geo = self._gmsh.model.geo
        n = max(int(np.ceil(abs(arc.a1 - arc.a0) / (0.5 * np.pi) - 1e-12)), 1)
        u = np.linspace(0.0, 1.0, n + 1)
        pts = arc.point(u)
        c = self._point(arc.center)
        ptags = [self._point((x, y)) for x, y in pts]
        closed = np.allclose(pts[0], pts[-1])
        if closed:
            ptags[-1] = ptags[0]
        return [geo.addCircleArc(ptags[k], c, ptags[k + 1]) for k in range(n)]

    def _size_field(self) -> None:
        if not self.refine:
            return
        gmsh = self._gmsh
        terms = [f"{self.refine_h} + {self.refine_grade}*sqrt((x-({x}))^2+(y-({y}))^2)"
                 for x, y in self.refine]
        expr = terms[0]
        for t in terms[1:]:
            expr = f"min({expr}, {t})"
        f = gmsh.model.mesh.field.add("MathEval")
        gmsh.model.mesh.field.setString(f, "F", f"min({self.h}, {expr})")
        gmsh.model.mesh.field.setAsBackgroundMesh(f)

    def _from_file(self, path: Path) -> LinearMesh:
        gmsh = self._gmsh
        if not path.exists():
            raise SolverError(f"mfem: domain file {str(path)!r} does not exist")
        self._open(path)
        if path.suffix.lower() == ".geo":
            # a script's point sizes may grade the mesh, down to a tenth of the finest size
            # asked for (not to a size of 1e-9, which the unknowns estimate cannot see)
            gmsh.option.setNumber("Mesh.MeshSizeFactor", 1.0)
            gmsh.option.setNumber("Mesh.MeshSizeMin", min(self.h, self.refine_h) / 10)
            gmsh.option.setNumber("Mesh.MeshSizeMax", self.h)
            self._size_field()
            gmsh.model.mesh.generate(2)
            self._cad = True
        gmsh.model.mesh.setOrder(1)
        names = []
        for dim, tag in gmsh.model.getPhysicalGroups(1):
            names.append(gmsh.model.getPhysicalName(dim, tag) or f"group{tag}")
        return self._extract(names, from_file=True)

    # -- mesh arrays -------------------------------------------------------------------------
    def _extract(self, part_names: list[str], from_file: bool = False) -> LinearMesh:
        gmsh = self._gmsh
        tags, xyz, _ = gmsh.model.mesh.getNodes()
        xyz = xyz.reshape(-1, 3)[:, :2]
        index = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
        index[tags] = np.arange(len(tags))
        _, tri = gmsh.model.mesh.getElementsByType(2)
        if len(tri) == 0:
            raise SolverError("mfem: gmsh produced no triangles for the domain "
                              f"{self.domain.shape!r} (is the file a 2D triangle mesh?)")
        tri = index[tri.reshape(-1, 3)]
        # keep only vertices used by triangles (circle centres are geometric points)
        used, tri = np.unique(tri, return_inverse=True)
        tri = tri.reshape(-1, 3)
        remap = np.full(len(xyz), -1, dtype=np.int64)
        remap[used] = np.arange(len(used))
        verts = xyz[used]
        # counter-clockwise triangles
        a, b, c = verts[tri[:, 0]], verts[tri[:, 1]], verts[tri[:, 2]]
        area = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
        tri[area < 0] = tri[area < 0][:, [0, 2, 1]]
        scale = float(np.ptp(verts, axis=0).max()) if len(verts) else 0.0
        flat = np.abs(area) <= 1e-12 * scale ** 2
        if from_file and flat.any():   # a mesh file's own triangles: the solve would be singular
            k = int(np.argmax(flat))
            x, y = verts[tri[k]].mean(axis=0)
            raise CaseError(f"the mesh in {str(self.domain.params.get('file'))!r} has "
                            f"{int(flat.sum())} degenerate triangle(s) (zero area; the first "
                            f"near ({x:.6g}, {y:.6g})); remesh it", key="domain.file")
        edges = boundary_edges(tri)
        # part and CAD entity of each boundary edge, from the physical groups' line elements
        key_part: dict[tuple[int, int], tuple[int, int]] = {}
        groups = gmsh.model.getPhysicalGroups(1)
        for k, (dim, gtag) in enumerate(groups):
            for ent in gmsh.model.getEntitiesForPhysicalGroup(dim, gtag):
                _, ln = gmsh.model.mesh.getElementsByType(1, int(ent))
                ln = remap[index[ln.reshape(-1, 2)]]
                for i, j in np.sort(ln, axis=1):
                    key_part[(int(i), int(j))] = (k, int(ent))
        parts = list(part_names) if groups else []
        default = len(parts)
        srt = np.sort(edges, axis=1)
        info = np.array([key_part.get((int(i), int(j)), (default, -1)) for i, j in srt],
                        dtype=np.int64).reshape(-1, 2)
        if np.any(info[:, 0] == default):
            parts.append("boundary")
        if not from_file and np.any(info[:, 0] == default):  # pragma: no cover
            raise SolverError("mfem: some boundary edges carry no part name (gmsh mesh mismatch)")
        return LinearMesh(verts, tri, edges, info[:, 0], parts, info[:, 1])

    # -- projection onto the true boundary ---------------------------------------------------
    def curved_edges(self) -> np.ndarray:
        """Indices of boundary edges whose true boundary is curved (projection moves them)."""
        m = self.mesh
        if self.domain.shape == "file":
            return np.arange(len(m.edges)) if self._cad else np.zeros(0, dtype=int)
        mid = 0.5 * (m.vertices[m.edges[:, 0]] + m.vertices[m.edges[:, 1]])
        k, _, _ = self.domain.locate(mid)
        curved = np.array([isinstance(p, Arc) for p in self.domain.pieces])
        return np.nonzero(curved[k])[0]

    def project(self, points: np.ndarray, edge: np.ndarray) -> np.ndarray:
        """Nearest points of the true boundary to points (N, 2) lying near boundary edges
        edge (N,) (indices into mesh.edges)."""
        if self.domain.shape != "file":
            k, u, _ = self.domain.locate(points)
            out = points.copy()
            pieces = self.domain.pieces
            for j in np.unique(k):
                sel = k == j
                out[sel] = pieces[j].point(u[sel])
            return out
        if not self._cad:
            return points.copy()
        out = points.copy()
        ent = self.mesh.edge_entity[edge]
        for e in np.unique(ent):
            if e < 0:
                continue
            sel = ent == e
            xyz = np.column_stack([points[sel], np.zeros(sel.sum())]).ravel()
            closest, _ = self._gmsh.model.getClosestPoint(1, int(e), xyz)
            out[sel] = np.asarray(closest).reshape(-1, 3)[:, :2]
        return out
