"""Packings inside the theory's premises (docs/theory.md §9) and the theory's skill on them.

The dense source's numbers are checked from the raw packing (contact list and forces), not
from its own provenance; the skill of the loop-fabric theory against isotropic elasticity is
measured over several seeds with its spread (slow), with a two-seed version in the fast suite.
"""

from __future__ import annotations

import numpy as np
import pytest
from stressgeo_plugins.fabric.loop import resolve_width
from stressgeo_plugins.sources.dense import make_dense

from tests.conftest import read_case
from workbench import load_case, run_case
from workbench.geometry.domain import rectangle
from workbench.grains import forces as fm
from workbench.grains.coarse_grain import make_kernel
from workbench.grains.comparison import compare_stress
from workbench.grains.network import build_network


def _raw_numbers(p):
    """Area fraction, z of the force-bearing grains, tensile, beyond-Coulomb and sliding (on
    the cone's edge) fractions and the worst Newton residual per grain, from the raw arrays."""
    ij, f, n, r, c = p.contacts, p.forces, p.normals, p.radii, p.centers
    wall = ij[:, 1] < 0
    N = len(c)
    fn = -np.einsum("kd,kd->k", f, n)                  # compression positive
    ft = n[:, 0] * f[:, 1] - n[:, 1] * f[:, 0]
    deg = np.bincount(ij[:, 0], minlength=N) + np.bincount(ij[~wall, 1], minlength=N)
    used = deg > 0
    net = np.zeros((N, 2))
    tq = np.zeros(N)
    arm_i = p.contact_points - c[ij[:, 0]]
    for d in range(2):
        net[:, d] += np.bincount(ij[:, 0], f[:, d], N)
        net[:, d] -= np.bincount(ij[~wall, 1], f[~wall, d], N)
    tq += np.bincount(ij[:, 0], arm_i[:, 0] * f[:, 1] - arm_i[:, 1] * f[:, 0], N)
    arm_j = p.contact_points[~wall] - c[ij[~wall, 1]]
    tq -= np.bincount(ij[~wall, 1], arm_j[:, 0] * f[~wall, 1] - arm_j[:, 1] * f[~wall, 0], N)
    scale = np.abs(fn).max()
    Lx, Ly = p.box[2] - p.box[0], p.box[3] - p.box[1]
    return {"phi": float(np.pi * (r ** 2).sum() / (Lx * Ly)),
            "z": float(deg[used].sum() / used.sum()),
            "tensile": float(np.mean(fn < -1e-12 * scale)),
            "beyond": float(np.mean(np.abs(ft) > p.mu * fn + 1e-9 * scale)),
            "sliding": float(np.mean(np.abs(ft) > p.mu * fn - 1e-9 * scale)),
            "residual": float(max(np.abs(net[used]).max(), np.abs(tq[used]).max()) / scale)}


def test_dense_packing_is_inside_the_premises():
    p = make_dense(size=[16.0, 16.0], seed=2, stress=[0.5, 1.0, 0.0], mu=1.0)
    raw = _raw_numbers(p)
    print("dense 16 × 16:", {k: round(v, 4) for k, v in raw.items()},
          "mobilised", p.provenance["fully_mobilised_contacts"])
    assert 0.82 < raw["phi"] < 0.87
    assert raw["tensile"] == 0.0 and raw["beyond"] == 0.0
    assert raw["residual"] < 1e-8
    # each wall carries the resultant of the applied stress over its whole side (forces on
    # the grains: σ·n_in times the side's length; the balancing correction of the discretised
    # loads moves them by at most 1e-3 of the total, 48)
    sxx, syy, sxy = 0.5, 1.0, 0.0
    want = {0: (sxy * 16, syy * 16), 1: (-sxy * 16, -syy * 16), 2: (sxx * 16, sxy * 16),
            3: (-sxx * 16, -sxy * 16)}
    for k, f in want.items():
        got = p.forces[p.contacts[:, 1] == -1 - k].sum(0)
        np.testing.assert_allclose(got, f, atol=1e-3 * 48)
    # and their first moments too, so the box holds the applied stress: σ = -(1/A) Σ r ⊗ f
    # over the wall contacts (force balance of every grain moves the sum to the walls)
    wall = p.contacts[:, 1] < 0
    S = -np.einsum("ka,kb->ab", p.contact_points[wall], p.forces[wall]) / 16 ** 2
    np.testing.assert_allclose(S, [[sxx, sxy], [sxy, syy]], atol=5e-3)
    # thinned towards the fewest force-bearing contacts: near the isostatic z = 3 of rigid
    # frictional disks, far below the frictionless jamming value 4 of the geometric network
    assert 3.0 <= raw["z"] < 3.3 < p.provenance["z_geometric"]
    assert raw["z"] == pytest.approx(p.provenance["z_force_bearing"], rel=1e-12)
    # the first vertex (no thinning) has z ≤ 3 + (sliding contacts)/N, about 3.7 at μ = 1:
    # the thinning is what brings z down (same geometry, same load, still admissible)
    v = make_dense(size=[16.0, 16.0], seed=2, stress=[0.5, 1.0, 0.0], mu=1.0, sparsify=0)
    first = _raw_numbers(v)
    assert first["tensile"] == 0.0 and first["beyond"] == 0.0 and first["residual"] < 1e-8
    assert first["z"] > raw["z"] + 0.3
    assert first["sliding"] > raw["sliding"]


def _dense_case(seed: int, size: float, M: float, patch=None) -> dict:
    case = read_case("discrete-dense.toml")
    case["packing"].update(seed=seed, size=[size, size])
    if patch:
        case["packing"]["patch"] = patch
    case["fabric"]["M"] = M
    case.pop("output")
    return case


def skill_over_seeds(seeds, size: float, M: float) -> dict:
    rows = []
    for s in seeds:
        res = run_case(load_case(_dense_case(s, size, M)), write=False)
        assert res.ok, res.error
        rep = res.report()
        c = rep["comparison"]
        rows.append({"seed": s, "theory": c["sigma_l2_rel"],
                     **{k: v["skill"]["sigma_l2_rel"] for k, v in c["baselines"].items()},
                     "holds": rep["validity"]["holds"],
                     "ratios": [rep["validity"][k] for k in
                                ("sqrtM_over_L", "xi_f_over_bound", "xi_f6_over_M")]})
    iso = np.array([r["isotropic"] for r in rows])
    out = {"rows": rows, "isotropic_mean": float(iso.mean()),
           "isotropic_std": float(iso.std(ddof=1)),
           "isotropic_sem": float(iso.std(ddof=1) / np.sqrt(len(iso)))}
    print(f"skill vs isotropic elasticity over seeds {list(seeds)} ({size} × {size}, M = {M}): "
          f"{out['isotropic_mean']:.3f} ± {out['isotropic_sem']:.3f} (s.e.m.); rows {rows}")
    return out


def test_skill_against_isotropic_elasticity_two_seeds():
    out = skill_over_seeds([0, 1], 18.0, 150.0)
    for r in out["rows"]:
        assert -1.0 < r["isotropic"] < 1.0 and r["theory"] < 0.3
        assert {"uniform", "isotropic", "mean_fabric"} <= r.keys()
    assert np.isfinite(out["isotropic_std"])


@pytest.mark.slow
def test_skill_against_isotropic_elasticity_over_seeds():
    """discrete-dense at 32 × 32 with M = 300 (§7 ratios all below 1), five seeds: the
    theory's skill against isotropic elasticity with its standard error."""
    out = skill_over_seeds([0, 1, 2, 3, 4], 32.0, 300.0)
    assert all(r["holds"] for r in out["rows"])
    assert np.isfinite(out["isotropic_sem"]) and out["isotropic_sem"] > 0
    # the README's reading of it: no measurable gain over isotropic elasticity (the mean
    # skill is not two standard errors above zero)
    assert out["isotropic_mean"] < 2 * out["isotropic_sem"]


def test_fair_comparison_on_the_dense_packing_has_no_boundary_band_excess():
    """Dense packings (homogeneous) loaded uniformly through their walls, with the grains' own
    forces, against the applied stress (the continuum answer for any constant fabric).
    Treated alike, the band next to the walls is no worse than the interior (within 20 %);
    untreated, the truncation alone makes it much worse; the renormalised grain mean is the
    applied stress. Pooled over four packings: one packing's band/interior ratio scatters
    (0.64-1.23 over seeds 0-5 on one machine, and a packing's LP forces differ between CPUs),
    the pooled ratio does not (0.97 there)."""
    applied = np.array([0.5, 1.0, 0.0])
    bands, raw = [], []
    for seed in range(4):
        p = make_dense(size=[24.0, 24.0], seed=seed, stress=list(applied), mu=1.0)
        net = build_network(p)
        w, _ = resolve_width(net, 100.0, None)
        sol = fm.forces_from_file(net, mu=p.mu)
        c = compare_stress(sol, make_kernel("gaussian", w),
                           lambda q: np.tile(applied, (len(q), 1)),
                           rectangle([0.0, 0.0, 24.0, 24.0]), samples=30)
        assert len(c["by_distance_from_boundary"]) >= 3
        assert c["by_distance_from_boundary"][0]["from_widths"] == 0.0
        bands.append([b["sigma_l2_rel"] for b in c["by_distance_from_boundary"]])
        raw.append([b["sigma_l2_rel"] for b in c["untreated"]["by_distance_from_boundary"]])
        np.testing.assert_allclose(c["mean_discrete"], applied, atol=0.02)
    n = min(map(len, bands))
    band = np.mean([b[:n] for b in bands], axis=0)
    untreated = np.mean([r[:n] for r in raw], axis=0)
    print("dense fair bands (mean of 4)", np.round(band, 3), "untreated", np.round(untreated, 3))
    assert band[0] <= 1.2 * band[-1]
    assert untreated[0] > 1.5 * untreated[-1]
