"""Coarse-grained discrete stress (paper eq. sigma): divergence-free away from the loads,
integrates to the Love–Weber sum, bulk statistics under uniform boundary stress."""

from __future__ import annotations

import numpy as np
import pytest
from stressgeo_plugins.sources.synthetic import make_synthetic

from workbench.geometry.domain import rectangle
from workbench.grains.cg_stress import CGStress, cg_stress
from workbench.grains.coarse_grain import make_kernel
from workbench.grains.forces import love_weber_stress, solve_forces
from workbench.grains.network import build_network

DOMAIN = rectangle([8.0, 8.0, 52.0, 52.0])


def _solve(periodic: bool):
    net = build_network(make_synthetic(size=[60.0, 60.0], periodic=periodic, seed=3))
    return solve_forces(net, domain=DOMAIN, stress=[1.0, 1.0, 0.0])


@pytest.fixture(scope="module", params=[False, True], ids=["bounded", "periodic"])
def sol(request):
    return _solve(request.param)


@pytest.fixture(scope="module")
def bounded_sol():
    return _solve(False)


@pytest.mark.parametrize("kernel", ["gaussian", "lucy"])
def test_divergence_free_away_from_the_boundary(sol, kernel):
    cg = CGStress(sol, make_kernel(kernel, 2.0))
    rng = np.random.default_rng(0)
    Q = rng.uniform(20.0, 40.0, (20, 2))
    h = 1e-3 * 2.0
    ex, ey = np.array([h, 0.0]), np.array([0.0, h])
    dx = (cg.evaluate(Q + ex) - cg.evaluate(Q - ex)) / (2 * h)
    dy = (cg.evaluate(Q + ey) - cg.evaluate(Q - ey)) / (2 * h)
    div = dx[:, 0, :] + dy[:, 1, :]          # ∂_a σ_ab (first index: lever arm)
    scale = np.abs(dx[:, 0, :]).max() + np.abs(dy[:, 1, :]).max()
    print(kernel, "max |div σ|", np.abs(div).max(), "gradient scale", scale)
    assert np.abs(div).max() < 1e-4 * scale


def test_integral_is_the_love_weber_sum(bounded_sol):
    """∫ σ_cg d²r = A σ_LW (Lucy: compact support, a fine grid covers it all; on a bounded
    packing, since a grid beyond a periodic box would count images twice)."""
    sol = bounded_sol
    cg = CGStress(sol, make_kernel("lucy", 1.5))
    x = np.linspace(0.0, 60.0, 241)
    X, Y = np.meshgrid(x, x)
    S = cg.evaluate(np.stack([X.ravel(), Y.ravel()], 1))
    integral = S.sum(0) * (x[1] - x[0]) ** 2 / sol.area
    lw = love_weber_stress(sol)
    assert np.allclose(integral, lw, atol=2e-4 * np.abs(lw).max())


def _bulk_statistics(sol, center, half, w=1.5):
    """Mean, standard deviation and standard error of σ_cg [xx, yy, xy] on points one Lucy
    support apart (nearly independent) in the inner half of a square domain."""
    K = make_kernel("lucy", w)
    g = 0.5 * half
    x = np.arange(center - half + g, center + half - g + 1e-9, K.support)
    X, Y = np.meshgrid(x, x)
    v = cg_stress(sol, K, np.stack([X.ravel(), Y.ravel()], 1))
    return v.mean(0), v.std(0, ddof=1), v.std(0, ddof=1) / np.sqrt(len(v)), len(v)


def test_uniform_pressure_gives_the_applied_stress_in_the_bulk():
    """Statistically homogeneous isostatic packing (periodic synthetic, 16 000 grains), a
    120 × 120 square cut out of it under uniform pressure P = 1: the bulk coarse-grained stress
    is P δ within its measured fluctuations. (On smaller squares a boundary layer of ~5 grains
    biases the bulk high: +7 % at side 60, +13 % at side 30; it decays with the side.)"""
    net = build_network(make_synthetic(size=[140.0, 140.0], periodic=True, seed=5))
    half = 60.0
    sol = solve_forces(net, domain=rectangle([70 - half] * 2 + [70 + half] * 2),
                       stress=[1.0, 1.0, 0.0])
    mean, std, se, n = _bulk_statistics(sol, 70.0, half)
    print(f"bulk σ_cg [xx, yy, xy] over {n} points: mean {mean}, fluctuation (std) {std}, "
          f"standard error {se}")
    assert n >= 100 and np.all(std > 0.02)            # the fluctuations are real and measured
    assert np.all(np.abs(mean - [1.0, 1.0, 0.0]) < 3.0 * se)
