"""Exact stress of homogeneous anisotropic fabrics under the behaviour tests' loads
(docs/theory.md §6): the closed-form half-plane against the q-integral of the harmonic
solutions and Flamant, the layer against its boundary conditions and the half-plane, and the
point-load classifier on these exact solutions up to λmax/λmin = 1e6."""

import numpy as np
import pytest

from workbench.continuum import exact, probe
from workbench.continuum import saint_venant as sv
from workbench.geometry.domain import rectangle


def rotated(ratio, degrees):
    t = np.radians(degrees)
    R = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    M = R @ np.diag([1.0, ratio]) @ R.T
    return float(M[0, 0]), float(M[0, 1]), float(M[1, 1])


def test_isotropic_patch_is_flamant_integrated():
    """Closed form (P/π)[atan(u/z) + zu/(u² + z²)] over the patch, for σ_zz; Flamant's line
    load σ = 2f/(π r⁴) (z³, x²z, xz²) in the limit of a narrow patch."""
    b, z = 0.3, 0.7
    a = np.linspace(-2, 2, 41)

    def prim(u):
        return np.arctan(u / z) + z * u / (u ** 2 + z ** 2)
    s = exact.half_plane_patch((1.0, 0.0, 1.0), a, np.full_like(a, z), b)
    np.testing.assert_allclose(s[1], (prim(a + b / 2) - prim(a - b / 2)) / (np.pi * b),
                               atol=1e-14)
    line = exact.half_plane_patch((2.0, 0.0, 2.0), a, np.full_like(a, z), 1e-6)
    r4 = (a ** 2 + z ** 2) ** 2
    ref = 2 / np.pi / r4 * np.stack([a ** 2 * z, np.full_like(a, z ** 3), a * z ** 2])
    np.testing.assert_allclose(line, ref, atol=1e-9)


@pytest.mark.parametrize("F", [(0.7525, -0.4286826, 0.2575), (1.0, 0.3, 0.25),
                               (1.0, 0.0, 0.01), (0.01, 0.0, 1.0)])
def test_closed_form_patch_is_the_integral_of_the_harmonics(F):
    """σ = (1/π) Re ∫_0^∞ P̂(q) σ_q(z) e^{iqa} dq with P̂ = sinc(qb/2), σ_q the harmonic
    solution (the 'by FFT' reference), at depth 0.5: the closed form within the quadrature's
    own error."""
    b, z = 0.3, 0.5
    top = 1500.0 / (z * exact.decay_rate(F)) ** 0.5
    q = np.concatenate([np.linspace(1e-12, 20.0, 200001)[:-1], np.linspace(20.0, top, 400001)])
    amp = exact.layer_harmonic(F, q, [z])[:, :, 0] * np.sinc(q * b / (2 * np.pi))
    a = np.linspace(-1.5, 1.5, 7)
    num = np.array([np.trapezoid(amp * np.exp(1j * q * x), q, axis=1).real / np.pi
                    for x in a]).T
    closed = exact.half_plane_patch(F, a, np.full_like(a, z), b)
    assert np.abs(num - closed).max() < 1e-5 * np.abs(closed).max()


@pytest.mark.parametrize("F", [(1.0, 0.0, 1.0), (1.0, 0.3, 0.25), (1e-6, 0.0, 1.0),
                               (1.0, 0.0, 1e-6)])
def test_layer_harmonic_meets_its_boundary_conditions(F):
    """σ_zz = top at z = 0, bottom at z = H, σ_az = 0 on both; modes solve the symbol; a
    thick layer near its top is the half-plane."""
    q, H = np.array([2.0, 7.0]), 1.5
    amp = exact.layer_harmonic(F, q, [0.0, H], H, top=1.0, bottom=0.3)
    np.testing.assert_allclose(amp[1, :, 0], 1.0, atol=1e-12)
    np.testing.assert_allclose(amp[1, :, 1], 0.3, atol=1e-12)
    np.testing.assert_allclose(amp[2], 0.0, atol=1e-12)
    mL, mF = exact.slopes(F)
    assert abs(F[0] + 2 * F[1] * mF + F[2] * mF ** 2) < 1e-12 * max(F)
    z = np.linspace(0.05, 1.0, 5)
    thick = exact.layer_harmonic(F, [9.0], z, 40.0 / exact.decay_rate(F))
    np.testing.assert_allclose(thick, exact.layer_harmonic(F, [9.0], z), atol=1e-12)


def test_soft_along_the_side_decays_over_the_layer_not_the_half_plane():
    """diag(1e-8, 1) under 8 periods on a layer 8 × 3: ℓ/λ = 2.459 in the layer free at the
    bottom (what a solve measures), 1716 in the half-plane."""
    g = sv.geometry(rectangle([-4, -3, 4, 0]), "top", 8)
    z = sv.default_depths(g)
    FL = (1e-8, 0.0, 1.0)
    layer = sv.amplitude_of(*sv.exact_stress(FL, 1.0, z, thickness=3.0))
    half = sv.amplitude_of(*sv.exact_stress(FL, 1.0, z))
    assert sv.decay_length(z, layer)[0] == pytest.approx(2.459, abs=1e-3)
    assert sv.decay_length(z, half)[0] == pytest.approx(1716, rel=1e-3)


def test_layer_patch_carries_the_force_and_matches_the_half_plane_near_the_patch():
    F = (1.0, 0.3, 0.25)
    a = np.linspace(-40, 40, 8001)
    out = exact.layer_patch(F, 80.0, 80.0, 0.3, 1.0, a[0], a[1] - a[0], len(a), [0.5, 1.0])
    np.testing.assert_allclose(np.trapezoid(out[1], a, axis=1), 1.0, rtol=1e-6)
    near = np.abs(a) < 1.0
    half = np.stack([exact.half_plane_patch(F, a[near], np.full(near.sum(), z), 0.3)
                     for z in (0.5, 1.0)], 1)
    # the periodic images and the bottom 80 deep add σ of order 1/80
    assert np.abs(out[:, :, near] - half).max() < 0.03 * np.abs(half).max()


def exact_profiles(kind, F, a, z, b):
    if kind == "half-plane":
        return np.stack([exact.half_plane_patch(F, a, np.full_like(a, zk), b)[1] for zk in z])
    return exact.layer_patch_normal_profiles(F, 8.0, 4.0, b, 1.0, a, 0.0, z)


@pytest.mark.parametrize("kind", ["half-plane", "layer"])
@pytest.mark.parametrize("ratio", [1.0, 1e-2, 1e-4, 1e-6])
@pytest.mark.parametrize("degrees", [0.0, 30.0, 90.0])
def test_classifier_calls_exact_anisotropic_solutions_elastic_like(kind, ratio, degrees):
    """The exact point-load response of a homogeneous fabric (anisotropic elasticity, the
    elliptic equation) is labelled elliptic at every anisotropy up to 1e6:1, whether the
    fabric spreads the load wide (major axis along the side), keeps it in a beam as narrow as
    the patch (across), or tilts it (30°)."""
    F = rotated(ratio, degrees)
    g = probe.geometry(rectangle([-4, -4, 4, 0]), "top", 0.1, 1.0, 0.5)
    z = np.array([0.4, 0.5, 0.6, 0.7, 0.8, 1.0, 1.2])
    a = np.linspace(-4, 4, 801)
    r = probe.analyse_profiles(a, z, exact_profiles(kind, F, a, z, 0.1), g,
                               anisotropy=ratio)
    print(kind, ratio, degrees, r["pattern"])
    assert r["indicates"] == "elliptic"
    assert r["spread"]["resolved_depths"] == len(z)


def test_fewer_than_six_resolved_depths_give_no_label():
    F = (1.0, 0.0, 1.0)
    g = probe.geometry(rectangle([-4, -4, 4, 0]), "top", 0.1, 1.0, 0.5)
    z = np.array([0.4, 0.6, 0.8, 1.0, 1.2])
    a = np.linspace(-4, 4, 801)
    r = probe.analyse_profiles(a, z, exact_profiles("half-plane", F, a, z, 0.1), g)
    assert r["indicates"] is None and "no label" in r["pattern"]
