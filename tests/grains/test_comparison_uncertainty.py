"""Block-bootstrap intervals of the grains-versus-continuum comparison (docs/comparison.md).

Coverage is measured on synthetic fields whose error is known: a kernel-smoothed white
noise (the statistics of a coarse-grained grain stress: a kernel average of independent
contributions) added to a reference field; the true relative L2 error follows from the
smoothing filter's own weights. The correlation and slope are checked on a field built with
a known slope, and the intervals on repeated calls for determinism.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from workbench.grains.uncertainty import Bootstrap, block_labels, interval, resolved

FROB = np.array([1.0, 1.0, np.sqrt(2.0)])


def _noise_setup(L: float, cells: int, samples: int):
    """Sample points on a samples² grid of an L × L periodic square (kernel width 1), their
    cells on a cells² grid, and the exact variance of the smoothed unit white noise."""
    h = L / cells
    xs = (np.arange(samples) + 0.5) * L / samples
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    pts = np.stack([X.ravel(), Y.ravel()], 1)
    idx = np.floor(pts / h).astype(int)
    delta = np.zeros((cells, cells))
    delta[0, 0] = 1.0
    var = float((gaussian_filter(delta, 1.0 / h, mode="wrap") ** 2).sum())
    return pts, idx, var, h


def _coverage(L, cells, samples, block_widths, trials, seed):
    pts, idx, var, h = _noise_setup(L, cells, samples)
    ref = np.tile([1.0, 0.5, 0.2], (len(pts), 1))
    true = np.sqrt(var * (FROB ** 2).sum() / ((ref[0] * FROB) ** 2).sum())
    rng = np.random.default_rng(seed)
    hits = 0
    for t in range(trials):
        noise = np.stack([gaussian_filter(rng.standard_normal((cells, cells)), 1.0 / h,
                                          mode="wrap")[idx[:, 0], idx[:, 1]]
                          for _ in range(3)], 1)
        boot = Bootstrap.on(pts, 1.0, block_widths, 400, seed=t)
        lo, hi = boot.ci(boot.errors(ref + noise, ref)[:, 0])
        hits += lo <= true <= hi
    return hits / trials


@pytest.mark.parametrize("L, block_widths", [(40.0, 4.0), (24.0, 3.0)])
def test_bootstrap_interval_covers_a_known_error_at_its_level(L, block_widths):
    """The 95 % interval of the relative L2 error covers the true error in 95 % of the
    realisations, within a binomial tolerance (three standard deviations of 200 trials)."""
    trials = 200
    cov = _coverage(L, int(4 * L), 40, block_widths, trials, seed=7)
    tol = 3 * np.sqrt(0.95 * 0.05 / trials)
    print(f"coverage of the 95 % interval, L = {L} w, blocks of {block_widths} w: {cov:.3f}")
    assert abs(cov - 0.95) < tol


def test_correlation_and_slope_recover_a_constructed_relation():
    """residual = 2.4 · correction + independent noise (half the correction's size): the
    slope's and the correlation's intervals (true 2.4 and 2.4/√(2.4² + 0.5²)) cover them in
    at least 26 of 30 realisations (fewer: P ≈ 0.02 at 95 % coverage), and the fits are
    exact on a noiseless relation."""
    L, cells = 40.0, 160
    pts, idx, var, h = _noise_setup(L, cells, 40)
    rng = np.random.default_rng(3)

    def field():
        return np.stack([gaussian_filter(rng.standard_normal((cells, cells)), 1.0 / h,
                                         mode="wrap")[idx[:, 0], idx[:, 1]]
                         for _ in range(3)], 1)

    r_true = 2.4 / np.sqrt(2.4 ** 2 + 0.5 ** 2)
    hit_b = hit_r = 0
    for t in range(30):
        x = field() + np.array([0.3, -0.2, 0.1])      # an offset per component: centred away
        y = 2.4 * x + 0.5 * field()
        boot = Bootstrap.on(pts, 1.0, 4.0, 400, seed=t)
        r, b = boot.regression(x, y)
        (lo, hi), (rlo, rhi) = boot.ci(b), boot.ci(r)
        assert hi - lo < 0.3
        hit_b += lo <= 2.4 <= hi
        hit_r += rlo <= r_true <= rhi
    print(f"slope covered {hit_b}/30, correlation covered {hit_r}/30")
    assert hit_b >= 26 and hit_r >= 26
    r0, b0 = boot.regression(x, -0.7 * x)
    np.testing.assert_allclose(b0, -0.7, rtol=1e-12)
    np.testing.assert_allclose(r0, -1.0, rtol=1e-12)


def test_bootstrap_is_seeded_and_vectorised_over_replicates():
    pts = np.random.default_rng(0).random((500, 2)) * 10
    a = Bootstrap.on(pts, 1.0, 2.0, 300, seed=4)
    b = Bootstrap.on(pts, 1.0, 2.0, 300, seed=4)
    v = np.random.default_rng(1).random((500, 3))
    np.testing.assert_array_equal(a.errors(v, v + 1), b.errors(v, v + 1))
    # every replicate draws as many blocks as there are
    assert (a.counts.sum(1) == a.blocks).all()
    # row 0 is the plain sum; a replicate's sum equals its block weights applied pointwise
    s = a.sums(v)
    np.testing.assert_allclose(s[0], v.sum(0))
    w = a.counts[5][a.labels]
    np.testing.assert_allclose(s[6], (w[:, None] * v).sum(0))
    lab = block_labels(pts, 2.0)
    assert lab.max() + 1 == len(np.unique(lab)) == a.blocks


def test_verdict_only_where_the_interval_excludes_zero():
    assert resolved([0.01, 0.2]) == "beats"
    assert resolved([-0.3, -0.02]) == "loses"
    assert resolved([-0.1, 0.1]) == "not resolved"
    assert resolved(None) == "not resolved"
    assert interval(np.array([np.nan, 1.0])) is None


def test_annotate_puts_intervals_beside_every_error_and_skill():
    """A theory closer to the grains than a baseline by far more than the noise is 'beats',
    the reverse 'loses'; every band and component has its interval, around its own value."""
    from workbench.grains.uncertainty import annotate

    pts, idx, var, h = _noise_setup(30.0, 120, 40)
    rng = np.random.default_rng(9)

    def field(scale):
        return scale * np.stack([gaussian_filter(rng.standard_normal((120, 120)), 1.0 / h,
                                                 mode="wrap")[idx[:, 0], idx[:, 1]]
                                 for _ in range(3)], 1)

    grains = np.tile([1.0, 0.5, 0.0], (len(pts), 1)) + field(1.0)
    theory, far, near = grains + field(0.5), grains + field(2.0), grains + field(0.1)
    alike = grains + field(0.5)                # as far off as the theory: not resolved
    inner = np.hypot(*(pts - 15.0).T) < 8
    bands = [({"from_widths": 0.0, "to_widths": 4.0}, ~inner),
             ({"from_widths": 4.0, "to_widths": None}, inner)]

    def errs(pred):
        d = ((pred - grains) * FROB) ** 2
        n = ((grains * FROB) ** 2).sum()
        e = {"sigma_l2_rel": float(np.sqrt(d.sum() / n)), "xx": 0.0, "yy": 0.0, "xy": 0.0}
        return {**e, "by_distance_from_boundary": [
            {**b, "sigma_l2_rel": float(np.sqrt(d[m].sum() / ((grains[m] * FROB) ** 2).sum())),
             "xx": 0.0, "yy": 0.0, "xy": 0.0} for b, m in bands]}

    def skill(t, b):
        return {"sigma_l2_rel": 1 - t["sigma_l2_rel"] / b["sigma_l2_rel"],
                "by_distance_from_boundary": [
                    {"sigma_l2_rel": 1 - x["sigma_l2_rel"] / y["sigma_l2_rel"]}
                    for x, y in zip(t["by_distance_from_boundary"],
                                    b["by_distance_from_boundary"], strict=True)]}

    out = errs(theory)
    out["baselines"] = {"far": {**errs(far), "skill": skill(errs(theory), errs(far))},
                        "mean_fabric": {**errs(near), "skill": skill(errs(theory),
                                                                     errs(near))},
                        "alike": {**errs(alike), "skill": skill(errs(theory), errs(alike))}}
    annotate(out, pts, 1.0, grains, theory, {"far": far, "mean_fabric": near,
                                             "alike": alike}, bands)
    same = out["baselines"]["alike"]["skill"]
    lo, hi = same["ci95"]["sigma_l2_rel"]
    assert same["resolved"] == "not resolved" and lo < 0 < hi
    assert f"[{lo:.3f}, {hi:.3f}] contains zero" in same["why"]
    assert "why" not in out["baselines"]["far"]["skill"]
    assert out["baselines"]["far"]["skill"]["resolved"] == "beats"
    assert out["baselines"]["mean_fabric"]["skill"]["resolved"] == "loses"
    lo, hi = out["ci95"]["sigma_l2_rel"]
    assert lo < out["sigma_l2_rel"] < hi
    for row in out["baselines"]["far"]["skill"]["by_distance_from_boundary"]:
        lo, hi = row["ci95"]["sigma_l2_rel"]
        assert lo < row["sigma_l2_rel"] < hi and row["resolved"] == "beats"
    assert out["uncertainty"]["blocks"] >= 16
    assert set(out["fabric_correction"]) >= {"correlation", "correlation_ci95", "slope",
                                             "slope_ci95", "by_distance_from_boundary"}


@pytest.mark.slow
@pytest.mark.parametrize("L", [10.0, 16.0])
def test_small_domain_coverage_is_as_documented(L):
    """On domains a few kernel widths across (16-64 blocks of 2 w) the interval is somewhat
    too narrow: docs/comparison.md states 0.87-0.89; checked within the binomial tolerance
    of 200 trials, and below the nominal level."""
    cov = _coverage(L, int(8 * L), 40, 2.0, 200, seed=11)
    print(f"coverage of the 95 % interval, L = {L} w, blocks of 2 w: {cov:.3f}")
    tol = 3 * np.sqrt(0.88 * 0.12 / 200)
    assert 0.87 - tol <= cov <= 0.89 + tol
