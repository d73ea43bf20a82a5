"""Backend ``mfem``: high-order continuous finite elements on gmsh meshes, or numpy grids for
structured rectangles (docs/theory.md §4).

Mixed form of Ciarlet–Raviart type (docs/theory.md §4): unknowns ψ and w = F:∇∇ψ, both in the
order-p H1 space V_p; with F:∇∇ψ = ∇·(F∇ψ) - (∇·F)·∇ψ,

    ∫ w q + ∫ (F∇ψ)·∇q + ∫ ((∇·F)·∇ψ) q = ∮ (n·F·∇ψ_b) q      for all q in V_p
    ∫ ∇w·∇v = -∫ f v                                          for v in V_p, v = 0 on ∂Ω
    ψ = g on ∂Ω (strongly, nodal interpolation)

where (g, ∇ψ_b) is the boundary data from the tractions (docs/theory.md §5). Rates for smooth ψ:
‖ψ - ψ_h‖ = O(h^{p+1}), ‖σ - σ_h‖ = O(h^{p-1}) (σ from the element-wise second derivatives
of ψ_h, docs/theory.md §1). Boundary ψ dofs are eliminated; for p ≥ 3 the element-interior
(bubble) unknowns are condensed out element by element (batched numpy); the rest (w and
interior ψ) are interleaved per node and the non-symmetric system is factorised (mfem_linalg:
dense LAPACK LU when small, scipy's SuperLU otherwise; or GMRES with an incomplete-LU
preconditioner). The residual of the full system is checked against residual_tol.

mfem and gmsh are imported only when the backend solves (a run with another backend never
loads them; a structured rectangle never loads gmsh).
"""

from __future__ import annotations

import time
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from workbench import Backend, Params, QuadratureSample, SampleMesh, Solution, hookimpl
from workbench.continuum.equation_type import require_elliptic
from workbench.continuum.fabric import eigenvalues
from workbench.continuum.problem import Problem
from workbench.continuum.stress import stress_from_hessian
from workbench.errors import SolverError

from .mfem_linalg import linear_solve

Point = list[float]


#: refine_h may be at most this many times finer than h
MIN_REFINE_RATIO = 1e-3


class MFEMParams(Params):
    h: float = Field(gt=0, description="target mesh size (gmsh)")
    order: int = Field(default=3, ge=2, le=8, description="polynomial order p of ψ and w")
    linear_solver: Literal["direct", "iterative"] = "direct"
    residual_tol: float = Field(default=1e-8, gt=0)
    refine: list[Point] = Field(default_factory=list,
                                description="points near which the mesh is refined")
    refine_h: float | None = Field(default=None, gt=0,
                                   description="mesh size at the refine points (default h/4; "
                                               "at least h/1000)")
    refine_grade: float = Field(default=0.5, gt=0, description="size growth per unit distance")
    structured: bool = Field(default=False,
                             description="rectangles: structured grid of n×n squares, each split "
                                         "into two triangles (n = side/h)")
    curved: bool = Field(default=True, description="bend boundary edges onto curved boundaries")
    condense: bool = Field(default=True,
                           description="eliminate element-interior dofs before the global solve")
    condition_limit: float = Field(
        default=1e14, gt=0, description="largest accepted 1-norm condition estimate of the "
                                        "factorised system (direct solver)")
    allow_ill_conditioned: bool = Field(
        default=False, description="a condition estimate above condition_limit is a warning "
                                   "in the solution info instead of an error")
    target_error: float | None = Field(
        default=None, ge=1e-12, lt=1,
        description="σ relative L2 error wanted (at least 1e-12: round-off floors the error "
                    "near 1e-11): p (from order up to 8), then h, are raised until the p/p+1 "
                    "estimate meets it, each step within max_unknowns")
    chunk: int = Field(default=2048, ge=64, description="elements per batched assembly block")

    @model_validator(mode="after")
    def _refine_h_within_reach(self):
        if self.refine_h is not None and self.refine_h < self.h * MIN_REFINE_RATIO:
            raise ValueError(f"refine_h = {self.refine_h:g} is finer than "
                             f"h/{1 / MIN_REFINE_RATIO:g} = {self.h * MIN_REFINE_RATIO:g} "
                             f"(h = {self.h:g}); gmsh grades "
                             "the mesh from refine_h to h, and a finer size than that does not "
                             "mesh in a bounded time")
        return self


class MFEMSolution(Solution):
    """ψ and w in V_p on the curved mesh; σ from ∇∇ψ element by element."""

    def __init__(self, disc, psi: np.ndarray, w: np.ndarray, dofs: int, residual: float,
                 info: dict):
        super().__init__("mfem", dofs, residual, info)
        self.disc = disc
        self.psi_coef = psi
        self.w_coef = w
        self._tree = None

    def _at(self, points: np.ndarray):
        from scipy.spatial import cKDTree

        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if self._tree is None:
            self._tree = cKDTree(self.disc.X[:, :3].mean(axis=1))
        e, R, inside = self.disc.locate(pts, self._tree)
        _, u, _, hess = self.disc.fields(self.psi_coef, e, R, shared=False)
        far = inside < -0.05  # well outside every nearby element: not in Ω
        return u, hess, far

    def psi(self, points: np.ndarray) -> np.ndarray:
        u, _, far = self._at(points)
        return np.where(far, np.nan, u)

    def stress(self, points: np.ndarray) -> np.ndarray:
        _, hess, far = self._at(points)
        return np.where(far[:, None], np.nan, stress_from_hessian(hess))

    def quadrature(self) -> QuadratureSample:
        from .mfem_fe import triangle_rule

        d = self.disc
        R, wq = triangle_rule(2 * d.order + 4)
        pts, ws, ps, ss = [], [], [], []
        for e in _chunks(d.ne, 4096):
            g, u, _, hess = d.fields(self.psi_coef, e, R, shared=True)
            pts.append(g.x.reshape(-1, 2))
            ws.append((np.abs(g.det) * wq).ravel())
            ps.append(u.ravel())
            ss.append(stress_from_hessian(hess.reshape(-1, 3)))
        return QuadratureSample(np.concatenate(pts), np.concatenate(ws), np.concatenate(ps),
                                np.concatenate(ss))

    def sample_mesh(self) -> SampleMesh:
        d = self.disc
        n = max(d.order, 2)
        R, tris = lattice(n)
        g, u, _, hess = d.fields(self.psi_coef, np.arange(d.ne), R, shared=True)
        x = g.x
        cells = (tris[None, :, :] + len(R) * np.arange(d.ne)[:, None, None]).reshape(-1, 3)
        return SampleMesh(x.reshape(-1, 2), [("triangle", cells)], u.ravel(),
                          stress_from_hessian(hess.reshape(-1, 3)), order=n)


def lattice(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Points (i/n, j/n), i + j ≤ n, of the reference triangle and its n² sub-triangles."""
    ij = [(i, j) for j in range(n + 1) for i in range(n + 1 - j)]
    index = {p: k for k, p in enumerate(ij)}
    tris = []
    for j in range(n):
        for i in range(n - j):
            tris.append((index[(i, j)], index[(i + 1, j)], index[(i, j + 1)]))
            if i + j < n - 1:
                tris.append((index[(i + 1, j)], index[(i + 1, j + 1)], index[(i, j + 1)]))
    return np.array(ij, dtype=float) / n, np.array(tris, dtype=np.int64)


def _chunks(n: int, size: int):
    for start in range(0, n, size):
        yield np.arange(start, min(start + size, n))


def assemble(disc, problem: Problem, chunk: int = 2048):
    """Element matrices (ne, nd, nd; row = test function) M (w q), A = K + C ((F∇ψ)·∇q +
    ((∇·F)·∇ψ) q), L (∇w·∇v), and the global load vectors ∫ f v and ∮ (n·F·∇ψ_b) q, all
    by batched element kernels (docs/theory.md §4). Straight elements on which F is
    constant take M, L and A from the order's reference matrices (exact: the Jacobian is
    constant there); the others are integrated at the quadrature points."""
    p = disc.order
    R, wq, B, dB, _ = disc.basis.at_rule(2 * p + 2)
    nd = disc.basis.ndof
    Mv = np.empty((disc.ne, nd, nd))
    Av = np.empty_like(Mv)
    Lv = np.empty_like(Mv)
    fvec = np.zeros(disc.ndofs)
    min_eig = np.inf
    for e in _chunks(disc.ne, chunk):
        g = disc.geometry(e, B, dB, shared=True)
        W = np.abs(g.det) * wq                                      # (m, r)
        m, nr = W.shape
        fab = problem.fabric.evaluate(g.x.reshape(-1, 2))           # all quadrature points
        F = fab.F.reshape(m, nr, 2, 2)
        div = fab.div.reshape(m, nr, 2)
        min_eig = min(min_eig, float(eigenvalues(fab.F)[0].min()))
        ref = ~disc.curved_elem[e] & np.all(F == F[:, :1], axis=(1, 2, 3)) \
            & np.all(div == 0.0, axis=(1, 2))
        if ref.any():
            Mv[e[ref]], Av[e[ref]], Lv[e[ref]] = _reference_kernels(
                disc.basis, 2 * p + 2, g.Jinv[ref, 0], np.abs(g.det[ref, 0]), F[ref, 0])
        q = np.nonzero(~ref)[0]
        if len(q):
            Mv[e[q]], Av[e[q]], Lv[e[q]] = _quadrature_kernels(
                B, dB, W[q], g.Jinv[q], F[q], div[q])
        if problem.rhs is not None:
            x = g.x.reshape(-1, 2)
            f = problem.rhs(x[:, 0], x[:, 1]).reshape(len(e), len(wq))
            fvec += np.bincount(disc.dofs[e].ravel(), ((W * f) @ B).ravel(),
                                minlength=disc.ndofs)
    return Mv, Av, Lv, fvec, boundary_load(disc, problem), min_eig


def _reference_kernels(basis, rule: int, Jinv: np.ndarray, det: np.ndarray, F: np.ndarray):
    """M, A, L of affine elements with constant F: |det J| times the reference mass matrix,
    and the reference stiffness matrices ∫ ∂̂_a φ_k ∂̂_b φ_l weighted by the entries of
    J⁻¹ F J⁻ᵀ (resp. J⁻¹ J⁻ᵀ) — one small matrix product for all elements."""
    Mref, Kref = reference_matrices(basis, rule)                    # (nd, nd), (4, nd²)
    nd = basis.ndof
    CA = np.matmul(np.matmul(Jinv, F), np.swapaxes(Jinv, -1, -2)) * det[:, None, None]
    CL = np.matmul(Jinv, np.swapaxes(Jinv, -1, -2)) * det[:, None, None]
    A = (CA.reshape(-1, 4) @ Kref).reshape(-1, nd, nd)
    L = (CL.reshape(-1, 4) @ Kref).reshape(-1, nd, nd)
    return det[:, None, None] * Mref, A, L


def reference_matrices(basis, rule: int) -> tuple[np.ndarray, np.ndarray]:
    """The order's reference mass matrix and the four ∫ ∂̂_a φ_k ∂̂_b φ_l (a, b = ξ, η) as
    rows of (4, nd²), computed once per order and rule."""
    def make():
        _, w, B, dB, _ = basis.at_rule(rule)
        return (B.T * w) @ B, np.einsum("r,rka,rlb->abkl", w, dB, dB).reshape(4, -1)

    return basis.table(("reference", rule), make)


def _quadrature_kernels(B, dB, W, Jinv, F, div):
    """M, A, L by quadrature at every point (curved elements or F varying), as batched
    matmuls over (quadrature point, component)."""
    m, nr = W.shape
    nd = B.shape[1]
    # physical gradients ∇φ_k = J^{-T} ∇̂φ_k, (m, r, k, d)
    G = dB[None, :, :, 0, None] * Jinv[:, :, None, 0, :] \
        + dB[None, :, :, 1, None] * Jinv[:, :, None, 1, :]
    BW = (W[:, :, None] * B[None]).transpose(0, 2, 1)               # (m, k, r)
    GW = (W[:, :, None, None] * G).transpose(0, 2, 1, 3).reshape(m, nd, 2 * nr)
    FG = np.matmul(G, np.swapaxes(F, -1, -2))                       # F ∇φ_l, (m, r, l, i)
    DG = np.matmul(G, div[..., None])[..., 0]                       # (∇·F)·∇φ_l
    Gt = G.transpose(0, 1, 3, 2).reshape(m, 2 * nr, nd)
    return (BW @ B, GW @ FG.transpose(0, 1, 3, 2).reshape(m, 2 * nr, nd) + BW @ DG,
            GW @ Gt)


def boundary_load(disc, problem: Problem) -> np.ndarray:
    """∮ (n·F·∇ψ_b) q on the (curved) boundary edges (docs/theory.md §4, §5)."""
    from .mfem_fe import LOCAL_EDGES, REF_VERTICES, segment_rule

    t, wt = segment_rule(2 * disc.order + 2)
    bvec = np.zeros(disc.ndofs)
    for le, (i, j) in enumerate(LOCAL_EDGES):
        sel = np.nonzero(disc.edge_local == le)[0]
        if len(sel) == 0:
            continue
        e = disc.edge_elem[sel]
        dv = REF_VERTICES[j] - REF_VERTICES[i]
        Bs, dBs = _edge_tables(disc.basis, le, t)
        Xe = disc.X[e]
        x = np.matmul(Bs[None], Xe)
        T = np.matmul((dBs @ dv)[None], Xe)                         # dx/dt along the edge
        ds = np.linalg.norm(T, axis=-1)
        n = np.stack([T[..., 1], -T[..., 0]], axis=-1) / ds[..., None]  # outward (CCW walk)
        xb = x.reshape(-1, 2)
        bent = np.repeat(np.isin(sel, disc.boundary_curved), len(t))  # others lie on ∂Ω
        if bent.any():
            xb = xb.copy()
            xb[bent] = disc.project_boundary(xb[bent], np.repeat(sel, len(t))[bent])
        _, grad_b = problem.boundary.evaluate(xb)
        F = problem.fabric.evaluate(x.reshape(-1, 2)).F
        flux = np.einsum("ni,nij,nj->n", n.reshape(-1, 2), F, grad_b).reshape(len(e), len(t))
        bvec += np.bincount(disc.dofs[e].ravel(), ((flux * ds * wt) @ Bs).ravel(),
                            minlength=disc.ndofs)
    return bvec


def _edge_tables(basis, le: int, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Basis values and gradients at the Gauss points t of local edge le (once per order)."""
    from .mfem_fe import LOCAL_EDGES, REF_VERTICES

    i, j = LOCAL_EDGES[le]
    return basis.table(("edge", le, len(t)), lambda: basis.eval(
        REF_VERTICES[i] + t[:, None] * (REF_VERTICES[j] - REF_VERTICES[i]))[:2])


def global_matrix(disc, Ke: np.ndarray):
    """Sum of element matrices (ne, nd, nd) into a global CSR matrix."""
    import scipy.sparse as sps

    nd = Ke.shape[1]
    rows = np.repeat(disc.dofs[:, :, None], nd, axis=2)
    cols = np.repeat(disc.dofs[:, None, :], nd, axis=1)
    return sps.csr_matrix((Ke.ravel(), (rows.ravel(), cols.ravel())),
                          shape=(disc.ndofs, disc.ndofs))


def solve_system(disc, Mv, Av, Lv, fvec, bvec, g_b, params: MFEMParams):
    """Eliminate the boundary ψ dofs, interleave (w_i, ψ_i) per node, solve; returns w, ψ,
    the relative residual, the system size and timing/nnz info."""
    import scipy.sparse as sps

    M, A, L = (global_matrix(disc, K) for K in (Mv, Av, Lv))
    N = disc.ndofs
    bd = disc.boundary
    interior = np.nonzero(~bd)[0]
    psi = np.zeros(N)
    psi[bd] = g_b
    # q-rows: M w + A[:, I] ψ_I = b - A[:, B] g ;  v-rows: L[I, :] w = -f_I
    rhs_q = bvec - A[:, bd] @ g_b
    rhs_v = -fvec[interior]
    K = sps.bmat([[M, A[:, interior]], [L[interior, :], None]], format="csr")
    rhs = np.concatenate([rhs_q, rhs_v])
    w, psi[interior], residual, info = _solve_interleaved(K, rhs, N, interior, params)
    return w, psi, residual, K.shape[0], info


def solve_condensed(disc, Mv, Av, Lv, fvec, bvec, g_b, params: MFEMParams):
    """The same system with the element-interior (bubble) unknowns (w_b, ψ_b) eliminated
    element by element first (static condensation): bubble rows and columns couple only
    within their element, so they are eliminated by batched numpy solves, the Schur
    complements are summed into a system on the edge/vertex dofs (about half the unknowns
    at p = 6), and the bubbles are recovered afterwards. The residual reported is that of
    the full, uncondensed system.

    Per element, with s = skeleton and b = bubble dofs, the rows v_b (L_bs w_s + L_bb w_b =
    -f_b) give w_b = W_c + W_w w_s, then the rows q_b (M_b· w + A_b· ψ = b_b) give
    ψ_b = P_c + P_w w_s + P_ψ ψ_s: only L_bb and A_bb are inverted (the block [[M_bb, A_bb],
    [L_bb, 0]] is invertible exactly when they are), and the condensed v-rows keep no
    ψ-columns."""
    import scipy.sparse as sps

    basis = disc.basis
    Is, Ib = basis.skeleton, basis.interior
    ns, nb = len(Is), len(Ib)
    bub = disc.dofs[:, Ib]                                            # (ne, nb) global
    sk_dofs = disc.dofs[:, Is]
    psi_known = np.zeros(disc.ndofs)
    psi_known[disc.boundary] = g_b
    loc = np.concatenate([Is, Ib])
    nd, ne = basis.ndof, disc.ne
    flat = (loc[:, None] * nd + loc[None, :]).ravel()
    Ww = np.empty((ne, nb, ns))
    Wc = np.empty((ne, nb))
    Pw, Pp = np.empty_like(Ww), np.empty_like(Ww)
    Pc = np.empty_like(Wc)
    Sqw, Sqp, Svw = (np.empty((ne, ns, ns)) for _ in range(3))
    rq, rv = np.empty((ne, ns)), np.empty((ne, ns))
    for e in _chunks(ne, params.chunk):  # bounded memory at high p on large meshes
        blk = slice(e[0], e[-1] + 1)  # chunks are ranges; skeleton dofs first
        M, A, L = (np.take(K.reshape(ne, -1)[blk], flat, axis=1).reshape(-1, nd, nd)
                   for K in (Mv, Av, Lv))
        Mss, Msb, Mbs, Mbb = M[:, :ns, :ns], M[:, :ns, ns:], M[:, ns:, :ns], M[:, ns:, ns:]
        Ass, Asb, Abs, Abb = A[:, :ns, :ns], A[:, :ns, ns:], A[:, ns:, :ns], A[:, ns:, ns:]
        Lss, Lsb, Lbs, Lbb = L[:, :ns, :ns], L[:, :ns, ns:], L[:, ns:, :ns], L[:, ns:, ns:]
        Y = np.linalg.solve(Lbb, np.concatenate([-fvec[bub[e]][:, :, None], -Lbs], axis=2))
        Wc[e], Ww[e] = Y[:, :, 0], Y[:, :, 1:]
        rhs = np.concatenate([(bvec[bub[e]] - (Mbb @ Wc[e][:, :, None])[:, :, 0])[:, :, None],
                              -(Mbs + Mbb @ Ww[e]), -Abs], axis=2)
        Z = np.linalg.solve(Abb, rhs)
        Pc[e], Pw[e], Pp[e] = Z[:, :, 0], Z[:, :, 1:ns + 1], Z[:, :, ns + 1:]
        Sqw[e] = Mss + Msb @ Ww[e] + Asb @ Pw[e]
        Sqp[e] = Ass + Asb @ Pp[e]
        Svw[e] = Lss + Lsb @ Ww[e]
        # the bubbles' loads, and the lifting of the boundary values ψ = g on ψ-columns
        rq[e] = -(Msb @ Wc[e][:, :, None] + Asb @ Pc[e][:, :, None]
                  + Sqp[e] @ psi_known[sk_dofs[e]][:, :, None])[:, :, 0]
        rv[e] = -(Lsb @ Wc[e][:, :, None])[:, :, 0]
    # skeleton unknowns interleaved per node (w_i, ψ_i), which keeps the LU fill of the
    # saddle-point matrix low; boundary ψ (known) and the v-rows of boundary nodes dropped
    N = disc.ndofs
    is_skel = np.ones(N, dtype=bool)
    is_skel[bub.ravel()] = False
    skel = np.nonzero(is_skel)[0]
    inner = ~disc.boundary[skel]
    pos_w = np.arange(len(skel)) + np.cumsum(inner) - inner
    pos_psi = np.where(inner, pos_w + 1, -1)
    n = len(skel) + int(inner.sum())
    node = np.full(N, -1, dtype=np.int64)
    node[skel] = np.arange(len(skel))
    iw, ip = pos_w[node[sk_dofs]], pos_psi[node[sk_dofs]]            # (ne, ns)
    rows, cols, vals = [], [], []
    for S, r, c in ((Sqw, iw, iw), (Sqp, iw, ip), (Svw, ip, iw)):
        R = np.repeat(r, ns, axis=1).ravel()
        C = np.repeat(c[:, None, :], ns, axis=1).ravel()
        keep = np.nonzero((R >= 0) & (C >= 0))[0]
        rows.append(R[keep])
        cols.append(C[keep])
        vals.append(S.ravel()[keep])
    K = sps.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(n, n))
    b = np.zeros(n)
    b[pos_w] = bvec[skel]
    b[pos_psi[inner]] = -fvec[skel[inner]]
    b += np.bincount(iw.ravel(), rq.ravel(), minlength=n)
    b += np.bincount(ip[ip >= 0], rv[ip >= 0], minlength=n)
    x, _, info = linear_solve(K, b, params)
    w = np.zeros(N)
    psi = psi_known.copy()
    w[skel] = x[pos_w]
    psi[skel[inner]] = x[pos_psi[inner]]
    ws, ps = w[sk_dofs][:, :, None], psi[sk_dofs][:, :, None]
    w[bub] = Wc + (Ww @ ws)[:, :, 0]
    psi[bub] = Pc + (Pw @ ws + Pp @ ps)[:, :, 0]
    residual = full_residual(disc, Mv, Av, Lv, fvec, bvec, w, psi)
    if not residual <= params.residual_tol:   # NaN (an overflow) fails too
        raise SolverError(f"mfem: the condensed solve left a relative residual {residual:.3g} "
                          f"in the full system, above residual_tol = {params.residual_tol:g}")
    info["condensed_unknowns"] = int(n)
    n_full = int(N + (~disc.boundary).sum())
    return w, psi, residual, n_full, info


def full_residual(disc, Mv, Av, Lv, fvec, bvec, w, psi) -> float:
    """‖K x - b‖/‖b‖ of the uncondensed system (boundary ψ eliminated), by element matvecs."""
    dofs = disc.dofs
    we, pe = w[dofs][:, :, None], psi[dofs][:, :, None]
    inner = ~disc.boundary
    pb = np.where(disc.boundary, psi, 0.0)[dofs][:, :, None]

    def summed(Ke, xe):
        return np.bincount(dofs.ravel(), (Ke @ xe).ravel(), minlength=disc.ndofs)

    rq = summed(Mv, we) + summed(Av, pe)
    rv = summed(Lv, we)
    # the right-hand side with the boundary lifting, as the uncondensed path forms it
    b = np.concatenate([bvec - summed(Av, pb), -fvec[inner]])
    r = np.concatenate([rq - bvec, rv[inner] + fvec[inner]])
    return float(np.linalg.norm(r) / max(np.linalg.norm(b), 1e-300))


def _solve_interleaved(K, rhs: np.ndarray, n_w: int, psi_nodes: np.ndarray, params):
    """Solve K x = rhs with unknowns and equations interleaved per node (w_i, ψ_i), which
    keeps the LU fill of the saddle-point matrix low; x = [w (n_w), ψ at psi_nodes].
    Returns w, ψ, the residual and the solver info."""
    key = np.concatenate([2 * np.arange(n_w), 2 * psi_nodes + 1])
    perm = np.argsort(key, kind="stable")
    x, residual, info = linear_solve(K[perm][:, perm].tocsc(), rhs[perm], params)
    sol = np.empty_like(x)
    sol[perm] = x
    return sol[:n_w], sol[n_w:], residual, info


def mesher_for(domain, params: MFEMParams):
    """The mesher of a solve: a numpy grid for structured rectangles without refinement
    points (gmsh is not loaded), gmsh otherwise."""
    if params.structured and domain.shape == "rectangle" and not params.refine:
        from stressgeo_plugins.meshing.structured import StructuredMesher as Mesher
    else:
        from stressgeo_plugins.meshing.gmsh_mesh import GmshMesher as Mesher
    return Mesher(domain, params.h, refine=params.refine, refine_h=params.refine_h,
                  refine_grade=params.refine_grade, structured=params.structured)


class MFEMBackend(Backend):
    name = "mfem"
    requires = {"mfem": "pip install 'stressgeo[mfem]'", "gmsh": "pip install 'stressgeo[mfem]'"}
    description = ("high-order H1 finite elements (mixed ψ, w = F:∇∇ψ form) on curved gmsh "
                   "meshes, MFEM's H1 triangle, LU (LAPACK or SuperLU)")
    Params = MFEMParams
    shapes = ("rectangle", "polygon", "disk", "annulus", "file")

    def solve(self, problem: Problem, params: MFEMParams) -> MFEMSolution:
        if params.target_error is not None:
            from .mfem_adaptive import solve_to_target

            return solve_to_target(self, problem, params)
        return self.solve_once(problem, params)

    def solve_once(self, problem: Problem, params: MFEMParams) -> MFEMSolution:
        """One solve at the given order and mesh size."""
        from .mfem_fe import Discretisation

        times: dict[str, float] = {}
        cpu0 = time.process_time()
        t0 = time.perf_counter()
        with mesher_for(problem.domain, params) as mesher:
            times["mesh_seconds"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            disc = Discretisation(mesher, params.order, curved=params.curved)
            # the verdict's certificate (at the nodes for a domain only gmsh knows)
            require_elliptic(problem.fabric, problem.domain, "mfem", disc.coords)
            times["space_seconds"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            M, A, L, fvec, bvec, min_eig = assemble(disc, problem, params.chunk)
            g_b, _ = problem.boundary.evaluate(disc.coords[disc.boundary])
            times["assembly_seconds"] = time.perf_counter() - t0
        condense = params.condense and len(disc.basis.interior) > 0
        solve = solve_condensed if condense else solve_system
        w, psi, residual, n, sinfo = solve(disc, M, A, L, fvec, bvec, g_b, params)
        times["cpu_seconds"] = time.process_time() - cpu0  # this process, mesh to solution
        lm = disc.linear
        info = {"order": params.order, "elements": int(disc.ne),
                "vertices": int(len(lm.vertices)), "space_dofs": int(disc.ndofs),
                "boundary_dofs": int(disc.boundary.sum()),
                "curved_edges": int(len(disc.curved_edges)), "parts": lm.parts,
                "solver_kind": params.linear_solver, "condensed": condense,
                "min_fabric_eigenvalue": min_eig,
                **times, **sinfo}
        return MFEMSolution(disc, psi, w, dofs=n, residual=residual, info=info)


@hookimpl
def stressgeo_backends():
    return [MFEMBackend]
