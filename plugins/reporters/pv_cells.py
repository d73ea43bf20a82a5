"""Data for the pyvista figures, as plain numpy (no VTK import): the VTK Lagrange-triangle node
order of a high-order sample mesh, the element edges as curves, the affine gauge of ψ, and the
packing's disks, loops and force chains as flat arrays that one glyph or tube filter draws.

A high-order solution samples each element on the lattice (i/n, j/n), i + j ≤ n, of its
reference triangle, mapped through the (curved) element map; in VTK's order these points are
the nodes of one Lagrange triangle of order n (corners, then the three edges, then the interior
recursively), so the cells and their curved edges are drawn exactly as the solution has them.
"""

from __future__ import annotations

import numpy as np

#: cell type ids of VTK (vtkCellType.h)
VTK_TRIANGLE, VTK_QUAD, VTK_LAGRANGE_TRIANGLE = 5, 9, 69


def lattice_ij(n: int) -> list[tuple[int, int]]:
    """The lattice points (i, j), i + j ≤ n, in the sample mesh's order (j slowest)."""
    return [(i, j) for j in range(n + 1) for i in range(n + 1 - j)]


def vtk_triangle_order(n: int) -> list[tuple[int, int]]:
    """The lattice points of an order-n triangle in VTK's Lagrange order: the corners, the
    edges 0→1, 1→2, 2→0, then the interior as a triangle of order n - 3 (recursively)."""
    def ring(m: int, o: int) -> list[tuple[int, int]]:
        if m < 0:
            return []
        if m == 0:
            return [(o, o)]
        out = [(o, o), (o + m, o), (o, o + m)]
        out += [(o + k, o) for k in range(1, m)]
        out += [(o + m - k, o + k) for k in range(1, m)]
        out += [(o, o + m - k) for k in range(1, m)]
        return out + ring(m - 3, o + 1)
    return ring(n, 0)


def lagrange_permutation(n: int) -> np.ndarray:
    """Index into one element's lattice block of each node of its VTK Lagrange triangle."""
    index = {p: k for k, p in enumerate(lattice_ij(n))}
    return np.array([index[p] for p in vtk_triangle_order(n)], dtype=np.int64)


def cell_arrays(mesh) -> tuple[np.ndarray, np.ndarray]:
    """(cells, celltypes) of the sample mesh in VTK's flat layout ([npts, ids...] per cell):
    Lagrange triangles when the mesh says its points come in element lattice blocks
    (``mesh.order`` > 1), else its own linear triangles and quads."""
    order = int(mesh.order)
    if order > 1:
        npe = (order + 1) * (order + 2) // 2
        ne = len(mesh.points) // npe
        ids = (np.arange(ne)[:, None] * npe + lagrange_permutation(order)[None, :])
        flat = np.column_stack([np.full(ne, npe), ids]).ravel()
        return flat, np.full(ne, VTK_LAGRANGE_TRIANGLE, dtype=np.uint8)
    flats, types = [], []
    for kind, conn in mesh.cells:
        conn = np.asarray(conn, dtype=np.int64)
        vtk = {"triangle": VTK_TRIANGLE, "quad": VTK_QUAD}.get(kind)
        if vtk is None:
            continue
        flats.append(np.column_stack([np.full(len(conn), conn.shape[1]), conn]).ravel())
        types.append(np.full(len(conn), vtk, dtype=np.uint8))
    return np.concatenate(flats), np.concatenate(types)


def element_edges(mesh, samples: int = 8) -> np.ndarray:
    """The elements' edges as polylines, (E, samples, 2): for a Lagrange mesh each edge is
    its degree-n interpolant through its n + 1 lattice nodes (curved where the element is)."""
    order = int(mesh.order)
    pts = np.asarray(mesh.points)[:, :2]
    if order <= 1:
        segs = []
        for _, conn in mesh.cells:
            conn = np.asarray(conn)
            k = conn.shape[1]
            for a in range(k):
                segs.append(np.stack([pts[conn[:, a]], pts[conn[:, (a + 1) % k]]], axis=1))
        return np.concatenate(segs) if segs else np.empty((0, 2, 2))
    n, npe = order, (order + 1) * (order + 2) // 2
    ne = len(pts) // npe
    index = {p: k for k, p in enumerate(lattice_ij(n))}
    edges = [[index[(k, 0)] for k in range(n + 1)],
             [index[(n - k, k)] for k in range(n + 1)],
             [index[(0, n - k)] for k in range(n + 1)]]
    nodes = np.linspace(0.0, 1.0, n + 1)
    t = np.linspace(0.0, 1.0, samples)
    # Lagrange basis on equispaced nodes, (samples, n + 1)
    basis = np.ones((samples, n + 1))
    for a in range(n + 1):
        for b in range(n + 1):
            if a != b:
                basis[:, a] *= (t - nodes[b]) / (nodes[a] - nodes[b])
    blocks = pts[: ne * npe].reshape(ne, npe, 2)
    curves = [np.einsum("sa,eac->esc", basis, blocks[:, e, :]) for e in edges]
    return np.concatenate(curves)


def boundary_edges(curves: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """The edges used by one element only (the domain's boundary and holes' edges): an inner
    edge appears twice, once in each direction."""
    if len(curves) == 0:
        return curves
    span = float(np.ptp(curves.reshape(-1, 2), axis=0).max()) or 1.0
    # direction-free key: the centroid of the edge's points and its two ends, sorted
    mid = curves.mean(axis=1)
    a, b = curves[:, 0], curves[:, -1]
    first = (a[:, 0] < b[:, 0]) | ((a[:, 0] == b[:, 0]) & (a[:, 1] <= b[:, 1]))
    lo, hi = np.where(first[:, None], a, b), np.where(first[:, None], b, a)
    key = np.round(np.column_stack([mid, lo, hi]) / (span * tol * 1e3), 0)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    return curves[counts[inverse.ravel()] == 1]


def affine_fit(points: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Coefficients (a, b, c) of the least-squares plane a + b x + c y through the finite
    values: ψ is defined up to such a plane, which carries no stress (docs/theory.md §5)."""
    ok = np.isfinite(values)
    A = np.column_stack([np.ones(ok.sum()), points[ok, 0], points[ok, 1]])
    coef, *_ = np.linalg.lstsq(A, values[ok], rcond=None)
    return coef


def remove_gauge(points: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ψ less its least-squares affine part, and the part removed (a, b, c)."""
    coef = affine_fit(points, values)
    return values - (coef[0] + coef[1] * points[:, 0] + coef[2] * points[:, 1]), coef


def loop_faces(net) -> tuple[np.ndarray, np.ndarray]:
    """The loops as polygons in VTK's flat face layout ([n, ids...] per loop) over the points
    r^ℓ + t^c_ℓ, each loop's points sorted by angle; and the points (loop CSR order)."""
    owner = np.repeat(np.arange(net.N_L), net.loop_z)
    angle = np.arctan2(net.loop_t[:, 1], net.loop_t[:, 0])
    order = np.lexsort((angle, owner))
    pts = (net.loop_centers[owner] + net.loop_t)[order]
    return flat_cells(net.loop_z), pts


def flat_cells(sizes) -> np.ndarray:
    """VTK's flat cell layout ([n, ids...] per cell) for cells of these sizes over points
    numbered in order, built without a Python loop."""
    sizes = np.asarray(sizes, dtype=np.int64)
    heads = np.concatenate([[0], np.cumsum(sizes + 1)[:-1]])
    flat = np.empty(int(sizes.sum() + len(sizes)), dtype=np.int64)
    mask = np.ones(len(flat), bool)
    mask[heads] = False
    flat[heads] = sizes
    flat[mask] = np.arange(int(sizes.sum()))
    return flat


def chain_segments(net) -> np.ndarray:
    """Each contact's branch as a segment (C, 2, 2), drawn from the first grain by the
    minimum-image branch vector (no segment crosses a periodic box)."""
    start = net.packing.centers[net.pairs[:, 0]]
    return np.stack([start, start + net.branch], axis=1)
