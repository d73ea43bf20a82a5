"""Boundary data from tractions (docs/theory.md §5) against exact Airy functions."""

import numpy as np
import pytest

from workbench.continuum.boundary_data import (
    ExpressionTraction,
    TractionBoundaryData,
    uniform_stress_psi,
)
from workbench.errors import LoadingError
from workbench.geometry.domain import disk, polygon, rectangle


def uniform_tractions(domain, s):
    """t = σ·n on every part for a uniform stress σ = [[xx, xy], [xy, yy]]."""
    sig = np.array([[s[0], s[2]], [s[2], s[1]]])

    def traction(points, piece, u):
        return piece.normal(u) @ sig.T

    return {p: traction for p in domain.parts}


def affine_free(psi, grad, points, ref_psi, ref_grad):
    """Differences after removing the affine part fixed at the first point."""
    dg = grad - ref_grad
    dp = psi - ref_psi
    c = dg[0]
    return dp - dp[0] - (points - points[0]) @ c, dg - c


@pytest.mark.parametrize("domain", [
    rectangle([0.0, -1.0, 2.0, 0.5]),
    polygon([[0, 0], [2, 0], [2.5, 1.5], [0.5, 2]]),
    disk([0.3, -0.2], 1.3),
])
def test_uniform_stress_integrates_to_its_quadratic(domain):
    s = (1.0, 2.0, 0.3)
    data = TractionBoundaryData(domain, uniform_tractions(domain, s))
    pts = domain.boundary_points(37)
    psi, grad = data.evaluate(pts)
    ex = uniform_stress_psi(*s)
    ref_psi = ex(pts[:, 0], pts[:, 1])
    ref_grad = np.stack([ex.diff("x")(pts[:, 0], pts[:, 1]),
                         ex.diff("y")(pts[:, 0], pts[:, 1])], axis=1)
    dp, dg = affine_free(psi, grad, pts, ref_psi, ref_grad)
    assert np.abs(dg).max() < 1e-12
    assert np.abs(dp).max() < 1e-12


def test_pressure_on_a_disk_from_polar_expressions():
    d = disk([0.0, 0.0], 2.0)
    # pressure P: t = P n = P (cos θ, sin θ); ψ = P r²/2 up to an affine function
    data = TractionBoundaryData(d, {"boundary": ExpressionTraction("3*cos(theta)",
                                                                     "3*sin(theta)",
                                                                     curved=True)})
    pts = d.boundary_points(50)
    psi, grad = data.evaluate(pts)
    dp, dg = affine_free(psi, grad, pts, 1.5 * (pts**2).sum(1), 3.0 * pts)
    assert np.abs(dp).max() < 1e-11 and np.abs(dg).max() < 1e-11


def test_unbalanced_force_and_moment_are_stated():
    d = rectangle([0, 0, 2, 1])
    with pytest.raises(LoadingError) as info:
        TractionBoundaryData(d, {"top": ExpressionTraction(0, "-1")})
    msg = str(info.value)
    assert "not in equilibrium" in msg
    assert "(Fx, Fy) = (0, -2)" in msg
    assert "M = -2" in msg  # ∫_0^2 x·(-1) dx


def test_pure_couple_is_rejected_with_its_moment():
    d = rectangle([0, 0, 1, 1])
    t = {"top": ExpressionTraction(0, "-(x - 0.5)"), "bottom": ExpressionTraction(0, "-(x - 0.5)")}
    with pytest.raises(LoadingError) as info:
        TractionBoundaryData(d, t)
    assert "(Fx, Fy) = (0, 0)" in str(info.value)
    assert "M = -0.166667" in str(info.value)


def test_points_off_the_boundary_are_refused():
    d = rectangle([0, 0, 1, 1])
    data = TractionBoundaryData(d, {})
    with pytest.raises(LoadingError, match="away from the boundary"):
        data.evaluate(np.array([[0.5, 0.5]]))
