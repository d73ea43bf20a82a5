"""The mfem backend's fast paths give the same discretisation as the general ones: the numpy
dof numbering couples exactly the local dofs MFEM's H1 space couples, the numpy structured
grid is gmsh's transfinite grid, the reference-matrix element kernels equal the quadrature
kernels on straight elements with constant F, and the dense and sparse factorisations give
the same solution and condition estimate."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mfem.ser")
pytest.importorskip("gmsh")

from stressgeo_plugins.backends import mfem_backend as mb  # noqa: E402
from stressgeo_plugins.backends import mfem_linalg  # noqa: E402
from stressgeo_plugins.backends.mfem_fe import Discretisation, triangle_basis  # noqa: E402
from stressgeo_plugins.meshing.gmsh_mesh import GmshMesher  # noqa: E402
from stressgeo_plugins.meshing.structured import StructuredMesher  # noqa: E402

from workbench import load_case, run_case  # noqa: E402
from workbench.geometry import domain as D  # noqa: E402
from workbench.geometry.boundary import boundary_edges  # noqa: E402


def _key(points: np.ndarray) -> list:
    return [tuple(np.round(p, 9)) for p in points]


@pytest.mark.parametrize("p", [2, 3, 5, 8])
@pytest.mark.parametrize("mesh", ["disk", "structured"])
def test_numpy_numbering_matches_mfem_space(p, mesh):
    if mesh == "disk":
        mesher = GmshMesher(D.disk((0.3, 0.2), 1.0), 0.5)
    else:
        mesher = StructuredMesher(D.rectangle([0.0, 0.0, 2.0, 1.0]), 0.5, structured=True)
    with mesher:
        disc = Discretisation(mesher, p)
        _, space = disc.mfem_space()  # raises if the two numberings couple different dofs
        assert space.GetNDofs() == disc.ndofs
    # every element puts the same point on a shared dof (curved edges included)
    assert np.abs(disc.coords[disc.dofs] - disc.X).max() < 1e-13
    nv, ne = len(disc.linear.vertices), disc.ne
    n_edges = len({tuple(sorted(e)) for t in disc.linear.triangles
                   for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))})
    assert disc.ndofs == nv + n_edges * (p - 1) + ne * (p - 1) * (p - 2) // 2


def test_structured_grid_is_gmsh_transfinite_grid():
    dom = D.rectangle([0.0, 0.0, 2.0, 1.0])
    with GmshMesher(dom, 0.25, structured=True) as g, \
            StructuredMesher(dom, 0.25, structured=True) as s:
        a, b = g.mesh, s.mesh
        assert sorted(map(sorted, (_key(a.vertices[t]) for t in a.triangles))) == \
            sorted(map(sorted, (_key(b.vertices[t]) for t in b.triangles)))
        for m in (a, b):  # counter-clockwise triangles
            v = m.vertices[m.triangles]
            d1, d2 = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]
            assert np.all(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0] > 0)

        def parts(m):
            mid = 0.5 * (m.vertices[m.edges[:, 0]] + m.vertices[m.edges[:, 1]])
            return sorted(zip(_key(mid), (m.parts[k] for k in m.edge_part), strict=True))

        assert parts(a) == parts(b)
        # the grid's own boundary edges are the triangles' unshared edges, same orientation
        assert sorted(map(tuple, b.edges)) == sorted(map(tuple, boundary_edges(b.triangles)))


def test_reference_kernels_equal_quadrature_kernels():
    rng = np.random.default_rng(3)
    p = 6
    basis = triangle_basis(p)
    R, wq, B, dB, _ = basis.at_rule(2 * p + 2)
    m = 5
    J = rng.normal(size=(m, 2, 2)) + 2 * np.eye(2)
    Jinv = np.linalg.inv(J)
    det = np.linalg.det(J)
    A = rng.normal(size=(m, 2, 2))
    F = A @ np.swapaxes(A, 1, 2) + 0.1 * np.eye(2)
    nr = len(wq)
    W = np.abs(det)[:, None] * wq[None]
    Mq, Aq, Lq = mb._quadrature_kernels(
        B, dB, W, np.broadcast_to(Jinv[:, None], (m, nr, 2, 2)),
        np.broadcast_to(F[:, None], (m, nr, 2, 2)), np.zeros((m, nr, 2)))
    Mr, Ar, Lr = mb._reference_kernels(basis, 2 * p + 2, Jinv, np.abs(det), F)
    for q, r in ((Mq, Mr), (Aq, Ar), (Lq, Lr)):
        assert np.abs(q - r).max() < 1e-12 * np.abs(q).max()
    assert np.allclose(Ar, np.swapaxes(Ar, 1, 2), atol=1e-12 * np.abs(Ar).max())


def _case(p: int, n: int, **solver) -> dict:
    return {"case": {"name": "k"}, "domain": {"shape": "rectangle", "bounds": [0, 0, 1, 1]},
            "fabric": {"estimator": "expression", "Fxx": "1", "Fxy": "0.3", "Fyy": "0.5"},
            "loading": {"kind": "exact", "psi": "exp(x + y/2)*sin(2*x + 1/2)*cos(y + 3/10)"},
            "solver": {"backend": "mfem", "h": 1.0 / n, "order": p, "structured": True,
                       **solver}}


@pytest.mark.parametrize("mesh", ["disk", "structured"])
def test_affine_fast_path_gives_exact_hessians_and_agrees_with_the_general_path(mesh):
    """A cubic is in V_3 on straight elements: the interpolant's ∇∇u is the cubic's own,
    whichever path evaluates it (whole straight chunks take the per-element-J fast path;
    per-point evaluation and chunks with curved elements take the general one)."""
    if mesh == "disk":
        mesher = GmshMesher(D.disk((0.3, 0.2), 1.0), 0.3)
    else:
        mesher = StructuredMesher(D.rectangle([0.0, 0.0, 2.0, 1.0]), 0.25, structured=True)
    with mesher:
        disc = Discretisation(mesher, 3)
    x, y = disc.coords.T
    coef = x**3 + 2 * x**2 * y - y**3 + 0.5 * x * y
    R = np.array([[0.2, 0.3], [0.6, 0.1], [1 / 3, 1 / 3]])
    straight = np.flatnonzero(~disc.curved_elem)
    g, u, grad, hess = disc.fields(coef, straight, R, shared=True)
    px, py = g.x[..., 0], g.x[..., 1]
    exact = np.stack([6 * px + 4 * py, -6 * py, 4 * px + 0.5], axis=-1)
    assert np.abs(hess - exact).max() < 1e-9
    assert np.abs(u - (px**3 + 2 * px**2 * py - py**3 + 0.5 * px * py)).max() < 1e-12
    assert np.abs(grad[..., 0] - (3 * px**2 + 4 * px * py + 0.5 * py)).max() < 1e-10
    e = np.repeat(straight, len(R))
    gp, up, gradp, hessp = disc.fields(coef, e, np.tile(R, (len(straight), 1)), shared=False)
    assert np.allclose(gp.x, g.x.reshape(-1, 2), rtol=0, atol=1e-13)
    assert np.abs(hessp - hess.reshape(-1, 3)).max() < 1e-9
    assert np.allclose(gp.det, g.det.ravel(), rtol=1e-13)
    if mesh == "disk":   # a chunk with curved elements goes the general way: same values
        assert disc.curved_elem.any()
        mixed = np.arange(disc.ne)
        gm, _, _, hm = disc.fields(coef, mixed, R, shared=True)
        assert np.abs(hm[straight] - hess).max() < 1e-9
        assert np.allclose(gm.det[straight], g.det, rtol=1e-13)


def test_dense_and_sparse_factorisations_agree(monkeypatch):
    dense = run_case(load_case(_case(6, 2)), write=False)
    assert dense.solution.info["factorisation"] == "dense"
    monkeypatch.setattr(mfem_linalg, "DENSE_MAX", 0)
    sparse = run_case(load_case(_case(6, 2)), write=False)
    assert sparse.solution.info["factorisation"] == "superlu"
    assert np.abs(dense.solution.psi_coef - sparse.solution.psi_coef).max() < 1e-12
    c1, c2 = dense.solution.info["condition_estimate"], sparse.solution.info["condition_estimate"]
    assert c1 == pytest.approx(c2, rel=0.5)
    assert dense.errors["sigma_l2_rel"] == pytest.approx(sparse.errors["sigma_l2_rel"], rel=1e-6)


def test_structured_constant_fabric_condensed_equals_full_and_skips_gmsh():
    """The fast path (numpy grid, reference kernels, block-eliminated bubbles) solves the
    same discrete system as the uncondensed solve, and converges at order p - 1."""
    full = run_case(load_case(_case(5, 4, condense=False)), write=False)
    cond = run_case(load_case(_case(5, 4)), write=False)
    assert np.abs(cond.solution.psi_coef - full.solution.psi_coef).max() < 1e-11
    assert cond.solution.residual < 1e-12
    e8 = run_case(load_case(_case(5, 8)), write=False).errors["sigma_l2_rel"]
    assert 3.6 < np.log2(cond.errors["sigma_l2_rel"] / e8) < 4.4


def test_structured_run_never_imports_gmsh():
    import subprocess
    import sys

    code = ("import sys; from workbench import load_case, run_case; "
            f"r = run_case(load_case({_case(4, 2)!r}), write=False); assert r.ok, r.error; "
            "print('gmsh' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"
