"""Backend ``fd``: second-order finite differences on a rectangle (scipy fallback).

Unknowns are ψ on the grid nodes plus one ring of ghost nodes. Interior nodes carry the
discrete Δ_h(F:∇∇_h ψ) = f (the 5-point Laplacian of w = F:∇∇ψ, itself taken with central
second differences at every node, boundary nodes included through the ghosts). Boundary nodes
carry ψ = g, the ghost ring carries a third-order one-sided normal derivative, and each ghost
corner the mixed derivative ψ_xy at the corner, read off the boundary data along the sides.
The count is square; the non-symmetric system is solved with a sparse LU factorisation.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from workbench import Backend, Params, QuadratureSample, SampleMesh, Solution, hookimpl
from workbench.continuum.equation_type import require_elliptic
from workbench.continuum.fabric import eigenvalues
from workbench.continuum.problem import Problem
from workbench.continuum.stress import stress_from_hessian
from workbench.errors import SolverError
from workbench.services.factors import splu

# one-sided 4th-order first derivative weights on 5 points
ONE_SIDED = np.array([-25.0, 48.0, -36.0, 16.0, -3.0]) / 12.0


class FDParams(Params):
    h: float = Field(gt=0, description="grid spacing")
    residual_tol: float = Field(default=1e-8, gt=0)


class Grid:
    """Node numbering of the (nx+1)×(ny+1) grid and its ghost ring."""

    def __init__(self, bounds, h):
        x0, y0, x1, y1 = bounds
        self.nx = max(int(round((x1 - x0) / h)), 4)
        self.ny = max(int(round((y1 - y0) / h)), 4)
        self.hx, self.hy = (x1 - x0) / self.nx, (y1 - y0) / self.ny
        self.xs = np.linspace(x0, x1, self.nx + 1)
        self.ys = np.linspace(y0, y1, self.ny + 1)
        self.size = (self.nx + 3) * (self.ny + 3)
        self.n_nodes = (self.nx + 1) * (self.ny + 1)

    def ext(self, i, j):
        """Index of node (i, j), i in [-1, nx+1], in the extended vector."""
        return (np.asarray(i) + 1) * (self.ny + 3) + (np.asarray(j) + 1)

    def node(self, i, j):
        return np.asarray(i) * (self.ny + 1) + np.asarray(j)

    def nodes(self, imin=0, imax=None, jmin=0, jmax=None):
        imax = self.nx if imax is None else imax
        jmax = self.ny if jmax is None else jmax
        I, J = np.meshgrid(np.arange(imin, imax + 1), np.arange(jmin, jmax + 1), indexing="ij")
        return I.ravel(), J.ravel()

    def points(self, i, j):
        return np.stack([self.xs[i], self.ys[j]], axis=1)


def stencil(rows_i, rows_j, terms, index, n_cols):
    """Sparse matrix whose row r applies Σ c ψ(i_r + di, j_r + dj) for (di, dj, c) in terms."""
    import scipy.sparse as sps  # here, not at import: a run without an fd solve skips it

    n = len(rows_i)
    r = np.tile(np.arange(n), len(terms))
    c = np.concatenate([index(rows_i + di, rows_j + dj) for di, dj, _ in terms])
    v = np.concatenate([np.full(n, cf, dtype=float) for _, _, cf in terms])
    return sps.csr_matrix((v, (r, c)), shape=(n, n_cols))


def second_derivatives(g: Grid, I, J):
    E = g.size
    hx2, hy2 = g.hx**2, g.hy**2
    dxx = stencil(I, J, [(1, 0, 1 / hx2), (0, 0, -2 / hx2), (-1, 0, 1 / hx2)], g.ext, E)
    dyy = stencil(I, J, [(0, 1, 1 / hy2), (0, 0, -2 / hy2), (0, -1, 1 / hy2)], g.ext, E)
    q = 1 / (4 * g.hx * g.hy)
    dxy = stencil(I, J, [(1, 1, q), (1, -1, -q), (-1, 1, -q), (-1, -1, q)], g.ext, E)
    return dxx, dyy, dxy


class FDSolution(Solution):
    def __init__(self, grid: Grid, psi, stress, dofs, residual, info):
        super().__init__("fd", dofs, residual, info)
        self.grid = grid
        self._psi = psi.reshape(grid.nx + 1, grid.ny + 1)
        self._stress = stress.reshape(grid.nx + 1, grid.ny + 1, 3)
        self._interp = None

    def _interpolators(self):
        """Interpolating bicubic splines (a direct solve, no iteration): ψ and the nodal σ
        the solve reported are reproduced at the nodes to rounding, and a smooth field is
        sampled between them with an O(h⁴) interpolation error, below the O(h²) of the
        solve."""
        if self._interp is None:
            from scipy.interpolate import RectBivariateSpline

            xs, ys = self.grid.xs, self.grid.ys
            kx, ky = min(3, len(xs) - 1), min(3, len(ys) - 1)

            def spline(values):
                return RectBivariateSpline(xs, ys, values, kx=kx, ky=ky, s=0)

            self._interp = (spline(self._psi),
                            [spline(self._stress[..., c]) for c in range(3)])
        return self._interp

    def _inside(self, points) -> np.ndarray:
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        g = self.grid
        slack = 1e-9 * max(g.xs[-1] - g.xs[0], g.ys[-1] - g.ys[0])
        outside = ((pts[:, 0] < g.xs[0] - slack) | (pts[:, 0] > g.xs[-1] + slack)
                   | (pts[:, 1] < g.ys[0] - slack) | (pts[:, 1] > g.ys[-1] + slack))
        if outside.any():
            k = int(np.argmax(outside))
            raise ValueError(f"fd: point ({pts[k, 0]:.6g}, {pts[k, 1]:.6g}) lies outside the "
                             f"grid [{g.xs[0]:.6g}, {g.xs[-1]:.6g}] × "
                             f"[{g.ys[0]:.6g}, {g.ys[-1]:.6g}]")
        return pts

    def psi(self, points):
        pts = self._inside(points)
        return self._interpolators()[0].ev(pts[:, 0], pts[:, 1])

    def stress(self, points):
        pts = self._inside(points)
        return np.column_stack([s.ev(pts[:, 0], pts[:, 1]) for s in self._interpolators()[1]])

    def quadrature(self):
        g = self.grid
        wx = np.full(g.nx + 1, g.hx)
        wx[[0, -1]] *= 0.5
        wy = np.full(g.ny + 1, g.hy)
        wy[[0, -1]] *= 0.5
        I, J = g.nodes()
        return QuadratureSample(g.points(I, J), np.outer(wx, wy).ravel(), self._psi.ravel(),
                                self._stress.reshape(-1, 3))

    def sample_mesh(self):
        g = self.grid
        I, J = g.nodes(0, g.nx - 1, 0, g.ny - 1)
        quads = np.stack([g.node(I, J), g.node(I + 1, J), g.node(I + 1, J + 1),
                          g.node(I, J + 1)], axis=1)
        Ia, Ja = g.nodes()
        return SampleMesh(g.points(Ia, Ja), [("quad", quads)], self._psi.ravel(),
                          self._stress.reshape(-1, 3))


class FiniteDifferenceBackend(Backend):
    name = "fd"
    description = "second-order finite differences on rectangles, sparse LU (scipy)"
    Params = FDParams
    shapes = ("rectangle",)

    def estimate_unknowns(self, domain, params: FDParams) -> int:
        """The grid's unknowns (nodes and ghost ring), counted as Grid counts them, without
        building anything."""
        x0, y0, x1, y1 = domain.params["bounds"]
        nx, ny = (max(round(min((b - a) / params.h, 1e12)), 4) for a, b in ((x0, x1), (y0, y1)))
        return (nx + 3) * (ny + 3)

    def solve(self, problem: Problem, params: FDParams) -> FDSolution:
        import scipy.sparse as sps

        g = Grid(problem.domain.params["bounds"], params.h)
        nx, ny, E = g.nx, g.ny, g.size
        I, J = g.nodes()
        pts = g.points(I, J)
        require_elliptic(problem.fabric, problem.domain, "fd")   # the verdict's certificate
        fab = problem.fabric.evaluate(pts)
        _, lmax = eigenvalues(fab.F)
        dxx, dyy, dxy = second_derivatives(g, I, J)
        Fxx, Fxy, Fyy = fab.F[:, 0, 0], fab.F[:, 0, 1], fab.F[:, 1, 1]
        W = sps.diags(Fxx) @ dxx + sps.diags(2 * Fxy) @ dxy + sps.diags(Fyy) @ dyy

        # interior rows scaled to O(1) like the boundary rows: h⁴ / |F| (a fabric of any
        # magnitude gives the same ψ, and the residual test stays meaningful)
        scale4 = min(g.hx, g.hy) ** 4 / float(lmax.max())
        Ii, Ji = g.nodes(1, nx - 1, 1, ny - 1)
        hx2, hy2 = g.hx**2, g.hy**2
        lap = stencil(Ii, Ji, [(1, 0, 1 / hx2), (-1, 0, 1 / hx2), (0, 1, 1 / hy2),
                               (0, -1, 1 / hy2), (0, 0, -2 / hx2 - 2 / hy2)], g.node, g.n_nodes)
        blocks = [scale4 * (lap @ W)]
        f = problem.rhs
        p_int = g.points(Ii, Ji)
        rhs = [scale4 * f(p_int[:, 0], p_int[:, 1]) if f is not None else np.zeros(len(Ii))]

        # boundary nodes, counter-clockwise from (xmin, ymin), and their data
        on_boundary = (I == 0) | (I == nx) | (J == 0) | (J == ny)
        Ib, Jb = I[on_boundary], J[on_boundary]
        gb, gradb = problem.boundary.evaluate(g.points(Ib, Jb))
        blocks.append(stencil(Ib, Jb, [(0, 0, 1.0)], g.ext, E))
        rhs.append(gb)
        grad = np.zeros((nx + 1, ny + 1, 2))
        grad[Ib, Jb] = gradb

        # ghost ring: the third-order normal derivative (-2ψ_-1 - 3ψ_0 + 6ψ_1 - ψ_2)/(6h),
        # which makes the central second difference at the boundary node second order
        # (a central first difference there would leave w = F:∇∇ψ first order, and σ with it)
        j_all, i_all = np.arange(ny + 1), np.arange(nx + 1)
        for i, s in ((0, 1), (nx, -1)):  # left, right (s: inward direction)
            ii = np.full(ny + 1, i)
            terms = [(-s, 0, -2.0), (0, 0, -3.0), (s, 0, 6.0), (2 * s, 0, -1.0)]
            blocks.append(stencil(ii, j_all, terms, g.ext, E))
            rhs.append(6 * s * g.hx * grad[i, :, 0])
        for j, s in ((0, 1), (ny, -1)):  # bottom, top
            jj = np.full(nx + 1, j)
            terms = [(0, -s, -2.0), (0, 0, -3.0), (0, s, 6.0), (0, 2 * s, -1.0)]
            blocks.append(stencil(i_all, jj, terms, g.ext, E))
            rhs.append(6 * s * g.hy * grad[:, j, 1])

        # ghost corners: 4 hx hy ψ_xy at each corner, ψ_xy from the data along both sides
        k = np.arange(5)
        for i, si in ((0, 1), (nx, -1)):
            for j, sj in ((0, 1), (ny, -1)):
                d_y_psix = sj * ONE_SIDED @ grad[i, j + sj * k, 0] / g.hy
                d_x_psiy = si * ONE_SIDED @ grad[i + si * k, j, 1] / g.hx
                blocks.append(stencil(np.array([i]), np.array([j]),
                                      [(1, 1, 1.0), (1, -1, -1.0), (-1, 1, -1.0),
                                       (-1, -1, 1.0)], g.ext, E))
                rhs.append(np.array([2 * g.hx * g.hy * (d_y_psix + d_x_psiy)]))

        A = sps.vstack(blocks, format="csc")
        b = np.concatenate(rhs)
        if A.shape[0] != A.shape[1]:  # pragma: no cover - a bug, not a user error
            raise SolverError(f"fd: system is {A.shape[0]}×{A.shape[1]}, expected square")
        try:
            lu = splu(A)   # the same factors again when only the loads changed
        except RuntimeError as exc:
            raise SolverError(f"fd: the sparse LU factorisation failed ({exc})") from None
        x = lu.solve(b)
        residual = float(np.linalg.norm(A @ x - b) / max(np.linalg.norm(b), 1e-300))
        if not np.all(np.isfinite(x)) or not residual <= params.residual_tol:
            raise SolverError(f"fd: the linear solve did not converge: relative residual "
                              f"{residual:.3g} exceeds residual_tol = {params.residual_tol:g}")
        psi = x[g.ext(I, J)]
        stress = stress_from_hessian(np.stack([dxx @ x, dyy @ x, dxy @ x], axis=1))
        info = {"grid": [nx + 1, ny + 1], "spacing": [g.hx, g.hy], "nnz": int(A.nnz)}
        return FDSolution(g, psi, stress, dofs=E, residual=residual, info=info)


@hookimpl
def stressgeo_backends():
    return [FiniteDifferenceBackend]
