"""The concepts every part of the workbench shares, each implemented once: periodic minimum
images and neighbour search, sums along chains, the contact point of two disks, the load
balance check and its correction, σ ↔ ∇∇ψ, boundary Gauss rules."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.continuum.equilibrium import balancing_correction, check_equilibrium
from workbench.continuum.stress import (
    as_components,
    as_matrix,
    hessian_from_stress,
    stress_from_hessian,
)
from workbench.errors import LoadingError
from workbench.geometry.boundary import boundary_edges, composite_rule, curve_rule
from workbench.geometry.domain import disk, rectangle
from workbench.geometry.periodic import NeighbourSearch, PeriodicBox, minimum_image
from workbench.grains.chains import chain_sums
from workbench.grains.network import build_network
from workbench.grains.packing import Packing, contact_offset


@pytest.mark.parametrize("periodic", [(True, True), (True, False), (False, True)])
def test_neighbour_search_equals_brute_force_minimum_images(periodic):
    rng = np.random.default_rng(1)
    box = PeriodicBox.from_box((-2.0, 1.0, 8.0, 6.0), periodic)
    pts = np.column_stack([rng.uniform(-2, 8, 300), rng.uniform(1, 6, 300)])
    r = 0.9
    found = {tuple(p) for p in NeighbourSearch(pts, box, r).pairs(r)}
    # brute force, with the minimum image written out independently
    d = pts[None, :, :] - pts[:, None, :]
    L = np.array([10.0, 5.0])
    for k in range(2):
        if periodic[k]:
            d[..., k] -= L[k] * np.round(d[..., k] / L[k])
    close = np.hypot(d[..., 0], d[..., 1]) < r
    expected = {(i, j) for i, j in zip(*np.nonzero(np.triu(close, 1)), strict=True)}
    assert found == expected and len(found) > 50
    # queries from outside the box: same neighbours as their wrapped images
    q = pts[:20] + np.where(periodic, L, 0.0) * 3
    qi, pj = NeighbourSearch(pts, box, r).near(q, r)
    dq = minimum_image(pts[pj] - q[qi], box)
    assert np.all(np.hypot(*dq.T) < r) and len(qi) >= 20


def test_minimum_image_without_a_box_is_the_identity():
    d = np.array([[7.0, -9.0]])
    assert np.array_equal(minimum_image(d, None), d)
    assert PeriodicBox.from_box((0, 0, 1, 1), (False, False)) is None


def test_chain_sums_match_a_loop_over_each_chain():
    rng = np.random.default_rng(0)
    n = 200
    ptr = np.full(n, -1)
    perm = rng.permutation(n)
    for a, b in zip(perm[:-1], perm[1:], strict=True):   # a few long chains
        if rng.random() > 0.05:
            ptr[a] = b
    vals = rng.standard_normal((n, 2))
    expected = np.zeros_like(vals)
    for h in range(n):
        k = h
        while k >= 0:
            expected[h] += vals[k]
            k = ptr[k]
    np.testing.assert_allclose(chain_sums(vals, ptr), expected, atol=1e-12)


def test_contact_point_is_the_middle_of_the_overlap():
    b = np.array([[1.3, 0.0]])                   # centres 1.3 apart, radii 1.0 and 0.5
    off = contact_offset(b, np.array([1.0]), np.array([0.5]))
    # overlap from x = 0.8 (surface of the small disk) to x = 1.0 (surface of the large one)
    np.testing.assert_allclose(off, [[0.9, 0.0]])
    # the same point seen from the other grain
    back = contact_offset(-b, np.array([0.5]), np.array([1.0]))
    np.testing.assert_allclose(b + back, off)
    # the network and the packing's boundary loads use it (no second formula)
    p = Packing(centers=np.array([[0.0, 0.0], [1.3, 0.0]]), radii=np.array([1.0, 0.5]))
    net = build_network(p, min_contacts=1)
    np.testing.assert_allclose(net.contact_points, [[0.9, 0.0]])


def test_balancing_correction_cancels_force_and_moment_and_leaves_balanced_loads():
    rng = np.random.default_rng(2)
    r = rng.uniform(-1, 1, (40, 2))
    F = rng.standard_normal((40, 2))
    net_f = F.sum(0)
    net_m = float((r[:, 0] * F[:, 1] - r[:, 1] * F[:, 0]).sum())
    fix = balancing_correction(r, np.ones(40), net_f, net_m)
    G = F + fix.at(r)
    assert np.abs(G.sum(0)).max() < 1e-12
    assert abs((r[:, 0] * G[:, 1] - r[:, 1] * G[:, 0]).sum()) < 1e-12
    zero = balancing_correction(r, np.ones(40), np.zeros(2), 0.0)
    assert zero.size(r, np.ones(40)) == 0.0


def test_equilibrium_message_names_force_and_moment():
    with pytest.raises(LoadingError, match=r"net force \(Fx, Fy\) = \(0, 2\) and net moment "
                                           r"about the origin M = 3"):
        check_equilibrium(np.array([0.0, 2.0]), 3.0, scale=10.0, size=1.0)
    check_equilibrium(np.array([1e-12, 0.0]), 0.0, scale=10.0, size=1.0)


def test_stress_and_hessian_convention():
    # ψ = a x²/2 + b y²/2 + c x y: ∇∇ψ = [a, b, c] -> σ = [ψ_yy, ψ_xx, -ψ_xy] = [b, a, -c]
    h = np.array([2.0, 5.0, 0.5])
    np.testing.assert_array_equal(stress_from_hessian(h), [5.0, 2.0, -0.5])
    np.testing.assert_array_equal(hessian_from_stress(stress_from_hessian(h)), h)
    m = as_matrix(np.array([[1.0, 2.0, 3.0]]))
    np.testing.assert_array_equal(m, [[[1.0, 3.0], [3.0, 2.0]]])
    np.testing.assert_array_equal(as_components(m), [[1.0, 2.0, 3.0]])


def test_boundary_rules_integrate_exactly():
    x, w = composite_rule(np.array([0.0, 0.5]), np.array([0.5, 2.0]), 4)
    assert np.sum(w * x**7) == pytest.approx(2.0**8 / 8, rel=1e-13)
    pts, w = curve_rule(rectangle([0, 0, 2, 1]).pieces)
    assert w.sum() == pytest.approx(6.0, rel=1e-14)
    pts, w = curve_rule(disk([0, 0], 2.0).pieces)
    assert w.sum() == pytest.approx(4 * np.pi, rel=1e-12)


def test_boundary_edges_of_two_triangles():
    tri = np.array([[0, 1, 2], [0, 2, 3]])
    edges = {tuple(e) for e in boundary_edges(tri)}
    assert edges == {(0, 1), (1, 2), (2, 3), (3, 0)}
