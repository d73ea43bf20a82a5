"""Contact network and loops (docs/theory.md §2): known lattices, Euler's formula, rattlers,
crossings, periodic boxes, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from workbench.errors import PackingError
from workbench.geometry.periodic import PeriodicBox, minimum_image
from workbench.grains.network import build_network, find_crossings
from workbench.grains.packing import Packing, Wall


def triangular(nx: int, ny: int) -> np.ndarray:
    return np.array([[i + 0.5 * (j % 2), j * np.sqrt(3) / 2] for j in range(ny)
                     for i in range(nx)], float)


def test_triangular_lattice_counts_and_loop_fabric():
    # unit disks on a triangular lattice: every loop is an equilateral triangle whose contact
    # points are the side midpoints, at the inradius 1/(2√3) from the centre: F^ℓ = δ/24.
    nx, ny = 10, 8
    p = Packing(centers=triangular(nx, ny), radii=np.full(nx * ny, 0.5))
    net = build_network(p)
    n_c = (nx - 1) * ny + (ny - 1) * (2 * nx - 1)
    assert net.N_C == n_c
    assert net.N_L == 2 * (nx - 1) * (ny - 1)      # two triangles per lattice parallelogram
    assert net.N_L == n_c - nx * ny + 1
    assert net.euler_ok
    assert set(net.loop_z.tolist()) == {3}
    np.testing.assert_allclose(net.loop_fabric, np.broadcast_to(np.eye(2) / 24, (net.N_L, 2, 2)),
                               atol=1e-14)
    s = net.summary()
    assert s["loop_size_histogram"] == {"3": net.N_L}
    assert s["N_RG"] == nx * ny and s["x0"] == 0.0


def test_periodic_square_lattice_is_a_torus():
    # n×n square lattice on a torus: N_C = 2N, N_L = N (Euler N_C = N_L + N_RG), loops are unit
    # squares (t = (±½, ±½)): F^ℓ = δ/8; the loops across the seam have centres on the box edge.
    n = 6
    c = np.array([[i + 0.5, j + 0.5] for i in range(n) for j in range(n)], float)
    p = Packing(centers=c, radii=np.full(n * n, 0.5), box=(0, 0, n, n), periodic=(True, True))
    net = build_network(p)
    assert (net.N_C, net.N_L, net.N_RG) == (2 * n * n, n * n, n * n)
    assert net.euler_ok and net.summary()["euler"]["formula"] == "N_C = N_L + N_RG"
    np.testing.assert_allclose(net.loop_fabric, np.broadcast_to(np.eye(2) / 8, (n * n, 2, 2)),
                               atol=1e-13)
    assert np.all((net.loop_centers >= 0) & (net.loop_centers <= n))
    centres = np.sort(np.round(net.loop_centers, 9).view(complex).ravel())
    expect = np.sort(np.array([[i, j] for i in range(n) for j in range(n)], float)
                     .view(complex).ravel())
    np.testing.assert_allclose(centres, expect, atol=1e-9)


def test_noncontractible_faces_are_not_loops():
    # a single periodic row: the two faces wrap around the torus and are not loops
    n = 8
    c = np.array([[i + 0.5, 0.5] for i in range(n)], float)
    p = Packing(centers=c, radii=np.full(n, 0.5), box=(0, 0, n, 3), periodic=(True, True))
    net = build_network(p)
    assert net.N_L == 0 and net.n_noncontractible == 2
    assert net.summary()["euler"]["noncontractible_faces"] == 2


def test_rattlers_are_removed_iteratively_and_wall_contacts_count():
    # a triangle of touching disks with a dangling chain of three; one more disk touches the
    # triangle and a wall (2 contacts: it stays).
    c = np.array([[0, 0], [1, 0], [0.5, np.sqrt(3) / 2],          # triangle
                  [2, 0], [3, 0], [4, 0],                          # chain hanging off grain 1
                  [-1, 0]], float)                                 # touches 0 and the wall
    wall = Wall("left", (-1.5, 0.0), (1.0, 0.0))
    p = Packing(centers=c, radii=np.full(len(c), 0.5), walls=(wall,))
    net = build_network(p)
    assert net.active.tolist() == [True, True, True, False, False, False, True]
    assert net.rattler_rounds == 3
    assert net.N_C == 4 and len(net.wall_pairs) == 1 and net.N_L == 1
    assert net.z_mean == pytest.approx((2 * 4 + 1) / 4)
    assert net.euler_ok
    assert np.all(net.degree[net.active] >= 2)


def test_crossing_branch_vectors_stay_contacts_but_are_left_out_of_the_loops():
    # a unit square with both diagonals listed as contacts: all six carry force, so all six
    # count for z; the loops are the two triangles of the planar subgraph without one diagonal
    c = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    ij = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [1, 3]])
    p = Packing(centers=c, contacts=ij, provenance={"ids": np.array([10, 11, 12, 13])})
    net = build_network(p)
    s = net.summary()
    assert s["crossings"] == {"found": 1, "dropped": 0, "left_out_of_loops": 1,
                              "examples": [[[10, 12], [11, 13]]]}
    assert net.N_C == 6 and net.N_C_loops == 5 and net.N_L == 2 and net.euler_ok
    assert net.z_mean == 3.0 and sorted(net.loop_z) == [3, 3]
    assert "1 of 6 contacts are left out of the loops" in s["warnings"][0]
    assert "Grain ids: (10, 12)" in s["warnings"][0]   # the first of two equal diagonals
    with pytest.raises(PackingError, match="cross"):
        build_network(p, crossings="error")


def test_find_crossings_across_a_periodic_seam():
    p = np.array([[9.5, 0.0], [0.0, -0.5 + 10]])
    b = np.array([[1.0, 0.0], [0.0, 1.0]])        # (9.5,0)→(10.5,0) and (0,9.5)→(0,10.5)
    box = PeriodicBox.from_box((0, 0, 10, 10), (True, True))
    cr = find_crossings(p, b, np.array([0, 2]), np.array([1, 3]), box)
    assert cr.tolist() == [[0, 1]]
    assert find_crossings(p, b, np.array([0, 2]), np.array([1, 3])).shape == (0, 2)


def test_contacts_from_geometry_use_the_gap_tolerance():
    c = np.array([[0, 0], [1.01, 0]], float)
    p = Packing(centers=c, radii=np.array([0.5, 0.5]))
    with pytest.raises(PackingError, match="no grain carries force: 2 grains, 0 contacts"):
        build_network(p, tolerance=0.0, min_contacts=1)
    net = build_network(p, tolerance=0.02, min_contacts=1)
    assert net.N_C == 1
    np.testing.assert_allclose(net.contact_points[0], [0.505, 0.0])
    np.testing.assert_allclose(net.normals[0], [1.0, 0.0])


def test_duplicate_contacts_are_merged():
    c = triangular(3, 1)[:2]
    p = Packing(centers=np.vstack([c, [[0.5, np.sqrt(3) / 2]]]),
                contacts=np.array([[0, 1], [1, 0], [1, 2], [2, 0]]))
    net = build_network(p)
    assert net.N_C == 3 and net.summary()["duplicate_contacts"] == 1 and net.N_L == 1


def test_bad_input_is_rejected_with_a_clear_error():
    with pytest.raises(PackingError, match="no contacts and no radii"):
        build_network(Packing(centers=np.zeros((3, 2)) + np.arange(3)[:, None]))
    with pytest.raises(PackingError, match="coincident"):
        build_network(Packing(centers=np.zeros((2, 2)), contacts=np.array([[0, 1]])))
    with pytest.raises(PackingError, match="crossings"):
        build_network(Packing(centers=triangular(3, 3), radii=np.full(9, 0.5)),
                      crossings="keep")


def test_minimum_image():
    d = np.array([[4.9, -4.9], [5.1, 0.2]])
    out = minimum_image(d, PeriodicBox.from_box((0, 0, 10, 10), (True, False)))
    np.testing.assert_allclose(out, [[4.9, -4.9], [-4.9, 0.2]])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_euler_on_a_diluted_lattice_with_rattlers_and_several_components(seed):
    # triangular lattice with 30 % vacancies: loops of many sizes, dangling chains, islands
    rng = np.random.default_rng(seed)
    c = triangular(30, 30)
    c = c[rng.random(len(c)) > 0.3]
    p = Packing(centers=c, radii=np.full(len(c), 0.5))
    net = build_network(p, tolerance=1e-9)
    assert net.euler_ok
    assert net.N_C == net.N_L + net.N_RG - net.n_components
    assert len(net.loop_z) and net.loop_z.max() > 3
    assert np.all(net.degree[net.active] >= 2) and np.all(net.degree[~net.active] == 0)
    assert net.loop_area.min() > 0
    # loop centres are means of their contact points: Σ t = 0 per loop
    sums = np.add.reduceat(net.loop_t, net.loop_ptr[:-1], axis=0)
    np.testing.assert_allclose(sums, 0.0, atol=1e-12)


def test_listed_wall_contacts_get_points_and_normals_from_the_wall():
    c = np.array([[0, 0.5], [1, 0.5], [0.5, 0.5 + np.sqrt(3) / 2]], float)
    floor = Wall("bottom", (0.0, 0.0), (0.0, 2.0))
    p = Packing(centers=c, contacts=np.array([[0, 1], [1, 2], [2, 0], [0, -1], [1, -1]]),
                walls=(floor,))
    net = build_network(p)
    np.testing.assert_allclose(net.wall_points, [[0, 0], [1, 0]], atol=1e-15)
    np.testing.assert_allclose(net.wall_normals, [[0, -1], [0, -1]], atol=1e-15)
    assert net.z_mean == pytest.approx((2 * 3 + 2) / 3)


def test_periodic_in_x_only_is_a_cylinder():
    # n×n square lattice periodic along x only: N_C = 2n² - n, N_L = n(n - 1); the two
    # boundary rows bound faces that wrap around (not loops); N_C = N_L + N_RG still holds
    n = 7
    c = np.array([[i + 0.5, j + 0.5] for i in range(n) for j in range(n)], float)
    p = Packing(centers=c, radii=np.full(n * n, 0.5), box=(0, 0, n, n + 3),
                periodic=(True, False))
    net = build_network(p)
    assert (net.N_C, net.N_L, net.n_noncontractible) == (2 * n * n - n, n * (n - 1), 2)
    assert net.euler_ok


def test_region_area_is_what_the_network_covers():
    # triangular lattice (area per grain √3/2) in a box three times too tall: the covered
    # area ignores the empty part of the box; on a torus it is the box itself
    c = triangular(30, 30)
    p = Packing(centers=c, radii=np.full(len(c), 0.5), box=(-0.5, -0.5, 30.0, 80.0))
    net = build_network(p)
    assert net.region_area() == pytest.approx(len(c) * np.sqrt(3) / 2, rel=0.02)
    assert net.number_density() == pytest.approx(2 / np.sqrt(3), rel=0.02)
    n = 6
    sq = np.array([[i + 0.5, j + 0.5] for i in range(n) for j in range(n)], float)
    t = Packing(centers=sq, radii=np.full(n * n, 0.5), box=(0, 0, n, n), periodic=(True, True))
    tn = build_network(t)
    assert tn.region_area() == n * n and tn.loop_area.sum() == pytest.approx(n * n)


DATA = Path(__file__).parents[1] / "data" / "lammps"


@pytest.mark.skipif(not (DATA / "pack2d.atoms").exists(), reason="no LAMMPS test data")
def test_imported_dem_packing_network():
    # 320 polydisperse frictional disks settled by LAMMPS in a box periodic in x (a cylinder:
    # Euler N_C = N_L + N_RG, the top and bottom boundaries are non-contractible faces)
    from workbench.plugin.components import Context
    from workbench.plugin.registry import default_registry

    src = default_registry().get("packing", "lammps-dump")()
    ctx = Context(DATA)
    P = src.Params
    listed = src.load(P.model_validate(
        {"atoms": "pack2d.atoms", "contacts": "pack2d.contacts",
         "columns": {"id1": "c_ids[1]", "id2": "c_ids[2]", "fx": "c_frc[1]",
                     "fy": "c_frc[2]"}}), ctx)
    geom = src.load(P.model_validate({"atoms": "pack2d.atoms"}), ctx)
    a, b = build_network(listed), build_network(geom, tolerance=1e-6)
    for net in (a, b):
        assert net.euler_ok and net.N_C == net.N_L + net.N_RG
        assert net.n_noncontractible == 2 and net.summary()["crossings"]["found"] == 0
        assert np.all(net.degree[net.active] >= 2)
    assert {tuple(sorted(p)) for p in a.pairs.tolist()} == \
        {tuple(sorted(p)) for p in b.pairs.tolist()}
