"""Backend ``mfem``: high-order continuous finite elements on gmsh meshes (docs/theory.md §4).

Mixed form of Ciarlet–Raviart type (docs/theory.md §4): unknowns ψ and w = F:∇∇ψ, both in the
order-p H1 space V_p; with F:∇∇ψ = ∇·(F∇ψ) - (∇·F)·∇ψ,

    ∫ w q + ∫ (F∇ψ)·∇q + ∫ ((∇·F)·∇ψ) q = ∮ (n·F·∇ψ_b) q      for all q in V_p
    ∫ ∇w·∇v = -∫ f v                                          for v in V_p, v = 0 on ∂Ω
    ψ = g on ∂Ω (strongly, nodal interpolation)

where (g, ∇ψ_b) is the boundary data from the tractions (docs/theory.md §5). Rates for smooth ψ:
‖ψ - ψ_h‖ = O(h^{p+1}), ‖σ - σ_h‖ = O(h^{p-1}) (σ from the element-wise second derivatives
of ψ_h, docs/theory.md §1). Boundary ψ dofs are eliminated; for p ≥ 3 the element-interior
(bubble) unknowns are condensed out element by element (batched numpy); the rest (w and
interior ψ) are interleaved per node and the non-symmetric system is factorised by scipy's
sparse LU with a fill-reducing column ordering (or solved by GMRES with an incomplete-LU
preconditioner). The residual of the full system is checked against residual_tol.

mfem and gmsh are imported only when the backend solves (a run with another backend never
loads them).
"""

from __future__ import annotations

import time
from typing import Literal

import numpy as np
from pydantic import Field

from workbench import Backend, Params, QuadratureSample, SampleMesh, Solution, hookimpl
from workbench.continuum.fabric import eigenvalues
from workbench.continuum.problem import Problem
from workbench.continuum.stress import stress_from_hessian
from workbench.errors import FabricError, SolverError

Point = list[float]


class MFEMParams(Params):
    h: float = Field(gt=0, description="target mesh size (gmsh)")
    order: int = Field(default=3, ge=2, le=8, description="polynomial order p of ψ and w")
    linear_solver: Literal["direct", "iterative"] = "direct"
    residual_tol: float = Field(default=1e-8, gt=0)
    refine: list[Point] = Field(default_factory=list,
                                description="points near which the mesh is refined")
    refine_h: float | None = Field(default=None, gt=0,
                                   description="mesh size at the refine points (default h/4)")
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
        default=None, gt=0, lt=1,
        description="σ relative L2 error wanted: p (from order up to 8), then h, are raised "
                    "until the p/p+1 estimate meets it")
    chunk: int = Field(default=2048, ge=64, description="elements per batched assembly block")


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
            x, u, _, hess = d.fields(self.psi_coef, e, R, shared=True)
            B, dB, _ = d.basis.eval(R)
            g = d.geometry(e, B, dB, shared=True)
            pts.append(x.reshape(-1, 2))
            ws.append((np.abs(g.det) * wq).ravel())
            ps.append(u.ravel())
            ss.append(stress_from_hessian(hess.reshape(-1, 3)))
        return QuadratureSample(np.concatenate(pts), np.concatenate(ws), np.concatenate(ps),
                                np.concatenate(ss))

    def sample_mesh(self) -> SampleMesh:
        d = self.disc
        n = max(d.order, 2)
        R, tris = lattice(n)
        x, u, _, hess = d.fields(self.psi_coef, np.arange(d.ne), R, shared=True)
        cells = (tris[None, :, :] + len(R) * np.arange(d.ne)[:, None, None]).reshape(-1, 3)
        return SampleMesh(x.reshape(-1, 2), [("triangle", cells)], u.ravel(),
                          stress_from_hessian(hess.reshape(-1, 3)))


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
    by batched element kernels (docs/theory.md §4)."""
    from .mfem_fe import LOCAL_EDGES, REF_VERTICES, segment_rule, triangle_rule

    p = disc.order
    R, wq = triangle_rule(2 * p + 2)
    B, dB, _ = disc.basis.eval(R)
    nd = disc.basis.ndof
    Mv = np.empty((disc.ne, nd, nd))
    Av = np.empty_like(Mv)
    Lv = np.empty_like(Mv)
    fvec = np.zeros(disc.ndofs)
    min_eig = np.inf
    where_min = None
    for e in _chunks(disc.ne, chunk):
        g = disc.geometry(e, B, dB, shared=True)
        W = np.abs(g.det) * wq                                      # (m, r)
        m, nr = W.shape
        # physical gradients ∇φ_k = J^{-T} ∇̂φ_k, (m, r, k, d)
        G = dB[None, :, :, 0, None] * g.Jinv[:, :, None, 0, :] \
            + dB[None, :, :, 1, None] * g.Jinv[:, :, None, 1, :]
        fab = problem.fabric.evaluate(g.x.reshape(-1, 2))           # all quadrature points
        F = fab.F.reshape(m, nr, 2, 2)
        div = fab.div.reshape(m, nr, 2)
        lmin, _ = eigenvalues(fab.F)
        k = int(np.argmin(lmin))
        if lmin[k] < min_eig:
            min_eig, where_min = float(lmin[k]), g.x.reshape(-1, 2)[k]
        # element matrices as batched matmuls over (quadrature point, component)
        BW = (W[:, :, None] * B[None]).transpose(0, 2, 1)           # (m, k, r)
        GW = (W[:, :, None, None] * G).transpose(0, 2, 1, 3).reshape(m, nd, 2 * nr)
        FG = np.matmul(G, np.swapaxes(F, -1, -2))                   # F ∇φ_l, (m, r, l, i)
        DG = np.matmul(G, div[..., None])[..., 0]                   # (∇·F)·∇φ_l
        Gt = G.transpose(0, 1, 3, 2).reshape(m, 2 * nr, nd)
        Mv[e] = BW @ B
        Av[e] = GW @ FG.transpose(0, 1, 3, 2).reshape(m, 2 * nr, nd) + BW @ DG
        Lv[e] = GW @ Gt
        if problem.rhs is not None:
            x = g.x.reshape(-1, 2)
            f = problem.rhs(x[:, 0], x[:, 1]).reshape(len(e), len(wq))
            np.add.at(fvec, disc.dofs[e], (W * f) @ B)
    if min_eig <= 0:
        raise FabricError(f"mfem: the fabric is not positive definite at ({where_min[0]:.4g}, "
                          f"{where_min[1]:.4g}) (smallest eigenvalue {min_eig:.4g})")
    # boundary term ∮ (n·F·∇ψ_b) q on the curved boundary edges (docs/theory.md §4, §5)
    t, wt = segment_rule(2 * p + 2)
    bvec = np.zeros(disc.ndofs)
    for le, (i, j) in enumerate(LOCAL_EDGES):
        sel = np.nonzero(disc.edge_local == le)[0]
        if len(sel) == 0:
            continue
        e = disc.edge_elem[sel]
        dv = REF_VERTICES[j] - REF_VERTICES[i]
        Rs = REF_VERTICES[i] + t[:, None] * dv
        Bs, dBs, _ = disc.basis.eval(Rs)
        Xe = disc.X[e]
        x = np.matmul(Bs[None], Xe)
        T = np.matmul((dBs @ dv)[None], Xe)                         # dx/dt along the edge
        ds = np.linalg.norm(T, axis=-1)
        n = np.stack([T[..., 1], -T[..., 0]], axis=-1) / ds[..., None]  # outward (CCW walk)
        xb = disc.project_boundary(x.reshape(-1, 2), np.repeat(sel, len(t)))
        _, grad_b = problem.boundary.evaluate(xb)
        F = problem.fabric.evaluate(x.reshape(-1, 2)).F
        flux = np.einsum("ni,nij,nj->n", n.reshape(-1, 2), F, grad_b).reshape(len(e), len(t))
        np.add.at(bvec, disc.dofs[e], np.einsum("er,rk->ek", flux * ds * wt, Bs))
    return Mv, Av, Lv, fvec, bvec, min_eig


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
    within their element, so each element's 2n_b × 2n_b block is inverted in one batched
    numpy solve, the Schur complements are summed into a system on the edge/vertex dofs
    (about half the unknowns at p = 6), and the bubbles are recovered afterwards. The
    residual reported is that of the full, uncondensed system."""
    import scipy.sparse as sps

    basis = disc.basis
    Ib, Is = basis.interior, basis.skeleton
    nb, ns = len(Ib), len(Is)
    ne = disc.ne

    def blocks(e, rows, cols):
        """Local (q, v) × (w, ψ) block of the mixed system for local dof sets."""
        M, A, L = (K[e][:, rows][:, :, cols] for K in (Mv, Av, Lv))
        return np.block([[M, A], [L, np.zeros_like(L)]])

    bub = disc.dofs[:, Ib]                                            # (ne, nb) global
    X = np.empty((ne, 2 * nb, 2 * ns + 1))
    S = np.empty((ne, 2 * ns, 2 * ns))
    corr = np.empty((ne, 2 * ns))
    for e in _chunks(ne, params.chunk):  # bounded memory at high p on large meshes
        bB = np.concatenate([bvec[bub[e]], -fvec[bub[e]]], axis=1)   # (m, 2nb)
        KSB = blocks(e, Is, Ib)
        X[e] = np.linalg.solve(blocks(e, Ib, Ib),
                               np.concatenate([blocks(e, Ib, Is), bB[:, :, None]], axis=2))
        S[e] = blocks(e, Is, Is) - KSB @ X[e, :, :2 * ns]
        corr[e] = -(KSB @ X[e, :, 2 * ns:])[:, :, 0]

    N = disc.ndofs
    is_skel = np.ones(N, dtype=bool)
    is_skel[bub.ravel()] = False
    skel = np.nonzero(is_skel)[0]
    NS = len(skel)
    sk_id = np.full(N, -1, dtype=np.int64)
    sk_id[skel] = np.arange(NS)
    Gs = sk_id[disc.dofs[:, Is]]                                      # (ne, ns)
    # global index of local row/col r: field (q|v resp. w|ψ) * NS + skeleton node
    Gl = np.concatenate([Gs, Gs + NS], axis=1)                        # (ne, 2ns)
    rows = np.repeat(Gl[:, :, None], 2 * ns, axis=2)
    cols = np.repeat(Gl[:, None, :], 2 * ns, axis=1)
    K = sps.csr_matrix((S.ravel(), (rows.ravel(), cols.ravel())), shape=(2 * NS, 2 * NS))
    rhs = np.concatenate([bvec[skel], -fvec[skel]])
    np.add.at(rhs, Gl, corr)
    # strong ψ = g on the boundary: drop v-rows and ψ-columns of boundary nodes
    bd = disc.boundary[skel]
    inner = np.nonzero(~bd)[0]
    keep_rows = np.concatenate([np.arange(NS), NS + inner])
    keep_cols = keep_rows
    psi_s = np.zeros(NS)
    psi_s[bd] = g_b  # boundary dofs are all skeleton dofs, in ascending order
    Kc = K[keep_rows]
    b = rhs[keep_rows] - Kc[:, NS + np.nonzero(bd)[0]] @ g_b
    Kc = Kc[:, keep_cols]
    w_s, psi_s[inner], _, info = _solve_interleaved(Kc, b, NS, inner, params)
    w = np.zeros(N)
    psi = np.zeros(N)
    w[skel] = w_s
    psi[skel] = psi_s
    xS = np.concatenate([w[disc.dofs[:, Is]], psi[disc.dofs[:, Is]]], axis=1)
    xB = X[:, :, 2 * ns] - np.einsum("ebs,es->eb", X[:, :, :2 * ns], xS)
    w[bub] = xB[:, :nb]
    psi[bub] = xB[:, nb:]
    residual = full_residual(disc, Mv, Av, Lv, fvec, bvec, g_b, w, psi)
    if not residual <= params.residual_tol:   # NaN (an overflow) fails too
        raise SolverError(f"mfem: the condensed solve left a relative residual {residual:.3g} "
                          f"in the full system, above residual_tol = {params.residual_tol:g}")
    info["condensed_unknowns"] = int(Kc.shape[0])
    n_full = int(N + (~disc.boundary).sum())
    return w, psi, residual, n_full, info


def full_residual(disc, Mv, Av, Lv, fvec, bvec, g_b, w, psi) -> float:
    """‖K x - b‖/‖b‖ of the uncondensed system (boundary ψ eliminated), by element matvecs."""
    we, pe = w[disc.dofs], psi[disc.dofs]
    rq = np.zeros(disc.ndofs)
    rv = np.zeros(disc.ndofs)
    np.add.at(rq, disc.dofs, np.einsum("ekl,el->ek", Mv, we) + np.einsum("ekl,el->ek", Av, pe))
    np.add.at(rv, disc.dofs, np.einsum("ekl,el->ek", Lv, we))
    inner = ~disc.boundary
    # the right-hand side with the boundary lifting, as the uncondensed path forms it
    pb = np.where(disc.boundary, psi, 0.0)
    lift = np.zeros(disc.ndofs)
    np.add.at(lift, disc.dofs, np.einsum("ekl,el->ek", Av, pb[disc.dofs]))
    b = np.concatenate([bvec - lift, -fvec[inner]])
    r = np.concatenate([rq - bvec, rv[inner] + fvec[inner]])
    return float(np.linalg.norm(r) / max(np.linalg.norm(b), 1e-300))


def _solve_interleaved(K, rhs: np.ndarray, n_w: int, psi_nodes: np.ndarray, params):
    """Solve K x = rhs with unknowns and equations interleaved per node (w_i, ψ_i), which
    keeps the LU fill of the saddle-point matrix low; x = [w (n_w), ψ at psi_nodes].
    Returns w, ψ, the residual and the solver info."""
    key = np.concatenate([2 * np.arange(n_w), 2 * psi_nodes + 1])
    perm = np.argsort(key, kind="stable")
    x, residual, info = _linear_solve(K[perm][:, perm].tocsc(), rhs[perm], params)
    sol = np.empty_like(x)
    sol[perm] = x
    return sol[:n_w], sol[n_w:], residual, info


def condition_estimate(K, lu) -> float:
    """‖K‖₁ ‖K⁻¹‖₁ by Hager–Higham's 1-norm estimator (a few solves with the LU factors)."""
    import scipy.sparse.linalg as spla

    inv = spla.LinearOperator(K.shape, matvec=lu.solve, rmatvec=lambda v: lu.solve(v, trans="T"),
                              dtype=float)
    return float(spla.onenormest(inv, t=1) * spla.norm(K, 1))


def _linear_solve(K, b: np.ndarray, params: MFEMParams) -> tuple[np.ndarray, float, dict]:
    """Sparse LU (COLAMD column ordering) or ILU-preconditioned GMRES; residual checked."""
    import scipy.sparse.linalg as spla

    from workbench.run.factors import splu

    t0 = time.perf_counter()
    info: dict = {"nnz": int(K.nnz)}
    if params.linear_solver == "direct":
        try:
            lu = splu(K, permc_spec="COLAMD")   # reused when only the loads changed
        except RuntimeError as exc:
            raise SolverError(f"mfem: the sparse LU factorisation failed ({exc}); the system "
                              f"({K.shape[0]} unknowns) is singular") from None
        x = lu.solve(b)
        info["lu_nnz"] = int(lu.L.nnz + lu.U.nnz)
        info["condition_estimate"] = condition_estimate(K, lu)
    else:
        try:
            ilu = spla.spilu(K, drop_tol=1e-5, fill_factor=20, permc_spec="COLAMD")
        except RuntimeError as exc:
            raise SolverError(f"mfem: the incomplete LU preconditioner failed ({exc})") from None
        pre = spla.LinearOperator(K.shape, ilu.solve)
        its = [0]

        def count(_):
            its[0] += 1

        x, code = spla.gmres(K, b, M=pre, rtol=0.1 * params.residual_tol, atol=0.0,
                             restart=200, maxiter=20, callback=count, callback_type="pr_norm")
        info["iterations"] = its[0]
        if code < 0:
            raise SolverError(f"mfem: GMRES broke down (code {code})")
    info["solve_seconds"] = time.perf_counter() - t0
    cond = info.get("condition_estimate")
    if cond is not None and not cond <= params.condition_limit:
        msg = (f"mfem: the system's condition estimate {cond:.3g} exceeds condition_limit = "
               f"{params.condition_limit:g} ({K.shape[0]} unknowns): about "
               f"{np.log10(cond * np.finfo(float).eps) + 16:.0f} of 16 digits may be lost "
               f"(a nearly degenerate fabric, or p and h far too fine)")
        if not params.allow_ill_conditioned:
            raise SolverError(msg + "; set allow_ill_conditioned = true to accept it")
        info.setdefault("warnings", []).append(msg)
    residual = float(np.linalg.norm(K @ x - b) / max(np.linalg.norm(b), 1e-300))
    if not np.all(np.isfinite(x)) or not residual <= params.residual_tol:
        raise SolverError(f"mfem: the linear solve did not converge: relative residual "
                          f"{residual:.3g} exceeds residual_tol = {params.residual_tol:g} "
                          f"({params.linear_solver} solver, {K.shape[0]} unknowns)")
    return x, residual, info


class MFEMBackend(Backend):
    name = "mfem"
    requires = {"mfem": "pip install 'stressgeo[mfem]'", "gmsh": "pip install 'stressgeo[mfem]'"}
    description = ("high-order H1 finite elements (mixed ψ, w = F:∇∇ψ form) on curved gmsh "
                   "meshes, MFEM spaces, sparse LU (scipy)")
    Params = MFEMParams
    shapes = ("rectangle", "polygon", "disk", "annulus", "file")

    def solve(self, problem: Problem, params: MFEMParams) -> MFEMSolution:
        if params.target_error is not None:
            from .mfem_adaptive import solve_to_target

            return solve_to_target(self, problem, params)
        return self.solve_once(problem, params)

    def solve_once(self, problem: Problem, params: MFEMParams) -> MFEMSolution:
        """One solve at the given order and mesh size."""
        from stressgeo_plugins.meshing.gmsh_mesh import GmshMesher

        from .mfem_fe import Discretisation

        times: dict[str, float] = {}
        t0 = time.perf_counter()
        with GmshMesher(problem.domain, params.h, refine=params.refine,
                        refine_h=params.refine_h, refine_grade=params.refine_grade,
                        structured=params.structured) as mesher:
            times["mesh_seconds"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            disc = Discretisation(mesher, params.order, curved=params.curved)
            times["space_seconds"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            M, A, L, fvec, bvec, min_eig = assemble(disc, problem, params.chunk)
            g_b, _ = problem.boundary.evaluate(disc.coords[disc.boundary])
            times["assembly_seconds"] = time.perf_counter() - t0
        condense = params.condense and len(disc.basis.interior) > 0
        solve = solve_condensed if condense else solve_system
        w, psi, residual, n, sinfo = solve(disc, M, A, L, fvec, bvec, g_b, params)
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
