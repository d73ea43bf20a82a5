"""Theory against grains, fairly: the kernel's M, the same truncated kernel on both sides,
baselines and skills, load windows, Mohr–Coulomb (docs/theory.md §3, §8, §9)."""

from __future__ import annotations

import numpy as np
import pytest
from stressgeo_plugins.fabric.loop import loop_field, resolve_width
from stressgeo_plugins.sources.synthetic import make_synthetic

from workbench.continuum.validity import mohr_coulomb_check
from workbench.geometry.domain import rectangle
from workbench.grains import forces as fm
from workbench.grains.coarse_grain import SmoothField, make_kernel, width_from_M
from workbench.grains.comparison import compare_stress, skill, window_study
from workbench.grains.network import build_network


@pytest.mark.parametrize("name", ["gaussian", "lucy"])
def test_kernel_effective_area_is_the_square_of_its_mass_over_its_square(name):
    # (∫K)² / ∫K² by brute-force quadrature on a fine grid, against the closed form
    k = make_kernel(name, 1.7)
    h = 0.02
    g = np.arange(-k.support - h, k.support + h, h)
    X, Y = np.meshgrid(g, g)
    W, _, _ = k.terms(np.stack([X.ravel(), Y.ravel()], 1))
    mass, sq = W.sum() * h * h, (W ** 2).sum() * h * h
    assert mass ** 2 / sq == pytest.approx(k.effective_area, rel=1e-4)
    if name == "gaussian":
        assert k.effective_area == pytest.approx(4 * np.pi * 1.7 ** 2, rel=1e-5)


@pytest.mark.parametrize("name", ["gaussian", "lucy"])
def test_M_is_the_number_of_sites_a_kernel_average_really_counts(name):
    # a kernel average of independent unit-variance values on Poisson sites of density ρ has
    # variance 1/M with M = ρ A_eff (Σ W² / (Σ W)² = 1/(ρ A_eff)): the meaning of M
    rng = np.random.default_rng(3)
    rho, M, L = 2.0, 60.0, 80.0
    w = width_from_M(M, rho, name)
    sites = rng.random((int(rho * L * L), 2)) * L
    vals = rng.standard_normal(len(sites))
    f = SmoothField(sites, vals, np.ones(len(sites)), make_kernel(name, w),
                    box=(0, 0, L, L), periodic=(True, True))
    g = np.linspace(0, L, 24, endpoint=False)
    X, Y = np.meshgrid(g, g)
    A, _, _, B, _, _ = f.sums(np.stack([X.ravel(), Y.ravel()], 1), derivatives=False)
    var = float(np.var(A[:, 0] / (rho * 1.0)))     # ∫K = 1: the sum over sites ≈ ρ at B
    print(f"{name}: M = {M}, w = {w:.3f}, variance × M = {var * M:.3f} (1 expected)")
    assert var * M == pytest.approx(1.0, rel=0.25)
    assert B.mean() == pytest.approx(rho, rel=0.05)


@pytest.fixture(scope="module")
def uniaxial_small():
    """An isostatic synthetic packing (homogeneous) under a uniform load, solved on a box."""
    p = make_synthetic(size=[44.0, 44.0], seed=4, mu=0.5)
    net = build_network(p)
    w, _ = resolve_width(net, 250.0, None)
    kernel = make_kernel("gaussian", w)
    dom = rectangle([w, w, 44.0 - w, 44.0 - w])
    sols = {win: fm.solve_forces(net, domain=dom, stress=[0.0, 1.0, 0.0], window=win)
            for win in (3, 6, 12)}
    return net, kernel, dom, sols


def uniform(stress):
    s = np.asarray(stress, float)
    return lambda p: np.broadcast_to(s, (len(p), 3)).copy()


def test_fair_comparison_has_no_boundary_band_excess(uniaxial_small):
    """Homogeneous packing, uniform load: the continuum answer is the uniform stress (any
    constant fabric). Treated alike, the band next to the boundary is no worse than the
    interior (within 20 %); untreated, the truncation alone makes it much worse."""
    net, kernel, dom, sols = uniaxial_small
    c = compare_stress(sols[6], kernel, uniform([0.0, 1.0, 0.0]), dom, samples=30)
    bands = c["by_distance_from_boundary"]
    raw = c["untreated"]["by_distance_from_boundary"]
    print("fair bands", [round(b["sigma_l2_rel"], 3) for b in bands],
          "untreated", [round(b["sigma_l2_rel"], 3) for b in raw],
          "kernel mass", [round(b["mean"], 3) for b in c["kernel_mass_by_band"]])
    assert bands[0]["from_widths"] == 0.0 and len(bands) >= 3
    assert bands[0]["sigma_l2_rel"] <= 1.2 * bands[-1]["sigma_l2_rel"]
    assert raw[0]["sigma_l2_rel"] > 1.5 * raw[-1]["sigma_l2_rel"]
    # the renormalised grain mean is the applied stress (mean σ_yy 1, not 0.84)
    assert c["mean_discrete"][1] == pytest.approx(1.0, abs=0.03)
    assert c["kernel_mass_by_band"][0]["mean"] < 0.8 < c["kernel_mass_by_band"][-1]["mean"]


def test_baselines_are_treated_like_the_theory_and_skill_is_their_ratio(uniaxial_small):
    net, kernel, dom, sols = uniaxial_small
    far = uniform([0.3, 0.7, 0.1])
    c = compare_stress(sols[6], kernel, uniform([0.0, 1.0, 0.0]), dom, samples=30,
                       baselines={"same": uniform([0.0, 1.0, 0.0]), "far": far})
    same, off = c["baselines"]["same"], c["baselines"]["far"]
    # a baseline equal to the theory has the theory's errors and zero skill everywhere
    assert same["sigma_l2_rel"] == pytest.approx(c["sigma_l2_rel"], rel=1e-12)
    assert same["skill"]["sigma_l2_rel"] == pytest.approx(0.0, abs=1e-12)
    assert all(abs(b["sigma_l2_rel"]) < 1e-12 for b in same["skill"]["by_distance_from_boundary"])
    # a wrong baseline loses: positive skill, overall, per component and in every band
    s = off["skill"]
    assert s["sigma_l2_rel"] > 0.3 and s["xx"] > 0 and s["xy"] > 0
    assert all(b["sigma_l2_rel"] > 0 for b in s["by_distance_from_boundary"])
    again = skill(c, off)
    assert again["yy"] == pytest.approx(1 - c["yy"] / off["yy"])


def test_window_study_reports_the_grain_networks_saint_venant_spread(uniaxial_small):
    net, kernel, dom, sols = uniaxial_small
    st = window_study(sols, kernel, uniform([0.0, 1.0, 0.0]), dom, samples=30)
    assert st["windows"] == [3, 6, 12]
    first = st["by_window"][0]["by_distance_from_boundary"]
    assert all(b["change_from_smallest_window"] == 0.0 for b in first)
    spread = [b["rms_spread"] for b in st["spread_by_distance_from_boundary"]]
    print("window study: error per window",
          [round(r["sigma_l2_rel"], 3) for r in st["by_window"]], "spread by band",
          [round(v, 3) for v in spread], "interior/edge", st["interior_over_edge_spread"])
    # the windows carry the same resultants, so the grain mean stress does not move ...
    means = [fm.love_weber_stress(s)[1, 1] for s in sols.values()]
    assert np.ptp(means) < 0.03
    # ... but the stress field does, and the interior moves too (no Saint-Venant decay in
    # this isostatic network: measured interior/edge spread ≈ 1)
    assert min(spread) > 0.02
    assert st["interior_over_edge_spread"] > 0.3


def test_mohr_coulomb_on_uniform_stresses():
    pts = np.zeros((4, 2))
    # biaxial 0.5 / 1 with μ = 0.5: (σ1-σ2)/(σ1+σ2) = 1/3 < sin φ = 0.447: holds, mobilised 0.745
    ok = mohr_coulomb_check(pts, np.tile([0.5, 1.0, 0.0], (4, 1)), 0.5)
    assert ok["area_fraction"] == 0.0
    assert ok["max_mobilised"] == pytest.approx((1 / 3) / (0.5 / np.sqrt(1.25)), rel=1e-12)
    # uniaxial σyy = 1 (free sides) fails for any friction: mobilised 1/sin φ
    bad = mohr_coulomb_check(pts, np.tile([0.0, 1.0, 0.0], (4, 1)), 1.0)
    assert bad["area_fraction"] == 1.0 and bad["max_mobilised"] == pytest.approx(np.sqrt(2))
    # a rotated frame changes nothing (principal stresses)
    th = 0.3
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    S = R @ np.diag([0.5, 1.0]) @ R.T
    rot = mohr_coulomb_check(pts, np.tile([S[0, 0], S[1, 1], S[0, 1]], (4, 1)), 0.5)
    assert rot["max_mobilised"] == pytest.approx(ok["max_mobilised"], rel=1e-12)


def test_loop_fabric_summary_reports_the_kernel_effective_area():
    p = make_synthetic(size=[30.0, 30.0], seed=1)
    net = build_network(p)
    w, M = resolve_width(net, 200.0, None, "lucy")
    f = loop_field(net, make_kernel("lucy", w), M)
    s = f.summary(np.array([[15.0, 15.0], [14.0, 16.0]]))
    assert s["kernel_effective_area"] == pytest.approx(1176 * np.pi / 275 * w * w)
    assert net.number_density() * s["kernel_effective_area"] == pytest.approx(200.0)
