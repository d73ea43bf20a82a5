"""The benchmark's peers, timed like the workbench's backends (set-up → solution, imports and
error evaluation excluded; wall and process CPU seconds): NGSolve's Hellan–Herrmann–Johnson
method and scikit-fem's Argyris element. Both need the ``bench`` extra; each is imported only
when its rows run.

HHJ (constant F only). For constant F, Δ(F:∇∇ψ) = ∇∇:(C∇∇ψ) with C M = (F M + M F)/2: C is
symmetric and positive definite on symmetric matrices (M:CM = tr(F M²)), so the clamped
problem is the plate problem with moment tensor σ̃ = C∇∇ψ: σ̃ in HDivDiv of order k
(normal-normal continuous), ψ in H1 of order k + 1, ψ = g strongly, ∂ψ/∂n weakly,

    (C⁻¹σ̃, τ) - b(τ, ψ) = ∮ τ_nn ∂ₙψ,    -b(σ̃, v) = -(f, v),
    b(τ, v) = Σ_T ∫_T τ:∇∇v - ∮_∂T τ_nn ∂ₙv,

and the Hessian is recovered pointwise as C⁻¹σ̃ (error O(h^{k+1})). Bubbles are condensed.

Argyris (any F): the C¹ quintic element, primal form ∫ (F:∇∇ψ) Δv = ∫ f v for v in H²₀, the
clamped data put into the boundary dofs from the exact ψ (values and derivatives at boundary
vertices, outward normal derivatives at boundary edge midpoints). Straight-edged only.
"""

from __future__ import annotations

import time

import numpy as np


def _lyapunov(F: np.ndarray) -> np.ndarray:
    """3×3 matrix of M ↦ (F M + M F)/2 on the components (xx, yy, xy) of symmetric M."""
    a, b, c = F[0, 0], F[1, 1], F[0, 1]
    return np.array([[a, 0.0, c], [0.0, b, c], [c / 2, c / 2, (a + b) / 2]])


def ngsolve_hhj(psi, F, n: int, order: int, inverse: str = "umfpack") -> dict:
    """HHJ of order ``order`` on the structured n×n unit square; F a constant sympy matrix."""
    import ngsolve as ng
    import sympy as sp
    from ngsolve.meshes import MakeStructured2DMesh

    ng.ngsglobals.msg_level = 0
    Fn = np.array(F.evalf(), dtype=float)
    Li = np.linalg.inv(_lyapunov(Fn))
    x, y = sorted(psi.free_symbols, key=str)
    H = [sp.diff(psi, x, 2), sp.diff(psi, y, 2), sp.diff(psi, x, y)]
    w = Fn[0, 0] * H[0] + Fn[1, 1] * H[1] + 2 * Fn[0, 1] * H[2]
    f = sp.diff(w, x, 2) + sp.diff(w, y, 2)
    code = {k: compile(sp.pycode(e).replace("math.", "ng."), "<cf>", "eval")
            for k, e in {"psi": psi, "f": f, "hxx": H[0], "hyy": H[1], "hxy": H[2]}.items()}

    def cf(key):
        return eval(code[key], {"ng": ng, "x": ng.x, "y": ng.y})  # noqa: S307 (own code)

    def cinv(S):
        v = (S[0, 0], S[1, 1], S[0, 1])
        m = [sum(Li[i, j] * v[j] for j in range(3)) for i in range(3)]
        return ng.CoefficientFunction((m[0], m[2], m[2], m[1]), dims=(2, 2))

    c0, t0 = time.process_time(), time.perf_counter()
    mesh = MakeStructured2DMesh(quads=False, nx=n, ny=n)
    psi_cf, f_cf = cf("psi"), cf("f")
    Xs = ng.HDivDiv(mesh, order=order) * ng.H1(mesh, order=order + 1, dirichlet=".*")
    (s, u), (t, v) = Xs.TnT()
    nv = ng.specialcf.normal(2)
    a = ng.BilinearForm(Xs, condense=True)
    a += ng.InnerProduct(cinv(s), t) * ng.dx
    for sig, z in ((t, u), (s, v)):
        a += -ng.InnerProduct(sig, z.Operator("hesse")) * ng.dx \
            + ((sig * nv) * nv) * (ng.grad(z) * nv) * ng.dx(element_boundary=True)
    grad_psi = ng.CoefficientFunction((psi_cf.Diff(ng.x), psi_cf.Diff(ng.y)))
    rhs = ng.LinearForm(Xs)
    rhs += -f_cf * v * ng.dx + ((t.Trace() * nv) * nv) * (grad_psi * nv) * ng.ds
    gf = ng.GridFunction(Xs)
    t1 = time.perf_counter()
    a.Assemble()
    rhs.Assemble()
    gf.components[1].Set(psi_cf, ng.BND)
    t2 = time.perf_counter()
    r = rhs.vec.CreateVector()
    r.data = rhs.vec - a.mat * gf.vec
    r.data += a.harmonic_extension_trans * r
    gf.vec.data += a.mat.Inverse(Xs.FreeDofs(True), inverse=inverse) * r
    gf.vec.data += a.harmonic_extension * gf.vec
    gf.vec.data += a.inner_solve * r
    t3, cpu = time.perf_counter(), time.process_time() - c0
    s_h, u_h = gf.components
    hess = cinv(s_h)
    t4 = time.perf_counter()
    exact = ng.CoefficientFunction((cf("hxx"), cf("hxy"), cf("hxy"), cf("hyy")), dims=(2, 2))
    q = 2 * order + 6
    dh = hess - exact
    sig_err = np.sqrt(ng.Integrate(ng.InnerProduct(dh, dh), mesh, order=q)
                      / ng.Integrate(ng.InnerProduct(exact, exact), mesh, order=q))
    psi_err = np.sqrt(ng.Integrate((u_h - psi_cf) ** 2, mesh, order=q)
                      / ng.Integrate(psi_cf ** 2, mesh, order=q))
    return {"dofs": int(Xs.ndof), "setup": t1 - t0, "assembly": t2 - t1, "solve": t3 - t2,
            "recovery": t4 - t3, "cpu": cpu, "psi_error": float(psi_err),
            "sigma_error": float(sig_err)}


def skfem_argyris(psi, F, n: int, disk: bool = False) -> dict:
    """Argyris on the structured n×n unit square (or a disk mesh refined log2(n) times)."""
    import scipy.sparse.linalg as spla
    import skfem
    import sympy as sp
    from skfem.helpers import dd

    x, y = sorted(psi.free_symbols, key=str)
    d = {k: sp.lambdify((x, y), e, "numpy") for k, e in {
        "u": psi, "u_x": psi.diff(x), "u_y": psi.diff(y), "u_xx": psi.diff(x, 2),
        "u_xy": psi.diff(x, y), "u_yy": psi.diff(y, 2)}.items()}
    Fl = [[sp.lambdify((x, y), F[i, j] + 0 * x, "numpy") for j in range(2)] for i in range(2)]
    w = sum(F[i, j] * psi.diff(*(x, y)[i:i + 1], *(x, y)[j:j + 1]) for i in range(2)
            for j in range(2))
    f = sp.lambdify((x, y), sp.diff(w, x, 2) + sp.diff(w, y, 2), "numpy")

    c0, t0 = time.process_time(), time.perf_counter()
    if disk:
        mesh = skfem.MeshTri.init_circle(max(int(round(np.log2(max(n, 1)))), 1))
    else:
        g = np.linspace(0.0, 1.0, n + 1)
        mesh = skfem.MeshTri.init_tensor(g, g)
    basis = skfem.Basis(mesh, skfem.ElementTriArgyris(), intorder=12)

    @skfem.BilinearForm
    def a(u, v, p):
        X, Y = p.x
        H = dd(u)
        Fu = sum(Fl[i][j](X, Y) * H[i][j] for i in range(2) for j in range(2))
        Hv = dd(v)
        return Fu * (Hv[0][0] + Hv[1][1])

    @skfem.LinearForm
    def L(v, p):
        return f(*p.x) * v

    # clamped data in the boundary dofs
    bnodes = mesh.boundary_nodes()
    bfacets = mesh.boundary_facets()
    xb = np.zeros(basis.N)
    P = mesh.p
    for j, name in enumerate(["u", "u_x", "u_y", "u_xx", "u_xy", "u_yy"]):
        xb[basis.nodal_dofs[j, bnodes]] = d[name](P[0, bnodes], P[1, bnodes])
    e0, e1 = P[:, mesh.facets[0, bfacets]], P[:, mesh.facets[1, bfacets]]
    mid = 0.5 * (e0 + e1)
    tang = e1 - e0
    nrm = np.array([tang[1], -tang[0]]) / np.linalg.norm(tang, axis=0)
    inner = P[:, mesh.t[:, mesh.f2t[0, bfacets]]].mean(axis=1)   # centroid of the element
    nrm *= np.sign(np.sum(nrm * (mid - inner), axis=0))           # outward
    xb[basis.facet_dofs[0, bfacets]] = (d["u_x"](*mid) * nrm[0] + d["u_y"](*mid) * nrm[1])
    D = basis.get_dofs().all()
    t1 = time.perf_counter()
    K = a.assemble(basis)
    b = L.assemble(basis)
    t2 = time.perf_counter()
    I = np.setdiff1d(np.arange(basis.N), D)
    sol = xb.copy()
    sol[I] = spla.spsolve(K[I][:, I].tocsc(), b[I] - K[I][:, D] @ xb[D])
    t3, cpu = time.perf_counter(), time.process_time() - c0
    field = basis.interpolate(sol)
    H = field.hess
    t4 = time.perf_counter()
    X, Y = basis.mapping.F(basis.X)
    dx = basis.dx
    ex = [d["u_xx"](X, Y), d["u_xy"](X, Y), d["u_yy"](X, Y)]
    num = np.sum(((H[0][0] - ex[0]) ** 2 + 2 * (H[0][1] - ex[1]) ** 2 + (H[1][1] - ex[2]) ** 2)
                 * dx)
    den = np.sum((ex[0] ** 2 + 2 * ex[1] ** 2 + ex[2] ** 2) * dx)
    u_ex = d["u"](X, Y)
    psi_err = np.sqrt(np.sum((np.asarray(field) - u_ex) ** 2 * dx) / np.sum(u_ex ** 2 * dx))
    return {"dofs": int(basis.N), "setup": t1 - t0, "assembly": t2 - t1, "solve": t3 - t2,
            "recovery": t4 - t3, "cpu": cpu, "psi_error": float(psi_err),
            "sigma_error": float(np.sqrt(num / den))}
