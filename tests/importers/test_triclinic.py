"""Sheared (tilted, triclinic) periodic cells: LAMMPS dumps and data files with a tilt xy.

The cell is the torus of the lattice a = (L_x, 0), b = (xy, L_y). Expected contacts and branch
vectors come from a plain search over the lattice images of every pair (no code of the
project); the hand-written packing has one pair that touches only across the tilted top
(its unsheared image is 1.29 away) and one across the side.
"""

from __future__ import annotations

from itertools import product
from pathlib import Path

import numpy as np
import pytest
from stressgeo_plugins.sources.lammps import LammpsDumpSource
from stressgeo_plugins.sources.lammps_data import LammpsDataSource

from workbench import Context
from workbench.errors import PackingError
from workbench.geometry.periodic import NeighbourSearch, PeriodicBox
from workbench.grains.coarse_grain import SmoothField, make_kernel
from workbench.grains.network import build_network, contacts_from_geometry

LX, LY, XY = 6.0, 4.0, 2.0
R = 0.5
# Cartesian centres; grain 0 is written at x + L_x (inside the parallelogram, right of the
# rectangle, where LAMMPS keeps it), grain 1 touches it across the top through b
CENTERS = np.array([[0.6, 3.7], [0.6 + np.sqrt(0.95**2 - 0.25) - XY + LX, 0.2],
                    [5.7, 2.0], [0.65, 2.0], [3.0, 1.0], [3.0, 1.98], [3.0, 3.2]])
WRITTEN = CENTERS + np.array([[LX, 0.0]] + [[0.0, 0.0]] * 6)


def images(c: np.ndarray) -> tuple[list[tuple[int, int]], dict]:
    """Touching pairs (i < j) and their shortest branch vectors c_j - c_i + n a + m b."""
    a, b = np.array([LX, 0.0]), np.array([XY, LY])
    pairs, branch = [], {}
    for i in range(len(c)):
        for j in range(i + 1, len(c)):
            d = min((c[j] - c[i] + n * a + m * b for n, m in product(range(-2, 3), repeat=2)),
                    key=lambda v: float(np.hypot(*v)))
            if np.hypot(*d) <= 2 * R:
                pairs.append((i, j))
                branch[(i, j)] = d
    return pairs, branch


def dump_text(scaled: bool) -> str:
    """One frame: the bounding box of the tilted cell (xlo_bound = xlo + min(0, xy), xhi_bound
    = xhi + max(0, xy)), positions as x y or as the fractions xs ys."""
    if scaled:
        ys = WRITTEN[:, 1] / LY
        cols, pos = "xs ys", np.stack([(WRITTEN[:, 0] - ys * XY) / LX, ys], 1)
    else:
        cols, pos = "x y", WRITTEN
    rows = "".join(f"{k + 1} 1 {float(x)!r} {float(y)!r} 0 {R}\n" for k, (x, y) in enumerate(pos))
    return (f"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{len(pos)}\n"
            f"ITEM: BOX BOUNDS xy xz yz pp pp pp\n0 {LX + XY} {XY}\n0 {LY} 0\n-0.5 0.5 0\n"
            f"ITEM: ATOMS id type {cols} z radius\n{rows}")


def data_text() -> str:
    rows = "".join(f"{k + 1} 1 {2 * R} 1 {float(x)!r} {float(y)!r} 0\n"
                   for k, (x, y) in enumerate(WRITTEN))
    return (f"LAMMPS data file\n\n{len(WRITTEN)} atoms\n1 atom types\n0 {LX} xlo xhi\n"
            f"0 {LY} ylo yhi\n-0.5 0.5 zlo zhi\n{XY} 0 0 xy xz yz\n\nAtoms # sphere\n\n{rows}")


def load(source, folder: Path, **params):
    return source().load(source.Params.model_validate(params), Context(folder))


def packings(tmp_path: Path):
    (tmp_path / "x.dump").write_text(dump_text(False))
    (tmp_path / "s.dump").write_text(dump_text(True))
    (tmp_path / "d.data").write_text(data_text())
    return {"x y": load(LammpsDumpSource, tmp_path, atoms="x.dump"),
            "xs ys": load(LammpsDumpSource, tmp_path, atoms="s.dump"),
            "data": load(LammpsDataSource, tmp_path, data="d.data", periodic=[True, True])}


def test_tilted_cell_positions_contacts_and_branch_vectors(tmp_path):
    pairs, branch = images(CENTERS)
    # the independent search finds the pair across the tilted top and the one across the side
    assert pairs == [(0, 1), (2, 3), (4, 5)]
    unsheared = CENTERS[1] - CENTERS[0] + np.array([-LX, LY])
    assert np.hypot(*unsheared) > 1.2                    # an orthogonal cell would miss it
    for name, p in packings(tmp_path).items():
        assert p.tilt == XY and p.box == (0.0, 0.0, LX, LY) and p.periodic == (True, True)
        np.testing.assert_allclose(p.centers, CENTERS, atol=1e-12, err_msg=name)
        ij, _, _ = contacts_from_geometry(p, 1e-9)
        got = sorted(map(tuple, np.sort(ij, axis=1).tolist()))
        assert got == pairs, name
        net = build_network(p, min_contacts=1)
        assert net.N_C == len(pairs)
        for (i, j), b in zip(net.pairs.tolist(), net.branch, strict=True):
            want = branch[(i, j)] if i < j else -branch[(j, i)]
            np.testing.assert_allclose(b, want, atol=1e-12, err_msg=f"{name} {i}-{j}")


def test_listed_contact_across_the_tilted_top_is_a_real_contact(tmp_path):
    """A local dump lists the pair across the top and a far pair with zero force: the first is
    kept (its gap is measured through b), the second dropped."""
    (tmp_path / "x.dump").write_text(dump_text(False))
    local = dump_text(False).split("ITEM: ATOMS")[0].replace("NUMBER OF ATOMS\n7",
                                                             "NUMBER OF ENTRIES\n2")
    (tmp_path / "c.dump").write_text(local + "ITEM: ENTRIES id1 id2 fx fy\n1 2 -1.5 -0.9\n"
                                     "5 7 0 0\n")
    p = load(LammpsDumpSource, tmp_path, atoms="x.dump", contacts="c.dump")
    net = build_network(p, min_contacts=1)
    assert net.pairs.tolist() == [[0, 1]]
    _, branch = images(CENTERS)
    np.testing.assert_allclose(net.branch[0], branch[(0, 1)], atol=1e-12)


def test_tilted_neighbour_search_and_wrap_match_a_plain_search():
    """Random points in a strongly sheared cell: every pair (and every point near a query)
    within r of a plain search over lattice images, and nothing else; wrapped points stay on
    their lattice orbit."""
    rng = np.random.default_rng(3)
    box = PeriodicBox.from_box((1.0, -2.0, 1.0 + LX, -2.0 + LY), (True, True), -2.7)
    s = rng.random((300, 2))
    pts = np.array([1.0, -2.0]) + s[:, :1] * [LX, 0] + s[:, 1:] * [-2.7, LY] + [3.0, 0]
    r = 0.6
    d = pts[None, :, :] - pts[:, None, :]
    best = np.full(d.shape[:2], np.inf)
    for n, m in product(range(-2, 3), repeat=2):
        e = d + n * np.array([LX, 0]) + m * np.array([-2.7, LY])
        best = np.minimum(best, np.hypot(e[..., 0], e[..., 1]))
    i, j = np.nonzero(np.triu(best <= r, 1))
    search = NeighbourSearch(pts, box, r)
    got = search.pairs(r)
    assert sorted(map(tuple, np.sort(got, 1).tolist())) == list(zip(i.tolist(), j.tolist(),
                                                                      strict=True))
    # queries against the points: near (one radius) and ball (a radius per query)
    qs, radii = pts[:40] + 0.3, np.linspace(0.2, 0.8, 40)
    e = pts[None, :, :] - qs[:, None, :]
    dq = np.full(e.shape[:2], np.inf)
    for n, m in product(range(-2, 3), repeat=2):
        f = e + n * np.array([LX, 0]) + m * np.array([-2.7, LY])
        dq = np.minimum(dq, np.hypot(f[..., 0], f[..., 1]))
    a, b = search.near(qs, r)
    assert sorted(zip(a.tolist(), b.tolist(), strict=True)) == sorted(
        zip(*(k.tolist() for k in np.nonzero(dq <= r)), strict=True))
    balls = search.ball(qs, radii)
    assert [sorted(x) for x in balls] == [np.flatnonzero(row <= rr).tolist()
                                          for row, rr in zip(dq, radii, strict=True)]
    w = box.wrap(pts)
    assert np.all((w[:, 0] >= 1.0) & (w[:, 0] < 1.0 + LX) & (w[:, 1] >= -2.0)
                  & (w[:, 1] < -2.0 + LY))
    k = np.round((w[:, 1] - pts[:, 1]) / LY)           # w = pts + n a + k b, n an integer
    n = (w[:, 0] - pts[:, 0] - k * -2.7) / LX
    np.testing.assert_allclose(n, np.round(n), atol=1e-9)


def test_coarse_graining_on_a_tilted_cell_is_periodic_and_sums_every_image():
    """A kernel sum on the sheared torus equals the plain sum over the sites' lattice images,
    and is the same at x, x + a and x + b (b = (xy, L_y))."""
    rng = np.random.default_rng(5)
    lx, ly, xy = 12.0, 10.0, 3.0
    sites = rng.random((400, 2)) * [lx, ly]
    vals = rng.standard_normal(400)
    kernel = make_kernel("lucy", 1.2)
    f = SmoothField(sites, vals, np.ones(400), kernel, box=(0, 0, lx, ly),
                    periodic=(True, True), tilt=xy)
    x = rng.random((30, 2)) * [lx, ly]
    A, _, _, B, _, _ = f.sums(x, derivatives=False)
    plain = np.zeros(30)
    for n, m in product(range(-2, 3), repeat=2):
        img = sites + n * np.array([lx, 0.0]) + m * np.array([xy, ly])
        d = x[:, None, :] - img[None, :, :]
        W, _, _ = kernel.radial((d ** 2).sum(-1), False)
        plain += W @ vals
    np.testing.assert_allclose(A[:, 0], plain, rtol=1e-10, atol=1e-12)
    for shift in ([lx, 0.0], [xy, ly], [lx - xy, -ly]):          # a, b, a - b
        A2, _, _, B2, _, _ = f.sums(x + shift, derivatives=False)
        np.testing.assert_allclose(A2, A, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(B2, B, rtol=1e-10)


@pytest.mark.parametrize("fmt", ["dump", "data"])
def test_a_tilt_out_of_the_plane_is_refused(tmp_path, fmt):
    if fmt == "dump":
        (tmp_path / "a.dump").write_text(dump_text(False).replace(f"0 {LY} 0\n", f"0 {LY} 0.3\n"))
        with pytest.raises(PackingError, match=r"a\.dump: line 7: the xz tilt factor is 0\.3: "
                                               r"only a 2D cell sheared in the xy plane"):
            load(LammpsDumpSource, tmp_path, atoms="a.dump")
    else:
        (tmp_path / "d.data").write_text(data_text().replace(f"{XY} 0 0 xy", f"{XY} 0 0.4 xy"))
        with pytest.raises(PackingError, match=r"d\.data: line 8: the tilt factors xz = 0, "
                                               r"yz = 0\.4: only a 2D cell sheared"):
            load(LammpsDataSource, tmp_path, data="d.data", periodic=[True, True])
