"""Tractions on a domain with a hole (workbench.continuum.holes): the hole's affine constants
fixed by the no-source, no-dipole conditions on w = F:∇∇ψ, against exact solutions."""

import numpy as np
import pytest
import sympy as sp

from workbench import load_case, run_case
from workbench.errors import CaseError, LoadingError

A_IN, B_OUT = 0.5, 1.0

# every test here meshes with gmsh (and most solve with mfem)
pytestmark = pytest.mark.requires("mfem", "gmsh")


def annulus_points(centre, n=400, seed=0):
    rng = np.random.default_rng(seed)
    r = np.sqrt(rng.uniform(A_IN**2, B_OUT**2, n))
    th = rng.uniform(0, 2 * np.pi, n)
    return np.column_stack([centre[0] + r * np.cos(th), centre[1] + r * np.sin(th)]), r, th


def lame_case(p_in, p_out, h, order):
    return {"domain": {"shape": "annulus", "center": [0.0, 0.0], "inner": A_IN, "outer": B_OUT},
            "fabric": {"estimator": "expression", "Fxx": 0.5, "Fyy": 0.5},
            "loading": {"kind": "traction",
                        # a pressure P pushing on a side is t = P n, n outward of the domain
                        "outer": {"tx": f"{p_out}*cos(theta)", "ty": f"{p_out}*sin(theta)"},
                        "inner": {"tx": f"-{p_in}*cos(theta)", "ty": f"-{p_in}*sin(theta)"}},
            "solver": {"backend": "mfem", "h": h, "order": order}}


def lame_stress(p_in, p_out, r, th):
    """Lamé's thick cylinder, compression positive (the same for any elastic constants)."""
    a2, b2 = A_IN**2, B_OUT**2
    A = (p_in * a2 - p_out * b2) / (b2 - a2)
    B = (p_in - p_out) * a2 * b2 / (b2 - a2)
    srr, stt = -(A - B / r**2), -(A + B / r**2)
    c, s = np.cos(th), np.sin(th)
    return np.column_stack([srr * c * c + stt * s * s, srr * s * s + stt * c * c,
                            (srr - stt) * s * c])


def test_pressurised_annulus_is_lames_solution_and_converges():
    pts, r, th = annulus_points((0.0, 0.0))
    exact = lame_stress(1.0, 0.2, r, th)
    errs = []
    for h in (0.2, 0.1):
        res = run_case(load_case(lame_case(1.0, 0.2, h, 4)), write=False)
        assert res.ok, res.error
        errs.append(np.abs(res.solution.stress(pts) - exact).max() / np.abs(exact).max())
        # the hole's constants: only the constant one acts for an axisymmetric load
        a, bx, by = res.solution.info["hole_constants"][0]
        assert abs(a) > 1e-2 and max(abs(bx), abs(by)) < 1e-3 * abs(a)
    print("Lamé relative max error, p = 4, h = 0.2, 0.1:", errs)
    assert errs[1] < 3e-3
    assert errs[0] / errs[1] > 2**3 * 0.7  # σ converges at order p - 1 = 3


def test_anisotropic_fabric_and_non_axisymmetric_load_recover_the_exact_stress():
    """Homogeneous anisotropic F and a quartic ψ with F:∇∇ψ harmonic (a source-free exact
    solution, smooth across the hole), on an annulus off the origin, loaded by the exact
    tractions t = σ·n on both circles."""
    x, y, th = sp.symbols("x y theta", real=True)
    cx, cy = 0.3, -0.2
    F = [[sp.Integer(1), sp.Rational(1, 5)], [sp.Rational(1, 5), sp.Rational(1, 2)]]
    psi = x**3 + 2 * x**2 * y - x * y**2 + 3 * y**3 + sp.Rational(1, 10) * x**4 \
        - sp.Rational(2, 5) * x**2 * y**2
    w = F[0][0] * psi.diff(x, 2) + 2 * F[0][1] * psi.diff(x, y) + F[1][1] * psi.diff(y, 2)
    assert sp.simplify(w.diff(x, 2) + w.diff(y, 2)) == 0
    sxx, syy, sxy = psi.diff(y, 2), psi.diff(x, 2), -psi.diff(x, y)
    n = (sp.cos(th), sp.sin(th))

    def traction(sign):
        return {"tx": str(sign * (sxx * n[0] + sxy * n[1])),
                "ty": str(sign * (sxy * n[0] + syy * n[1]))}

    case = {"domain": {"shape": "annulus", "center": [cx, cy], "inner": A_IN, "outer": B_OUT},
            "fabric": {"estimator": "expression", "Fxx": 1.0, "Fxy": 0.2, "Fyy": 0.5},
            "loading": {"kind": "traction", "outer": traction(1), "inner": traction(-1)},
            "solver": {"backend": "mfem", "h": 0.15, "order": 7}}
    res = run_case(load_case(case), write=False)
    assert res.ok, res.error
    pts, _, _ = annulus_points((cx, cy))
    f = [sp.lambdify((x, y), e) for e in (sxx, syy, sxy)]
    exact = np.column_stack([np.broadcast_to(g(pts[:, 0], pts[:, 1]), len(pts)) for g in f])
    err = np.abs(res.solution.stress(pts) - exact).max() / np.abs(exact).max()
    base = res.solution.parts[0]           # the loads alone, hole constants left at zero
    err_base = np.abs(base.stress(pts) - exact).max() / np.abs(exact).max()
    print(f"annulus, anisotropic: relative max σ error {err:.2e} (without the hole "
          f"conditions {err_base:.2e}); constants {res.solution.info['hole_constants']}")
    assert err < 2e-6          # measured 3.5e-7 (p = 5: 1.5e-4, p = 6: 9.8e-6 on this mesh)
    assert err_base > 1e-2


def test_unbalanced_hole_loads_are_refused_naming_the_hole():
    case = lame_case(1.0, 0.2, 0.2, 3)
    case["loading"]["inner"] = {"tx": "1.0", "ty": "0"}
    with pytest.raises(LoadingError) as info:
        from workbench.run.validate import validate_case

        validate_case(load_case(case))
    assert "on the hole (parts inner) are not in equilibrium" in str(info.value)


def test_theta_is_allowed_on_both_circles():
    load_case(lame_case(1.0, 0.0, 0.2, 3))
    bad = lame_case(1.0, 0.0, 0.2, 3)
    bad["loading"]["ring"] = {"tx": 1.0}
    with pytest.raises(CaseError, match="unknown boundary part 'ring'.*outer, inner"):
        load_case(bad)
