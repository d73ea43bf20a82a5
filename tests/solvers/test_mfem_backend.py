"""Verification of the mfem backend (docs/theory.md §4, §5): manufactured solutions, convergence
rates in h and p, curved boundaries, agreement with fd, and closed-form elasticity solutions
(Brazilian test, Flamant) for an isotropic homogeneous fabric.

Rates of the mixed form of docs/theory.md §4 with order-p elements: ‖ψ - ψ_h‖ = O(h^{p+1}),
‖σ - σ_h‖ = O(h^{p-1}) (σ from second derivatives of ψ_h). The mesh size in the measured
orders is the effective h = sqrt(|Ω| / elements) of the unstructured gmsh mesh.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

pytest.importorskip("mfem.ser")
pytest.importorskip("gmsh")

from workbench import load_case, run_case  # noqa: E402
from workbench.continuum.boundary_data import TractionBoundaryData  # noqa: E402
from workbench.continuum.problem import Problem  # noqa: E402
from workbench.errors import SolverError  # noqa: E402
from workbench.geometry import domain as D  # noqa: E402

PSI = "exp(0.5*x)*cos(y) + x**2*y"
ANISO = {"estimator": "expression", "Fxx": "1 + 0.3*x", "Fxy": "0.1*sin(y)", "Fyy": "0.6"}
ISO = {"estimator": "expression", "Fxx": "0.5", "Fxy": "0", "Fyy": "0.5"}
DOMAINS = {
    "rectangle": {"shape": "rectangle", "bounds": [0.0, 0.0, 2.0, 1.0]},
    "polygon": {"shape": "polygon",
                "vertices": [[0.0, 0.0], [2.0, 0.0], [1.6, 1.2], [0.2, 0.9]]},
    "disk": {"shape": "disk", "center": [0.3, 0.2], "radius": 1.0},
    "annulus": {"shape": "annulus", "center": [0.1, 0.0], "inner": 0.4, "outer": 1.0},
}
AREA = {"rectangle": 2.0, "polygon": None, "disk": np.pi, "annulus": np.pi * (1 - 0.16)}


def mms(domain: dict, h: float, p: int, fabric: dict = ANISO, **solver) -> dict:
    return {"case": {"name": "mms"}, "domain": domain, "fabric": fabric,
            "loading": {"kind": "exact", "psi": PSI},
            "solver": {"backend": "mfem", "h": h, "order": p, **solver}}


def run(case: dict):
    res = run_case(load_case(case), write=False)
    assert res.ok, res.error
    return res


def area_of(name: str) -> float:
    if AREA[name] is not None:
        return AREA[name]
    return D.polygon_area(DOMAINS[name]["vertices"])


def orders(name: str, p: int, hs: list[float], **solver) -> tuple[np.ndarray, np.ndarray, list]:
    """Measured orders of the ψ and σ errors between successive meshes."""
    h_eff, e_psi, e_sig = [], [], []
    for h in hs:
        res = run(mms(DOMAINS[name], h, p, **solver))
        h_eff.append(np.sqrt(area_of(name) / res.solution.info["elements"]))
        e_psi.append(res.errors["psi_l2_rel"])
        e_sig.append(res.errors["sigma_l2_rel"])
    lh = np.log(h_eff)
    return (np.diff(np.log(e_psi)) / np.diff(lh), np.diff(np.log(e_sig)) / np.diff(lh),
            list(zip(h_eff, e_psi, e_sig, strict=True)))


@pytest.mark.parametrize("p, hs", [(2, [0.3, 0.15, 0.075]), (3, [0.3, 0.15, 0.075]),
                                   (4, [0.2, 0.1, 0.05])])
def test_h_convergence_rates_on_polygon(p, hs):
    """Variable anisotropic fabric, non-polynomial ψ, a general quadrilateral: the measured
    orders on the finest pair are p + 1 (ψ) and p - 1 (σ) within 0.3."""
    r_psi, r_sig, table = orders("polygon", p, hs)
    assert abs(r_psi[-1] - (p + 1)) < 0.3, (r_psi, table)
    assert abs(r_sig[-1] - (p - 1)) < 0.3, (r_sig, table)


def test_p_refinement_is_exponential():
    """Fixed mesh of a disk (h = 0.4): errors fall by a roughly constant factor per order,
    i.e. exponentially in p (an algebraic decay would show shrinking factors)."""
    e_psi, e_sig = [], []
    for p in range(2, 9):
        res = run(mms(DOMAINS["disk"], 0.4, p))
        e_psi.append(res.errors["psi_l2_rel"])
        e_sig.append(res.errors["sigma_l2_rel"])
    for e in (np.array(e_psi), np.array(e_sig)):
        factors = e[:-1] / e[1:]
        assert factors.min() > 3.0, factors
        assert factors[-3:].mean() > 0.5 * factors[:3].mean(), factors
    assert e_sig[-1] < 1e-4 * e_sig[0]


def test_p6_reaches_sigma_1e_8():
    """p = 6 on a moderate mesh (h = 0.25 on the 2×1 rectangle of cases/aniso-mms.toml)."""
    res = run(mms(DOMAINS["rectangle"], 0.25, 6))
    assert res.errors["sigma_l2_rel"] <= 1e-8
    assert res.errors["psi_l2_rel"] <= 1e-11
    assert res.solution.residual < 1e-10


def test_disk_curved_boundary_keeps_rates():
    """On a disk, isoparametric curved edges keep (at least) the rates; the same meshes with
    straight boundary edges (a polygon) cap ψ near O(h²) and σ well below p - 1."""
    p = 4
    hs = [0.3, 0.15, 0.075]
    r_psi, r_sig, curved = orders("disk", p, hs)
    assert r_psi[-1] > p + 1 - 0.3, (r_psi, curved)
    assert r_sig[-1] > p - 1 - 0.3, (r_sig, curved)
    f_psi, f_sig, flat = orders("disk", p, hs, curved=False)
    assert f_psi[-1] < 2.5, (f_psi, flat)
    assert f_sig[-1] < 2.0, (f_sig, flat)
    assert flat[-1][2] > 30 * curved[-1][2]


def test_annulus_mms():
    """A domain with a hole, both circles curved: σ converges at (at least) order p - 1."""
    r_psi, r_sig, table = orders("annulus", 4, [0.2, 0.1])
    assert r_psi[-1] > 5 - 0.3 and r_sig[-1] > 3 - 0.3, table
    assert table[-1][1] < 1e-7 and table[-1][2] < 3e-4, table


def test_fd_and_mfem_agree():
    """The fd and mfem backends on the shared aniso-mms rectangle case: their σ fields differ
    by no more than fd's own error (mfem's is far smaller)."""
    fd = run({**mms(DOMAINS["rectangle"], 0.05, 3), "solver": {"backend": "fd", "h": 0.05}})
    fe = run(mms(DOMAINS["rectangle"], 0.25, 6))
    assert fe.errors["sigma_l2_rel"] < 0.1 * fd.errors["sigma_l2_rel"]
    q = fd.solution.quadrature()
    diff = np.sqrt(np.sum(q.weights[:, None] * (q.stress - fe.solution.stress(q.points))**2))
    ref = np.sqrt(np.sum(q.weights[:, None] * q.stress**2))
    assert diff / ref < 1.5 * fd.errors["sigma_l2_rel"]
    assert np.allclose(fe.solution.psi(q.points), q.psi, atol=1e-3 * np.abs(q.psi).max())


def test_pointwise_values_and_sample_mesh():
    """ψ and σ at arbitrary interior points of a curved domain, and the refined sample mesh."""
    res = run(mms(DOMAINS["disk"], 0.3, 5))
    rng = np.random.default_rng(1)
    r = 0.98 * np.sqrt(rng.uniform(0, 1, 300))
    t = rng.uniform(0, 2 * np.pi, 300)
    pts = np.stack([0.3 + r * np.cos(t), 0.2 + r * np.sin(t)], axis=1)
    exact = res.problem.exact
    assert np.allclose(res.solution.psi(pts), exact.psi(pts[:, 0], pts[:, 1]), atol=1e-6)
    s = exact.stress(pts)
    assert np.abs(res.solution.stress(pts) - s).max() < 1e-2 * np.abs(s).max()
    m = res.solution.sample_mesh()
    kind, cells = m.cells[0]
    assert kind == "triangle" and cells.max() < len(m.points)
    assert len(cells) == 25 * res.solution.info["elements"]  # each element split p² = 25 ways
    assert np.allclose(m.psi, exact.psi(m.points[:, 0], m.points[:, 1]), atol=1e-6)


def solve_file(path, h: float, p: int):
    """MMS on a file domain through the Problem API (run_case cannot take file domains yet:
    Domain.diameter/bbox need boundary pieces, which a file domain lacks)."""
    from stressgeo_plugins.backends.mfem_backend import MFEMBackend, MFEMParams
    from stressgeo_plugins.fabric.expression import ExpressionFabric

    from workbench.continuum.accuracy import l2_errors
    from workbench.continuum.boundary_data import ExactBoundaryData
    from workbench.continuum.problem import ExactSolution, manufactured_rhs
    from workbench.fields.expressions import ScalarField

    dom = D.Domain("file", {"file": str(path)}, ())
    fabric = ExpressionFabric(*(ScalarField.parse(ANISO[k]).expr for k in ("Fxx", "Fxy", "Fyy")))
    psi = ScalarField.parse(PSI)
    prob = Problem(dom, fabric, ExactBoundaryData(psi),
                   ScalarField(manufactured_rhs(psi.expr, fabric.symbolic())),
                   ExactSolution(psi))
    sol = MFEMBackend().solve(prob, MFEMParams(h=h, order=p))
    return sol, l2_errors(prob.exact, sol)


def test_file_domains(tmp_path):
    """A .geo file (CAD circle: boundary nodes projected onto it, so the rates survive) and
    a .msh file with named physical groups."""
    geo = tmp_path / "disk.geo"
    geo.write_text(textwrap.dedent("""\
        SetFactory("Built-in");
        Point(1) = {0, 0, 0}; Point(2) = {1, 0, 0}; Point(3) = {0, 1, 0};
        Point(4) = {-1, 0, 0}; Point(5) = {0, -1, 0};
        Circle(1) = {2, 1, 3}; Circle(2) = {3, 1, 4}; Circle(3) = {4, 1, 5};
        Circle(4) = {5, 1, 2};
        Curve Loop(1) = {1, 2, 3, 4}; Plane Surface(1) = {1};
        Physical Curve("rim") = {1, 2, 3, 4}; Physical Surface("domain") = {1};
        """))
    errs = []
    for h in (0.3, 0.15):
        res = solve_file(geo, h, 3)
        assert res[0].info["parts"] == ["rim"]
        errs.append(res[1]["psi_l2_rel"])
    assert errs[1] < errs[0] / 2**3.5, errs
    import gmsh

    msh = tmp_path / "square.msh"
    gmsh.initialize(readConfigFiles=False)
    gmsh.option.setNumber("General.Terminal", 0)
    g = gmsh.model.geo
    pts = [g.addPoint(x, y, 0, 0.2) for x, y in ((0, 0), (1, 0), (1, 1), (0, 1))]
    lines = [g.addLine(pts[k], pts[(k + 1) % 4]) for k in range(4)]
    g.addPlaneSurface([g.addCurveLoop(lines)])
    g.synchronize()
    gmsh.model.addPhysicalGroup(1, lines[:2], name="loaded")
    gmsh.model.addPhysicalGroup(1, lines[2:], name="free")
    gmsh.model.addPhysicalGroup(2, [1], name="domain")
    gmsh.model.mesh.generate(2)
    gmsh.write(str(msh))
    gmsh.finalize()
    sol, errors = solve_file(msh, 0.2, 4)
    assert sol.info["parts"] == ["loaded", "free"]
    assert errors["sigma_l2_rel"] < 1e-4


def test_residual_tolerance_raises():
    res = run_case(load_case(mms(DOMAINS["rectangle"], 0.5, 2, residual_tol=1e-300)),
                   write=False)
    assert isinstance(res.error, SolverError)
    assert "residual" in str(res.error)


def test_fd_run_never_imports_mfem_or_gmsh(tmp_path):
    code = textwrap.dedent(f"""
        import sys
        from workbench import load_case, run_case
        case = {mms(DOMAINS['rectangle'], 0.1, 2)!r}
        case['solver'] = {{'backend': 'fd', 'h': 0.1}}
        res = run_case(load_case(case), out={str(tmp_path)!r})
        assert res.ok, res.error
        bad = [m for m in sys.modules if m.startswith(('mfem', 'gmsh'))]
        assert not bad, bad
        """)
    subprocess.run([sys.executable, "-c", code], check=True)


# -- closed-form elasticity (isotropic homogeneous fabric: ΔΔψ = 0) -----------------------------

def flamant(points: np.ndarray, sources: np.ndarray, directions: np.ndarray,
            forces: np.ndarray) -> np.ndarray:
    """Sum of Flamant fields (compressive positive) of point forces on a straight or circular
    boundary: σ = (2P/π) (cos θ / r) r̂ r̂, θ between r̂ and the force direction. (N, 2, 2)"""
    s = np.zeros((len(points), 2, 2))
    for b, d, f in zip(sources, directions, forces, strict=True):
        r = points - b
        rn = np.linalg.norm(r, axis=1)
        rh = r / rn[:, None]
        s += (2 * f / np.pi) * ((rh @ d) / rn)[:, None, None] * rh[:, :, None] * rh[:, None, :]
    return s


def voigt(s: np.ndarray) -> np.ndarray:
    return np.stack([s[:, 0, 0], s[:, 1, 1], s[:, 0, 1]], axis=1)


def brazilian_arc_exact(points: np.ndarray, R: float, alpha: float, q: float) -> np.ndarray:
    """Disk of radius R under a radial pressure q on the arcs |θ - π/2| < α and
    |θ - 3π/2| < α: a continuum of diametrically opposite radial force pairs, each pair giving
    the closed-form Brazilian field (two Flamant fields plus the isotropic tension P/(πR))."""
    t, w = np.polynomial.legendre.leggauss(64)
    phi = np.concatenate([np.pi / 2 + alpha * t, 1.5 * np.pi + alpha * t])
    dP = q * R * alpha * np.concatenate([w, w])
    src = R * np.stack([np.cos(phi), np.sin(phi)], axis=1)
    s = flamant(points, src, -src / R, dP) - (dP.sum() / 2) / (np.pi * R) * np.eye(2)
    return voigt(s)


def brazilian_point(points: np.ndarray, R: float, P: float) -> np.ndarray:
    """The classical Brazilian-test solution for two opposite point loads P at (0, ±R)."""
    src = np.array([[0.0, R], [0.0, -R]])
    s = flamant(points, src, -src / R, np.array([P, P])) - P / (np.pi * R) * np.eye(2)
    return voigt(s)


def test_brazilian_disk():
    """Diametral compression of a unit disk by radial pressure q = 1 on two opposite arcs of
    half-angle π/16 (ends on the traction integrator's subdivision nodes, so a case-level
    heaviside load needs no breakpoints). Away from the loads (r ≤ 0.7) the FE stresses
    match the exact arc-load solution to 1e-4 of the largest stress there. (This wide patch
    differs from the point-load formula by 1 % in σ_yy and 4.5 % in σ_xx at the centre; the
    point-load limit is the next test.)"""
    alpha = np.pi / 16
    patch = f"heaviside(abs(y) - cos({alpha!r}))"
    case = {"case": {"name": "brazilian"},
            "domain": {"shape": "disk", "center": [0.0, 0.0], "radius": 1.0},
            "fabric": ISO,
            "loading": {"kind": "traction",
                        "boundary": {"tx": f"x*{patch}", "ty": f"y*{patch}"}},
            "solver": {"backend": "mfem", "h": 0.2, "order": 6,
                       "refine": [[0.0, 1.0], [0.0, -1.0]], "refine_h": 0.03}}
    res = run(case)
    rng = np.random.default_rng(0)
    r = np.sqrt(rng.uniform(0, 0.7**2, 400))
    t = rng.uniform(0, 2 * np.pi, 400)
    pts = np.stack([r * np.cos(t), r * np.sin(t)], axis=1)
    fe = res.solution.stress(pts)
    exact = brazilian_arc_exact(pts, 1.0, alpha, 1.0)
    assert np.abs(fe - exact).max() < 1e-4 * np.abs(exact).max()


def test_brazilian_point_load_limit():
    """Narrow patches (half-angle 0.01, so within O(α²) ≈ 1e-4 of point loads; breakpoints
    at the patch ends, built through the Problem API): the FE stresses match the classical
    Brazilian closed form (P = 2qR sin α) to 0.2 % of the centre value 6P/(πD) in r ≤ 0.5,
    and at the centre σ_yy = 6P/(πD), σ_xx = -2P/(πD) to 0.1 %."""
    from stressgeo_plugins.backends.mfem_backend import MFEMBackend, MFEMParams

    R, alpha, q = 1.0, 0.01, 1.0
    dom = D.disk([0.0, 0.0], R)

    def pressure(pts, piece, u):
        on = np.abs(pts[:, 1]) > R * np.cos(alpha)
        return q * pts / R * on[:, None]

    ends = np.array([0.5 * np.pi - alpha, 0.5 * np.pi + alpha, 1.5 * np.pi - alpha,
                     1.5 * np.pi + alpha]) / (2 * np.pi)
    prob = _iso_problem(dom, {"boundary": pressure}, {"boundary": list(ends)})
    sol = MFEMBackend().solve(prob, MFEMParams(h=0.25, order=6, refine=[[0, R], [0, -R]],
                                               refine_h=0.003, refine_grade=0.3))
    P = 2 * q * R * np.sin(alpha)
    centre_value = 6 * P / (np.pi * 2 * R)
    rng = np.random.default_rng(2)
    r = np.sqrt(rng.uniform(0, 0.5**2, 400))
    t = rng.uniform(0, 2 * np.pi, 400)
    pts = np.stack([r * np.cos(t), r * np.sin(t)], axis=1)
    assert np.abs(sol.stress(pts) - brazilian_point(pts, R, P)).max() < 2e-3 * centre_value
    centre = sol.stress(np.zeros((1, 2)))[0]
    assert centre[1] == pytest.approx(centre_value, rel=1e-3)
    assert centre[0] == pytest.approx(-centre_value / 3, rel=1e-3)


def _strip(points: np.ndarray, a: float, q: float = 1.0) -> np.ndarray:
    """Half-plane y < 0 under pressure q on |x| < a: Flamant integrated over the strip."""
    t, w = np.polynomial.legendre.leggauss(64)
    src = np.stack([a * t, np.zeros_like(t)], axis=1)
    d = np.tile([0.0, -1.0], (len(t), 1))
    return flamant(points, src, d, q * a * w)


def _iso_problem(domain, tractions, breakpoints):
    from stressgeo_plugins.fabric.expression import ExpressionFabric

    fabric = ExpressionFabric(sp.Rational(1, 2), sp.Integer(0), sp.Rational(1, 2))
    return Problem(domain, fabric, TractionBoundaryData(domain, tractions, breakpoints))


def _patch(a):
    def top(pts, piece, u):
        return np.stack([np.zeros(len(pts)), (np.abs(pts[:, 0]) < a).astype(float)], axis=1)
    return top


def test_flamant_exact_tractions_on_a_block():
    """A 8×4 block carrying the half-plane strip-load field's own tractions on its sides and
    bottom, and the patch pressure on top: the FE field is Flamant's to 2e-4 of the peak at
    depths 0.5..3 (a test of the traction → boundary-data → FE chain on straight parts)."""
    from stressgeo_plugins.backends.mfem_backend import MFEMBackend, MFEMParams

    L, H, a = 4.0, 4.0, 0.25
    dom = D.rectangle([-L, -H, L, 0.0])

    def exact_traction(pts, piece, u):
        return np.einsum("nij,nj->ni", _strip(pts, a), piece.normal(u))

    prob = _iso_problem(dom, {"bottom": exact_traction, "left": exact_traction,
                              "right": exact_traction, "top": _patch(a)},
                        {"top": [(L - a) / (2 * L), (L + a) / (2 * L)]})
    sol = MFEMBackend().solve(prob, MFEMParams(h=1.0, order=6, refine=[[-a, 0.0], [a, 0.0]],
                                               refine_h=0.05))
    X, Z = np.meshgrid(np.linspace(-2, 2, 21), np.linspace(-0.5, -3, 11))
    pts = np.stack([X.ravel(), Z.ravel()], axis=1)
    exact = voigt(_strip(pts, a))
    assert np.abs(sol.stress(pts) - exact).max() < 2e-4 * np.abs(exact).max()


def test_flamant_point_load_on_wide_deep_layer():
    """Point-like load (pressure 1 on |x| < 0.1) on a 40×20 layer, balanced by a uniform
    reaction on the bottom, free sides: below the load the vertical stress profile is
    Flamant's half-plane solution to 0.3 % of its peak at each depth z = 0.5, 1, 2 (the
    finite layer and its reaction account for the rest)."""
    from stressgeo_plugins.backends.mfem_backend import MFEMBackend, MFEMParams

    L, H, a = 20.0, 20.0, 0.1
    dom = D.rectangle([-L, -H, L, 0.0])

    def bottom(pts, piece, u):
        return np.stack([np.zeros(len(pts)), np.full(len(pts), -a / L)], axis=1)

    prob = _iso_problem(dom, {"top": _patch(a), "bottom": bottom},
                        {"top": [(L - a) / (2 * L), (L + a) / (2 * L)]})
    sol = MFEMBackend().solve(prob, MFEMParams(h=5.0, order=6, refine=[[0.0, 0.0]],
                                               refine_h=0.05, refine_grade=0.3))
    xs = np.linspace(-2, 2, 41)
    for z in (0.5, 1.0, 2.0):
        pts = np.stack([xs, np.full_like(xs, -z)], axis=1)
        exact = _strip(pts, a)[:, 1, 1]
        assert np.abs(sol.stress(pts)[:, 1] - exact).max() < 3e-3 * exact.max()
    # the strip is point-like at these depths: peak 2P/(πz) to (a/z)² (Flamant, P = 2a)
    assert exact.max() == pytest.approx(2 * (2 * a) / (np.pi * z), rel=0.01)


def test_iterative_solver_matches_direct():
    """GMRES with an incomplete-LU preconditioner reaches the direct solution (same errors)."""
    direct = run(mms(DOMAINS["disk"], 0.2, 4))
    iterative = run(mms(DOMAINS["disk"], 0.2, 4, linear_solver="iterative"))
    assert iterative.solution.residual < 1e-8
    assert iterative.solution.info["iterations"] < 50
    for key in ("psi_l2_rel", "sigma_l2_rel"):
        assert iterative.errors[key] == pytest.approx(direct.errors[key], rel=1e-3)


def test_static_condensation_matches_full_solve():
    """Eliminating the bubble dofs first changes the cost, not the discrete solution."""
    full = run(mms(DOMAINS["polygon"], 0.3, 5, condense=False))
    cond = run(mms(DOMAINS["polygon"], 0.3, 5))
    assert cond.solution.info["condensed"] and not full.solution.info["condensed"]
    assert cond.solution.info["condensed_unknowns"] < 0.7 * cond.solution.dofs
    assert cond.solution.dofs == full.solution.dofs
    assert np.allclose(cond.solution.psi_coef, full.solution.psi_coef, rtol=0, atol=1e-11)
    assert np.allclose(cond.solution.w_coef, full.solution.w_coef, rtol=0,
                       atol=1e-9 * np.abs(full.solution.w_coef).max())
    assert cond.solution.residual < 1e-10


@pytest.mark.parametrize("fabric", [
    {"Fxx": "1e-8*(1 + 0.3*x)", "Fxy": "1e-8*0.1*sin(y)", "Fyy": "1e-8*0.6"},
    {"Fxx": "1e8*(1 + 0.3*x)", "Fxy": "1e8*0.1*sin(y)", "Fyy": "1e8*0.6"},
    {"Fxx": "1 + 0.3*x", "Fxy": "0", "Fyy": "1e-6"},
])
def test_stability_under_fabric_magnitude_and_near_degenerate_anisotropy(fabric):
    """cF solves like F for any c > 0, and λmin/λmax = 1e-6 loses no accuracy: p = 6 keeps
    its σ error near 1e-8 (3.5e-9 for the unscaled fabric) and a residual near 1e-15."""
    import tomllib

    case = tomllib.loads((Path(__file__).parents[2] / "cases" / "mfem-aniso-mms.toml")
                         .read_text())
    case["fabric"] = {"estimator": "expression", **fabric}
    res = run_case(load_case(case), write=False)
    assert res.ok, res.error
    assert res.solution.residual < 1e-12
    assert res.errors["sigma_l2_rel"] < 2e-8
