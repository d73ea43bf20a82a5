"""The synthetic packing source: isostatic, planar, deterministic, with the fabric it promises
(docs/theory.md §2, §3)."""

from __future__ import annotations

import numpy as np
import pytest
from stressgeo_plugins.sources.synthetic import SyntheticParams, make_synthetic, stretch_matrix

from workbench.errors import PackingError
from workbench.grains.network import build_network, find_crossings
from workbench.plugin.registry import default_registry

CASES = {
    "isotropic": dict(size=3000),
    "periodic": dict(size=3000, periodic=True),
    "anisotropic": dict(size=3000, stretch=2.0, angle=30.0),
    "periodic-anisotropic": dict(size=[60.0, 50.0], periodic=True, stretch=1.5, angle=90.0),
    "graded": dict(size=[70.0, 40.0], gradient=0.01),
    "striped": dict(size=[70.0, 40.0], stripes_period=20.0, stripes_amplitude=0.3,
                    modulation_angle=90.0),
    "periodic-striped": dict(size=[60.0, 40.0], periodic=True, stripes_period=20.0,
                             stripes_amplitude=0.3),
}


@pytest.fixture(scope="module", params=list(CASES))
def made(request):
    p = make_synthetic(**CASES[request.param])
    return request.param, p, build_network(p, crossings="error")


def test_euler_formula_holds(made):
    name, p, net = made
    assert net.euler_ok, net.summary()["euler"]
    if any(p.periodic):
        assert net.N_C == net.N_L + net.N_RG and net.n_noncontractible == 0
    else:
        assert net.N_C == net.N_L + net.N_RG - 1 and net.n_components == 1


def test_isostatic_in_the_bulk_and_every_grain_force_bearing(made):
    name, p, net = made
    deg = np.bincount(p.contacts.ravel(), minlength=p.n_grains)
    if any(p.periodic):
        assert np.all(deg == 3) and net.z_mean == 3.0
    else:
        lo, hi = np.array(p.box[:2]), np.array(p.box[2:])
        inner = np.all((p.centers > lo + 5) & (p.centers < hi - 5), axis=1)
        assert inner.sum() > 500
        assert np.all(deg[inner] == 3)
    assert np.all(net.degree[net.active] >= 2)


def test_no_two_branch_vectors_cross(made):
    name, p, net = made
    i, j = p.contacts[:, 0], p.contacts[:, 1]
    c = p.centers
    b = c[j] - c[i]
    if any(p.periodic):     # minimum images, computed here independently of the core's
        lengths = np.array([p.box[2] - p.box[0], p.box[3] - p.box[1]])
        b = b - lengths * np.round(b / lengths)
    assert find_crossings(c[i], b, i, j, p.periodic_box).shape == (0, 2)
    assert net.summary()["crossings"] == {"found": 0, "dropped": 0, "left_out_of_loops": 0,
                                          "examples": []}


def test_loops_are_the_cells_and_grains_do_not_overlap(made):
    name, p, net = made
    # mean loop size 6 (Euler with z = 3), every loop has ≥ 3 contacts
    z = net.loop_z
    assert z.min() >= 3 and abs(z.mean() - 6.0) < 0.15
    # contact points are edge midpoints
    np.testing.assert_allclose(net.contact_points,
                               np.mod(p.centers[net.pairs[:, 0]] + 0.5 * net.branch
                                      - np.array(p.box[:2]),
                                      np.array([p.box[2], p.box[3]]))
                               if any(p.periodic)
                               else p.centers[net.pairs[:, 0]] + 0.5 * net.branch, atol=1e-9)
    assert 0.2 < p.provenance["area_fraction"] < 0.3


def test_deterministic_for_a_seed():
    a = make_synthetic(size=800, seed=5)
    b = make_synthetic(size=800, seed=5)
    c = make_synthetic(size=800, seed=6)
    np.testing.assert_array_equal(a.centers, b.centers)
    np.testing.assert_array_equal(a.contacts, b.contacts)
    assert a.centers.shape != c.centers.shape or not np.allclose(a.centers, c.centers)


def test_default_length_unit_is_about_one_branch():
    p = make_synthetic(size=3000)
    assert 0.9 < p.provenance["mean_branch_length"] < 1.1


def test_stretch_matrix_is_area_preserving_with_the_right_axes():
    A = stretch_matrix(2.0, 30.0)
    assert np.linalg.det(A) == pytest.approx(1.0)
    w, v = np.linalg.eigh(A @ A.T)
    assert w[1] / w[0] == pytest.approx(4.0)
    assert np.degrees(np.arctan2(v[1, 1], v[0, 1])) % 180 == pytest.approx(30.0)


@pytest.mark.parametrize("kw, msg", [
    (dict(size=[60.0, 40.0], periodic=True, gradient=0.01), "gradient is not periodic"),
    (dict(size=[60.0, 40.0], periodic=True, stretch=2.0, angle=30.0), "along x or y"),
    (dict(size=[60.0, 40.0], periodic=True, stripes_period=25.0, stripes_amplitude=0.2),
     "whole number of periods"),
    (dict(size=[60.0, 40.0], gradient=0.1), "positive"),
    (dict(size=[60.0, 40.0], stripes_period=10.0, stripes_amplitude=1.5), "amplitude"),
    (dict(size=[5.0, 40.0]), "too small"),
    (dict(size=10), "too few"),
    (dict(stretch=-1.0), "stretch"),
])
def test_bad_parameters_are_rejected(kw, msg):
    with pytest.raises(PackingError, match=msg):
        make_synthetic(**kw)


def test_registered_as_packing_source():
    comp = default_registry().get("packing", "synthetic")
    p = comp().load(SyntheticParams(size=400), None)
    assert p.n_grains > 300 and p.provenance["source"] == "synthetic"
