"""The point-load response probe (docs/theory.md §6 level 3) against Flamant's half-plane solution
and on synthetic ray fields."""

import copy

import numpy as np
import pytest

from tests.conftest import read_case
from workbench import load_case, run_case
from workbench.continuum.probe import analyse, boundary_data, flamant_normal_stress, geometry
from workbench.errors import CaseError
from workbench.geometry.domain import rectangle

FLAMANT_FWHM_OVER_Z = 2 * np.sqrt(np.sqrt(2) - 1)


def probe_case(F=(0.5, 0.0, 0.5), h=0.04):
    case = copy.deepcopy(read_case("point-load.toml"))
    case["solver"]["h"] = h
    case["fabric"].update(Fxx=float(F[0]), Fxy=float(F[1]), Fyy=float(F[2]))
    return case


def test_isotropic_layer_matches_flamant():
    """One peak, FWHM ∝ z with Flamant's constant, peak stress 2F/(πz) (layer 8 × 4, depths
    0.4–1.2, patch width 0.1: finite-layer and patch effects stay below the tolerances)."""
    res = run_case(load_case(probe_case(h=0.025)), write=False)
    assert res.ok, res.error
    r = res.classification.numbers["response"]
    assert res.classification.verdict == "elliptic" and r["indicates"] == "elliptic"
    for d in r["depths"]:
        assert d["peaks"] == 1
        assert d["offsets"][0] == pytest.approx(0.0, abs=0.011)
        assert d["widths"][0] / d["z"] == pytest.approx(FLAMANT_FWHM_OVER_Z, rel=0.02)
        peak = flamant_normal_stress(np.array(0.0), np.array(d["z"]), 1.0)
        assert d["max"] == pytest.approx(peak, rel=0.03)
    assert r["width_exponent"] == pytest.approx(1.0, abs=0.05)
    # the whole profile, not only its peak, at z = 0.8
    pts = np.column_stack([np.linspace(-2, 2, 41), np.full(41, -0.8)])
    sig = res.solution.stress(pts)[:, 1]
    ref = flamant_normal_stress(pts[:, 0], 0.8, 1.0)
    assert np.abs(sig - ref).max() < 0.04 * ref.max()


@pytest.mark.parametrize("angle", [0.0, 30.0])
def test_strong_anisotropy_still_spreads_like_z(angle):
    a = np.radians(angle)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    M = R @ np.diag([1.0, 0.1]) @ R.T   # λmax/λmin = 10
    res = run_case(load_case(probe_case((M[0, 0], M[0, 1], M[1, 1]))), write=False)
    r = res.classification.numbers["response"]
    print(f"angle {angle}: peaks {[d['peaks'] for d in r['depths']]}, "
          f"width exponent {r['width_exponent']:.3f}, offset exponent {r['offset_exponent']}")
    assert 0.85 <= r["width_exponent"] <= 1.15
    assert r["indicates"] == "elliptic" and res.classification.verdict == "elliptic"
    if angle:
        # the tilted fabric tilts the response: the peak drifts linearly with depth
        assert r["offset_exponent"] == pytest.approx(1.0, abs=0.1)


def ray_field(width_of_z, c=0.8):
    """σ_yy of two rays at x = ±c z with a width law w(z) (a hyperbolic-like response)."""
    def stress(points):
        x, z = points[:, 0], -points[:, 1]
        w = width_of_z(z)
        s = sum(np.exp(-0.5 * ((x - sgn * c * z) / w) ** 2) / w for sgn in (-1, 1))
        return np.column_stack([np.zeros_like(s), s, np.zeros_like(s)])
    return stress


@pytest.mark.parametrize("law, exponent", [(lambda z: 0.05 + 0 * z, 0.0),
                                           (lambda z: 0.08 * np.sqrt(z), 0.5)])
def test_rays_are_recognised_as_hyperbolic(law, exponent):
    g = geometry(rectangle([-4, -4, 4, 0]), "top", 0.1, 1.0, 0.5)
    r = analyse(ray_field(law), g, list(np.linspace(0.4, 1.6, 7)), samples=4001)
    assert r["peaks_median"] == 2
    assert r["offset_exponent"] == pytest.approx(1.0, abs=0.02)
    assert r["width_exponent"] == pytest.approx(exponent, abs=0.05)
    assert r["indicates"] == "hyperbolic"
    ratios = [v for v in r["width_over_offset"] if v is not None]
    assert ratios[-1] < ratios[0]  # w / x_p → 0 with depth


def test_elastic_two_peaks_are_not_hyperbolic():
    g = geometry(rectangle([-4, -4, 4, 0]), "top", 0.1, 1.0, 0.5)
    r = analyse(ray_field(lambda z: 0.3 * z), g, list(np.linspace(0.4, 1.6, 7)), samples=4001)
    assert r["peaks_median"] == 2 and r["indicates"] == "elliptic"
    assert r["width_exponent"] == pytest.approx(1.0, abs=0.05)


@pytest.mark.parametrize("side, position", [("top", 0.3), ("left", 0.7), ("bottom", 0.5)])
def test_probe_loads_balance_for_any_side_and_position(side, position):
    d = rectangle([0, 0, 3, 2])
    data = boundary_data(d, geometry(d, side, 0.2, 2.0, position))  # raises if unbalanced
    assert np.abs(data.net_force).max() < 1e-12 and abs(data.net_moment) < 1e-12
    assert data.load_scale >= 4.0 - 1e-12  # patch force 2 plus a reaction of at least 2


@pytest.mark.parametrize("edit, fragment", [
    ({"loading": {"kind": "uniform", "stress": {"xx": 1.0, "yy": 0.0, "xy": 0.0}}},
     "remove the [loading] section"),
    ({"solver": None}, "[probe] needs a [solver]"),
    ({"probe": {"width": 9.0}}, "does not fit on the top side"),
    ({"probe": {"width": 0.1, "depths": [0.5, 5.0]}}, "strictly between 0 and the layer"),
    ({"probe": {"width": 0.1, "sidee": "top"}}, "[probe] sidee: unknown key"),
])
def test_probe_case_errors(edit, fragment):
    case = probe_case()
    for k, v in edit.items():
        if v is None:
            case.pop(k)
        else:
            case[k] = v
    with pytest.raises(CaseError) as info:
        load_case(case)
    assert fragment in str(info.value)


@pytest.mark.requires("mfem", "gmsh")
def test_probe_with_the_mfem_backend_matches_flamant():
    case = probe_case()
    case["solver"] = {"backend": "mfem", "h": 0.5, "order": 4, "refine": [[0.0, 0.0]],
                      "refine_h": 0.03}
    res = run_case(load_case(case), write=False)
    assert res.ok, res.error
    r = res.classification.numbers["response"]
    assert res.classification.verdict == "elliptic"
    for d in r["depths"]:
        assert d["peaks"] == 1
        assert d["widths"][0] / d["z"] == pytest.approx(FLAMANT_FWHM_OVER_Z, rel=0.03)
        peak = flamant_normal_stress(np.array(0.0), np.array(d["z"]), 1.0)
        assert d["max"] == pytest.approx(peak, rel=0.03)
    assert r["width_exponent"] == pytest.approx(1.0, abs=0.05)


def strip_load(b, force=1.0):
    """σ_yy of an elastic half-plane under a uniform strip load of width b (Flamant
    integrated over the patch, closed form): (P/π)[atan(u/z) + zu/(u² + z²)] from x-b/2 to
    x+b/2, P = force/b."""
    def stress(points):
        x, z = points[:, 0], -points[:, 1]

        def prim(u):
            return np.arctan(u / z) + z * u / (u**2 + z**2)
        s = force / b / np.pi * (prim(x + b / 2) - prim(x - b / 2))
        return np.column_stack([np.zeros_like(s), s, np.zeros_like(s)])
    return stress


@pytest.mark.parametrize("patch, depths", [(10.0, [6.0, 9.0, 12.0, 15.0, 18.0]),
                                           (10.0, list(np.linspace(5, 25, 9))),
                                           (0.1, [0.4, 0.5, 0.6, 0.7, 0.8, 1.0, 1.2])])
def test_ideal_half_plane_with_a_finite_patch_has_width_exponent_one(patch, depths):
    """The shipped discrete patch (10 wide, depths 6–18): a plain log-log fit of the FWHM
    gives 0.67; the fit w² = w0² + (c z)^{2β} gives β = 1 within 0.1. Five depths are too few
    for a label (six resolved ones are needed)."""
    g = geometry(rectangle([-60, -40, 60, 0]), "top", patch, 1.0, 0.5)
    r = analyse(strip_load(patch), g, depths, samples=24001)
    assert r["width_exponent"] == pytest.approx(1.0, abs=0.1)
    if patch == 10.0 and depths[0] == 6.0:
        assert r["width_exponent_without_patch"] == pytest.approx(0.67, abs=0.01)
    if len(depths) < 6:   # too few depths for a label (the widths are still fitted)
        assert r["indicates"] is None and "no label" in r["pattern"]
    else:
        # the RMS spread of a profile cut at ±60 loses Flamant's 1/a² tails: it grows
        # slower than z here, but no ray is read
        assert r["indicates"] == "elliptic" and "ray-like" not in r["pattern"]


def test_fixed_channels_are_not_rays():
    """Peaks locked at fixed x (a striped fabric's channels) whose width stays put: tracked
    as channels, not rays, so not hyperbolic."""
    def channels(points):
        x = points[:, 0]
        s = sum(np.exp(-0.5 * ((x - x0) / 0.08) ** 2) for x0 in (-0.6, 0.6))
        return np.column_stack([np.zeros_like(s), s, np.zeros_like(s)])
    g = geometry(rectangle([-4, -4, 4, 0]), "top", 0.1, 1.0, 0.5)
    r = analyse(channels, g, list(np.linspace(0.4, 1.6, 7)), samples=4001)
    kinds = [t["kind"] for t in r["tracks"]]
    assert kinds == ["channel", "channel"]
    assert r["indicates"] == "elliptic" and "ray-like" not in r["pattern"]


def test_striped_layer_point_load_is_not_called_a_ray():
    """The shipped strong-stripes layer: whatever peaks the solve shows, none is a narrowing
    ray from the patch; the off-centre peaks are fixed channels."""
    case = copy.deepcopy(read_case("verdict-stripes.toml"))
    case["verdict"].pop("saint_venant")
    res = run_case(load_case(case), write=False)
    assert res.ok, res.error
    (t,) = res.classification.numbers["behaviour"]["tests"]
    kinds = {tr["kind"] for tr in t["numbers"]["tracks"] if tr["kind"] != "short"}
    print(t["label"])
    assert "channel" in kinds
    assert t["indicates"] == "elliptic"
