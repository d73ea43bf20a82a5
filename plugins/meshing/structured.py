"""Structured triangle grids of rectangles, built with numpy (no gmsh).

A rectangle of sides a × b with target size h becomes n_x × n_y squares (n = max(round(side /
h), 1) a side), each split along its lower-right to upper-left diagonal into two
counter-clockwise triangles: the grid gmsh's transfinite meshing gives for ``structured =
true``. Boundary edges carry the part of the side they lie on. The mesher has the interface
of :class:`GmshMesher` (a context manager with ``mesh``, ``curved_edges`` and ``project``),
so a backend takes either.
"""

from __future__ import annotations

import numpy as np

from workbench.errors import SolverError

from .gmsh_mesh import GmshMesher, LinearMesh


class StructuredMesher(GmshMesher):
    """A :class:`GmshMesher` for rectangles whose mesh is a numpy grid (gmsh never loads)."""

    def __enter__(self) -> StructuredMesher:
        self.mesh = structured_rectangle(self.domain, self.h)
        return self

    def __exit__(self, *exc) -> None:
        return None


def structured_rectangle(domain, h: float) -> LinearMesh:
    """The grid of a rectangle domain: vertices row by row, two triangles per square."""
    if domain.shape != "rectangle":
        raise SolverError("mfem: structured = true applies to rectangles only")
    x0, y0, x1, y1 = domain.params["bounds"]
    nx = max(int(round((x1 - x0) / h)), 1)
    ny = max(int(round((y1 - y0) / h)), 1)
    gx, gy = np.meshgrid(np.linspace(x0, x1, nx + 1), np.linspace(y0, y1, ny + 1))
    verts = np.column_stack([gx.ravel(), gy.ravel()])
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    a = (j * (nx + 1) + i).ravel()                  # lower-left corner of each square
    b, c, d = a + 1, a + nx + 2, a + nx + 1         # lower-right, upper-right, upper-left
    tri = np.concatenate([np.column_stack([a, b, d]), np.column_stack([b, c, d])])
    # boundary edges side by side, oriented as in their triangle (counter-clockwise walk)
    k, m = np.arange(nx), np.arange(ny)
    top = ny * (nx + 1)
    sides = [np.column_stack([k, k + 1]),                                   # bottom
             np.column_stack([m * (nx + 1) + nx, (m + 1) * (nx + 1) + nx]),  # right
             np.column_stack([top + k + 1, top + k])[::-1],                  # top
             np.column_stack([(m + 1) * (nx + 1), m * (nx + 1)])[::-1]]      # left
    mids = np.array([0.5 * (verts[e[0, 0]] + verts[e[0, 1]]) for e in sides])
    piece, _, _ = domain.locate(mids)
    names = [domain.pieces[j].part for j in piece]
    parts = list(dict.fromkeys(p.part for p in domain.pieces))
    edges = np.concatenate(sides)
    edge_part = np.repeat([parts.index(nm) for nm in names], [len(e) for e in sides])
    return LinearMesh(verts, tri.astype(np.int64), edges, edge_part, parts,
                      np.full(len(edges), -1, dtype=np.int64))
