"""Loop and contact fabric estimators (docs/theory.md §3): exact covariance, analytic derivatives,
fluctuations shrinking with M, anisotropy matching the generator, ξ², orientation, errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from stressgeo_plugins.fabric.contact import ContactEstimator, ContactParams
from stressgeo_plugins.fabric.loop import (
    GrainFabricParams,
    LoopEstimator,
    axis_angle_between,
    loop_field,
    resolve_width,
)
from stressgeo_plugins.sources.synthetic import make_synthetic, stretch_matrix

from workbench import run_case
from workbench.errors import FabricError
from workbench.grains.coarse_grain import GaussianKernel, SmoothField, make_kernel
from workbench.grains.network import build_network
from workbench.grains.packing import Packing
from workbench.plugin.registry import default_registry


class Ctx:
    """The part of workbench.Context an estimator uses."""

    def __init__(self, packing):
        self.packing = packing


def grid(box, margin, n=25):
    xs = np.linspace(box[0] + margin, box[2] - margin, n)
    ys = np.linspace(box[1] + margin, box[3] - margin, n)
    X, Y = np.meshgrid(xs, ys)
    return np.stack([X.ravel(), Y.ravel()], 1)


def loops_by_contacts(net):
    """Loop index by the sorted tuple of its contacts (independent of loop order)."""
    out = {}
    for k in range(net.N_L):
        out[tuple(sorted(net.loop_contacts[net.loop_ptr[k]:net.loop_ptr[k + 1]]))] = k
    return out


@pytest.fixture(scope="module")
def iso():
    return make_synthetic(size=3000, seed=3)


def mapped(p: Packing, A: np.ndarray, shift=(0.0, 0.0)) -> Packing:
    return Packing(centers=p.centers @ A.T + shift, contacts=p.contacts,
                   contact_points=p.contact_points @ A.T + shift)


@pytest.mark.parametrize("A", [stretch_matrix(2.5, 20.0),
                               np.array([[1.3, 0.4], [-0.2, 0.9]]),
                               np.array([[np.cos(1.0), -np.sin(1.0)],
                                         [np.sin(1.0), np.cos(1.0)]])])
def test_loop_fabric_is_exactly_covariant(iso, A):
    # docs/theory.md §3: t^c_ℓ → A t^c_ℓ, so F^ℓ → A F^ℓ A^T loop by loop, to round-off
    a = build_network(Packing(centers=iso.centers, contacts=iso.contacts,
                              contact_points=iso.contact_points))
    b = build_network(mapped(iso, A, shift=(3.0, -7.0)))
    assert (a.N_L, a.N_C) == (b.N_L, b.N_C)
    ka, kb = loops_by_contacts(a), loops_by_contacts(b)
    assert ka.keys() == kb.keys()
    ia = np.array([ka[k] for k in ka])
    ib = np.array([kb[k] for k in ka])
    Fa, Fb = a.loop_fabric[ia], b.loop_fabric[ib]
    expect = np.einsum("ij,njk,lk->nil", A, Fa, A)
    scale = np.abs(expect).max()
    np.testing.assert_allclose(Fb, expect, rtol=0, atol=1e-12 * scale)


def test_coarse_grained_fabric_rotates_with_the_packing(iso):
    th = 0.7
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    a = build_network(Packing(centers=iso.centers, contacts=iso.contacts,
                              contact_points=iso.contact_points))
    b = build_network(mapped(iso, R))
    k = make_kernel("gaussian", 4.0)
    fa, fb = loop_field(a, k, 40.0), loop_field(b, k, 40.0)
    pts = grid(iso.box, 12, 8)
    sa, sb = fa.evaluate(pts), fb.evaluate(pts @ R.T)
    np.testing.assert_allclose(sb.F, np.einsum("ij,njk,lk->nil", R, sa.F, R), atol=1e-12)
    np.testing.assert_allclose(sb.div, sa.div @ R.T, atol=1e-12)
    np.testing.assert_allclose(sb.lap, np.einsum("ij,njk,lk->nil", R, sa.lap, R), atol=1e-12)
    np.testing.assert_allclose(fb.normal_fabric(pts @ R.T),
                               np.einsum("ij,njk,lk->nil", R, fa.normal_fabric(pts), R),
                               atol=1e-12)


@pytest.mark.parametrize("kernel", ["lucy", "gaussian"])
def test_divergence_and_laplacian_are_the_derivatives_of_F(iso, kernel):
    net = build_network(iso)
    k = make_kernel(kernel, 3.0) if kernel == "lucy" else GaussianKernel(3.0, cutoff=9.0)
    f = loop_field(net, k, 40.0)
    p = grid(iso.box, 15, 4)
    s = f.evaluate(p)
    h = 1e-4
    dx = (f.evaluate(p + [h, 0]).F - f.evaluate(p - [h, 0]).F) / (2 * h)
    dy = (f.evaluate(p + [0, h]).F - f.evaluate(p - [0, h]).F) / (2 * h)
    div = np.stack([dx[:, 0, 0] + dy[:, 0, 1], dx[:, 0, 1] + dy[:, 1, 1]], 1)
    np.testing.assert_allclose(s.div, div, atol=1e-6 * np.abs(s.div).max() + 1e-9)
    h = 1e-3
    lap = (f.evaluate(p + [h, 0]).F + f.evaluate(p - [h, 0]).F + f.evaluate(p + [0, h]).F
           + f.evaluate(p - [0, h]).F - 4 * s.F) / h ** 2
    np.testing.assert_allclose(s.lap, lap, atol=1e-4 * np.abs(s.lap).max())


def test_kernels_are_normalised_with_width_as_standard_deviation():
    g = np.linspace(-12, 12, 1201)
    X, Y = np.meshgrid(g, g)
    d = np.stack([X.ravel(), Y.ravel()], 1)
    area = (g[1] - g[0]) ** 2
    for name in ("gaussian", "lucy"):
        W, _, L = make_kernel(name, 1.5).terms(d)
        assert W.sum() * area == pytest.approx(1.0, abs=1e-5)
        assert (W * d[:, 0] ** 2).sum() * area == pytest.approx(1.5 ** 2, rel=1e-4)
        assert L.sum() * area == pytest.approx(0.0, abs=1e-4)   # ∫ΔW = 0


def test_homogeneous_fluctuations_shrink_like_inverse_root_M():
    # periodic (no boundary), homogeneous: relative rms fluctuation of F over the box vs M
    Ms = np.array([67.0, 270.0, 1075.0])   # M = φ_n A_eff (Lucy: A_eff ≈ 13.4 w²)
    rel = np.zeros((2, 3))
    for s in range(2):
        net = build_network(make_synthetic(size=[110.0, 110.0], periodic=True, seed=s))
        g = np.linspace(0, 110, 40, endpoint=False)
        X, Y = np.meshgrid(g, g)
        pts = np.stack([X.ravel(), Y.ravel()], 1)
        for k, M in enumerate(Ms):
            w, _ = resolve_width(net, M, None)
            F = loop_field(net, make_kernel("lucy", w), M).evaluate(pts).F
            c = np.stack([F[:, 0, 0], F[:, 0, 1], F[:, 1, 1]], 1)
            rel[s, k] = np.sqrt(c.var(0).sum()) / np.trace(F.mean(0))
    r = rel.mean(0)
    slope = np.polyfit(np.log(Ms), np.log(r), 1)[0]
    print(f"relative fluctuation of F at M = {Ms.tolist()}: {np.round(r, 4).tolist()}; "
          f"log-log slope {slope:.3f} (M^-1/2: -0.5)")
    assert r[0] > r[1] > r[2]
    assert -0.75 < slope < -0.3


@pytest.mark.parametrize("stretch, angle", [(1.5, 30.0), (2.0, -50.0), (3.0, 90.0)])
def test_estimated_anisotropy_matches_the_generators_stretch(stretch, angle):
    # F = A F0 A^T with F0 ≈ isotropic: eigenvalue ratio ≈ stretch², major axis at `angle`
    p = make_synthetic(size=4000, seed=1, stretch=stretch, angle=angle)
    f = LoopEstimator().estimate(GrainFabricParams(M=500.0), Ctx(p))
    s = f.summary(grid(p.box, f.coarse_graining_scale))
    ratio = s["anisotropy"]["eigenvalue_ratio"]
    d = abs(s["anisotropy"]["major_axis_deg"] - angle) % 180
    assert ratio == pytest.approx(stretch ** 2, rel=0.05)
    assert min(d, 180 - d) < 2.0
    assert s["M"] == 500.0 and s["coarse_graining_scale"] == f.kernel.width
    assert s["network"]["euler_ok"] and 0 < s["xi_f"] < 3 * s["xi_f_detail"]["loop_spacing"]
    # G = <n n> has unit trace and the same principal axis
    G = f.normal_fabric(grid(p.box, f.coarse_graining_scale, 5))
    np.testing.assert_allclose(np.trace(G, axis1=1, axis2=2), 1.0, atol=1e-12)
    e = np.array([[np.cos(np.radians(angle))], [np.sin(np.radians(angle))]])
    assert axis_angle_between(G.mean(0), e @ e.T) < 3.0


def test_graded_packing_has_a_fabric_gradient():
    # a(x) = 1 + g (x - x_c) stretches along x: Fxx grows roughly like a(x)² across the box
    p = make_synthetic(size=[80.0, 40.0], gradient=0.008, seed=2)
    f = LoopEstimator().estimate(GrainFabricParams(M=250.0), Ctx(p))
    w = f.coarse_graining_scale
    y = np.full(9, 20.0)
    x = np.linspace(w + 2, 80 - w - 2, 9)
    F = f.evaluate(np.stack([x, y], 1)).F
    a = 1 + 0.008 * (x - 40.0)
    ratio = F[:, 0, 0] / F[:, 1, 1]
    slope = np.polyfit(a ** 2, ratio, 1)[0]
    assert ratio[-1] > 1.3 * ratio[0]
    assert 0.6 < slope < 1.4


def test_contact_estimator_trace_orientation_and_comparison():
    p = make_synthetic(size=3000, seed=4, stretch=2.0, angle=25.0)
    pts = grid(p.box, 10.0, 10)
    al = ContactEstimator().estimate(ContactParams(M=500.0), Ctx(p))
    ro = ContactEstimator().estimate(ContactParams(M=500.0, orientation="rotated"), Ctx(p))
    sa, sr = al.summary(pts), ro.summary(pts)
    net = al.network
    n = net.summary()
    phi = p.provenance["area_fraction"]
    xi2 = 1.0 / ((n["z_mean"] - 2.0) * phi * (1.0 - n["x0"]))
    assert sa["xi2_estimate"] == pytest.approx(xi2, rel=1e-12)
    d = np.hypot(*net.branch.T).mean()
    Fa, Fr = al.evaluate(pts).F, ro.evaluate(pts).F
    np.testing.assert_allclose(np.trace(Fa, axis1=1, axis2=2), xi2 * d * d, rtol=1e-12)
    np.testing.assert_allclose(Fr, np.trace(Fa, axis1=1, axis2=2)[:, None, None] * np.eye(2)
                               - Fa, atol=1e-12)
    # affine stretch: F(loop) and F(contact) aligned (docs/theory.md §3), rotated form 90° off
    assert sa["loop_comparison"]["axis_angle_deg"] < 3.0
    assert sr["loop_comparison"]["axis_angle_deg"] > 87.0
    assert sa["loop_comparison"]["trF_loop_over_xi2"] > 0
    assert "branch" in sa["xi2_length_unit"]


def test_contact_estimator_on_disks_uses_the_diameter_and_radii_phi():
    c = np.array([[i + 0.5 * (j % 2), j * np.sqrt(3) / 2] for j in range(20)
                  for i in range(20)], float)
    p = Packing(centers=c, radii=np.full(len(c), 0.5), box=(-0.5, -0.5, 20.0, 17.0))
    f = ContactEstimator().estimate(ContactParams(kernel_width=3.0), Ctx(p))
    s = f.summary(np.array([[10.0, 8.0]]))
    # φ over the area the network covers (loops + half-branch boundary strip): close to the
    # triangular lattice's π/(2√3) = 0.9069
    assert s["phi"] == pytest.approx(np.pi * 0.25 * 400 / f.network.region_area())
    assert s["phi"] == pytest.approx(np.pi / (2 * np.sqrt(3)), rel=0.02)
    assert s["length_unit_value"] == 1.0 and "mean grain diameter" in s["xi2_length_unit"]


def test_estimator_errors():
    p = make_synthetic(size=600)
    with pytest.raises(FabricError, match="either M"):
        LoopEstimator().estimate(GrainFabricParams(M=500.0, kernel_width=3.0), Ctx(p))
    f = LoopEstimator().estimate(GrainFabricParams(kernel_width=2.0), Ctx(p))
    with pytest.raises(FabricError, match="no data within"):
        f.evaluate(np.array([[500.0, 500.0]]))
    pp = make_synthetic(size=[30.0, 30.0], periodic=True)
    with pytest.raises(FabricError, match="too wide"):
        LoopEstimator().estimate(GrainFabricParams(kernel_width=5.0), Ctx(pp))
    with pytest.raises(FabricError, match="phi"):
        ContactEstimator().estimate(ContactParams(kernel_width=2.0), Ctx(Packing(
            centers=p.centers, contacts=p.contacts)))
    with pytest.raises(FabricError, match="unknown kernel"):
        make_kernel("box", 1.0)
    with pytest.raises(FabricError, match="differ in length"):
        SmoothField(np.zeros((3, 2)), np.zeros((2, 1)), np.ones(3), make_kernel("lucy", 1.0))


def test_estimators_are_registered_and_need_the_packing():
    reg = default_registry()
    for name in ("loop", "contact"):
        comp = reg.get("fabric", name)
        assert comp.needs_packing


def test_values_is_evaluate_without_derivatives(iso):
    f = LoopEstimator().estimate(GrainFabricParams(M=250.0), Ctx(iso))
    pts = grid(iso.box, f.coarse_graining_scale, 6)
    np.testing.assert_allclose(f.values(pts), f.evaluate(pts).F, rtol=1e-13, atol=0)


CASES_DIR = Path(__file__).resolve().parents[2] / "cases"


@pytest.mark.parametrize("name, verdict", [("isotropic", "elliptic"),
                                           ("anisotropic", "elliptic"),
                                           ("graded", "elliptic"),
                                           ("striped", "elliptic")])
def test_synthetic_cases_run_to_a_verdict(name, verdict):
    res = run_case(CASES_DIR / f"synthetic-{name}.toml", write=False)
    rep = res.report()
    assert rep["status"] == "ok", rep["error"]
    assert rep["verdict"] == verdict, rep["classification"]
    fab = rep["fabric"]
    assert {"mean", "xi_f", "M", "coarse_graining_scale", "network"} <= fab.keys()
    net = rep["network"]
    assert {"N", "N_RG", "x0", "N_C", "N_L", "z_mean", "euler_ok"} <= net.keys()
    assert net["euler_ok"]
    assert {"sqrtM_over_L", "xi_f_over_bound", "xi_f6_over_M"} <= rep["validity"].keys()
    # the domain is the packing box shrunk by the kernel width
    x0, y0, x1, y1 = rep["domain"]["bounds"]
    bx0, by0, bx1, by1 = res.packing.box
    w = fab["coarse_graining_scale"]
    assert (x0, y0, x1, y1) == pytest.approx((bx0 + w, by0 + w, bx1 - w, by1 - w), rel=1e-12)
    json.dumps(rep)


def test_area_and_contact_weighting():
    # identical square loops: both weightings give F = δ/8 exactly; on a disordered network
    # they differ only at the level of the loop-size/shape correlation
    n = 12
    c = np.array([[i + 0.5, j + 0.5] for i in range(n) for j in range(n)], float)
    sq = Packing(centers=c, radii=np.full(n * n, 0.5), box=(0, 0, n, n), periodic=(True, True))
    pts = np.array([[3.3, 4.1], [0.2, 11.9]])
    for wgt in ("contacts", "area"):
        f = LoopEstimator().estimate(GrainFabricParams(kernel_width=1.2, weighting=wgt), Ctx(sq))
        s = f.evaluate(pts)
        np.testing.assert_allclose(s.F, np.broadcast_to(np.eye(2) / 8, (2, 2, 2)), atol=1e-14)
        np.testing.assert_allclose(s.div, 0.0, atol=1e-13)
    p = make_synthetic(size=3000, seed=7, stretch=1.8, angle=10.0)
    g = grid(p.box, 12.0, 6)
    Fc = LoopEstimator().estimate(GrainFabricParams(), Ctx(p)).values(g).mean(0)
    Fa = LoopEstimator().estimate(GrainFabricParams(weighting="area"), Ctx(p)).values(g).mean(0)
    assert axis_angle_between(Fc, Fa) < 1.0
    assert np.trace(Fa) == pytest.approx(np.trace(Fc), rel=0.1)


def test_correlation_length_recovers_a_known_decay_length():
    # fluctuations = Σ_k a_k exp(-|x - y_k|²/2s²) over Poisson bumps y_k: C(r) = exp(-r²/4s²),
    # which falls to 1/e at r = 2s; uncorrelated noise decays within the first populated bin
    from scipy.spatial import cKDTree

    from workbench.grains.coarse_grain import correlation_length

    rng = np.random.default_rng(0)
    Lbox, s = 90.0, 1.5
    x = rng.random((8000, 2)) * Lbox
    y = rng.random((4000, 2)) * Lbox
    a = rng.standard_normal(len(y))
    m = cKDTree(x).sparse_distance_matrix(cKDTree(y), 6 * s, output_type="ndarray")
    f = np.bincount(m["i"], a[m["j"]] * np.exp(-m["v"] ** 2 / (2 * s * s)), len(x))
    inner = np.all((x > 6 * s) & (x < Lbox - 6 * s), axis=1)
    r = correlation_length(x[inner], f[inner, None], r_max=12.0, nbins=48, min_pairs=50)
    assert r["xi_f"] == pytest.approx(2 * s, rel=0.15)
    white = correlation_length(x, rng.standard_normal((len(x), 1)), r_max=12.0, nbins=48,
                               min_pairs=50)
    assert white["xi_f"] < 0.5
