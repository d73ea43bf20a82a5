"""Real engine output of every shape (tests/data/engines, each folder with the input that
wrote it): 3D never read as 2D, sniffing that cannot misread, MercuryDPM restarts, sticky
contacts and clumps. Every expected count is made here from the raw files with plain parsing
(numpy.loadtxt and dictionaries), independently of the importers.

Engines: LAMMPS 22 Jul 2025 (lammps3d, jkr, molecule), LIGGGHTS 3.8.0 (liggghts3d), YADE
2023.02a (yade3d). MercuryDPM restarts: written by mercury/make_restarts.py in the layout of
MercuryDPM's DPMBase::write (Kernel/DPMBase.cc, with BaseInteractable::write,
BaseParticle::write, InfiniteWall via BaseInteractable, LeesEdwardsBoundary::write and
BaseInteraction::write), as that script's docstring documents.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from stressgeo_plugins.sources.auto import AutoSource
from stressgeo_plugins.sources.lammps import LammpsDumpSource
from stressgeo_plugins.sources.liggghts import LiggghtsSource
from stressgeo_plugins.sources.mercury_restart import MercuryRestartSource
from stressgeo_plugins.sources.table import TableSource

from workbench import Context
from workbench.errors import PackingError
from workbench.grains.network import build_network

ENG = Path(__file__).resolve().parents[1] / "data" / "engines"
COLS = {"id1": "c_pid[1]", "id2": "c_pid[2]", "fx": ["c_pl[2]", "c_pl[5]"],
        "fy": ["c_pl[3]", "c_pl[6]"]}


def load(source, base: Path, **params):
    return source().load(source.Params.model_validate(params), Context(base))


def raw_dump(path: Path) -> tuple[list[str], np.ndarray]:
    """Column names and rows of a one-frame LAMMPS/LIGGGHTS dump."""
    lines = path.read_text().splitlines()
    return lines[8].split()[2:], np.loadtxt(path, skiprows=9, ndmin=2)


def raw_pairs(base: Path, atoms: str, pairs: str, walls: str | None = None):
    """Atom table by id, force-bearing pair ids (|F| above 1e-12 of the median), wall ids."""
    cols, a = raw_dump(base / atoms)
    by_id = {int(r[0]): r for r in a}
    _, p = raw_dump(base / pairs)
    f = np.hypot(p[:, 3] + p[:, 6], p[:, 4] + p[:, 7])
    floor = 1e-12 * np.median(f[f > 0])
    bearing = [(int(r[0]), int(r[1])) for r, fk in zip(p, f, strict=True) if fk > floor]
    wall = []
    if walls is not None:
        wcols, w = raw_dump(base / walls)
        flags = [k for k, c in enumerate(wcols) if c.endswith("[1]")]
        for r in w:
            wall += [int(r[0])] * int(sum(r[k] for k in flags))
    return cols, by_id, bearing, wall


def rattler_free(pairs: list[tuple[int, int]], wall: list[int], atoms) -> tuple[set, list]:
    """Grains left with at least 2 contacts after removing the others (plain sets)."""
    alive = set(atoms)
    while True:
        deg = dict.fromkeys(alive, 0)
        for i, j in pairs:
            if i in alive and j in alive:
                deg[i] += 1
                deg[j] += 1
        for i in wall:
            if i in alive:
                deg[i] += 1
        drop = {k for k, d in deg.items() if d < 2}
        if not drop:
            return alive, [(i, j) for i, j in pairs if i in alive and j in alive]
        alive -= drop


# ------------------------------------------------------------------ 3D never read as 2D

def test_the_3d_lammps_pour_is_refused_naming_its_spread():
    _, a = raw_dump(ENG / "lammps3d" / "pour3d.atoms")
    z, r = a[:, 4], a[:, 5]
    spread = min(np.ptp(z), np.ptp(z - r), np.ptp(z + r)) / r.mean()
    with pytest.raises(PackingError) as err:
        load(LammpsDumpSource, ENG / "lammps3d", atoms="pour3d.atoms",
             contacts="pour3d.pairs", columns=COLS)
    msg = str(err.value)
    assert "a 3D packing, not read as 2D" in msg and "\n" not in msg
    assert f"z = {z.min():.6g} .. {z.max():.6g} ({spread:.3g} mean radii" in msg
    assert "slab = [z0, z1]" in msg


def test_a_slab_of_the_3d_pour_keeps_its_grains_and_the_contacts_among_them():
    _, by_id, bearing, _ = raw_pairs(ENG / "lammps3d", "pour3d.atoms", "pour3d.pairs")
    inside = {i for i, row in by_id.items() if 0.0 <= row[4] <= 1.0}
    among = [(i, j) for i, j in bearing if i in inside and j in inside]
    p = load(LammpsDumpSource, ENG / "lammps3d", atoms="pour3d.atoms", contacts="pour3d.pairs",
             columns=COLS, slab=[0.0, 1.0])
    assert p.n_grains == len(inside) and set(p.provenance["ids"]) == inside
    ids = p.provenance["ids"]
    net = build_network(p, min_contacts=1)
    got = {tuple(sorted((int(ids[i]), int(ids[j])))) for i, j in net.pairs}
    assert got == {tuple(sorted(c)) for c in among}
    s = p.provenance["slab"]
    assert s["grains_outside"] == len(by_id) - len(inside)
    assert "read as the slab z = [0, 1] of a 3D packing" in p.summary()["warnings"][0]


def test_the_3d_liggghts_packing_is_refused():
    _, a = raw_dump(ENG / "liggghts3d" / "packing3d.atoms")
    with pytest.raises(PackingError, match=rf"a 3D packing, not read as 2D: grain centres "
                                           rf"spread over z = {a[:, 4].min():.6g} \.\. "):
        load(LiggghtsSource, ENG / "liggghts3d", atoms="packing3d.atoms",
             contacts="packing3d.pairs", pair_keywords=["pos", "id", "force"])


@pytest.mark.parametrize("name", ["pile3d.spheres", "pile3d.xyzr"])
def test_yade_spheres_are_never_read_with_z_as_the_radius(name):
    raw = np.loadtxt(ENG / "yade3d" / name, comments="#")
    with pytest.raises(PackingError, match="a 3D packing, not read as 2D"):
        load(AutoSource, ENG / "yade3d", file=name)
    p = load(AutoSource, ENG / "yade3d", file=name, slab=[0.0, 0.1])
    sel = (raw[:, 2] >= 0.0) & (raw[:, 2] <= 0.1)
    np.testing.assert_allclose(np.sort(p.radii), np.sort(raw[sel, 3]))


def test_a_table_whose_columns_cannot_be_told_apart_is_refused(tmp_path):
    rng = np.random.default_rng(1)
    xy = rng.uniform(0, 10, (50, 2))
    (tmp_path / "xyz.txt").write_text("\n".join(f"{x} {y} {z}" for (x, y), z in
                                                zip(xy, rng.uniform(0, 10, 50), strict=True)))
    with pytest.raises(PackingError, match="the third is not a radius: its values spread"):
        load(TableSource, tmp_path, grains="xyz.txt")
    both = "\n".join(f"{x} {y} 0.3 0.31" for x, y in xy)
    (tmp_path / "both.txt").write_text(both)
    with pytest.raises(PackingError, match="both the third and the fourth could be radii"):
        load(TableSource, tmp_path, grains="both.txt")
    (tmp_path / "named.txt").write_text("x y r extra\n" + both)
    assert load(TableSource, tmp_path, grains="named.txt").radii[0] == 0.3


# ------------------------------------------------------------------ MercuryDPM restarts

def raw_restart(path: Path) -> dict:
    rows = [ln.split() for ln in path.read_text().splitlines()]
    part = [r for r in rows if r[:1] == ["BaseParticle"]]
    inter = [r for r in rows if r[0].endswith("Interaction")]
    return {"n": len(part), "pp": sum("particleIds" in r for r in inter),
            "pw": sum("particleWallIds" in r for r in inter),
            "xy": np.array([[float(r[r.index("position") + 1]), float(r[r.index("position") + 2])]
                            for r in part])}


def test_a_current_mercury_restart_square_packing_with_its_walls():
    raw = raw_restart(ENG / "mercury" / "square25.restart")
    p = load(MercuryRestartSource, ENG / "mercury", restart="square25.restart")
    assert p.n_grains == raw["n"] == 25
    wall = p.contacts[:, 1] < 0
    assert int((~wall).sum()) == raw["pp"] == 20 and int(wall.sum()) == raw["pw"] == 5
    # walls at their restart positions: x = 0, x = 5, y = 0, y = 5, normals into the box
    pts = np.array([w.point for w in p.walls])
    nrm = np.array([w.normal for w in p.walls])
    np.testing.assert_allclose(np.abs(pts @ np.abs(nrm.T)).diagonal(), [0, 5, 0, 5], atol=1e-9)
    np.testing.assert_allclose(nrm, [[1, 0], [-1, 0], [0, 1], [0, -1]], atol=1e-9)
    assert p.provenance["planarity"]["planar"]
    net = build_network(p, min_contacts=1)
    s = net.summary()
    assert s["N_C"] == 20 and s["N_C_wall"] == 5 and s["z_mean"] == pytest.approx(45 / 25)
    assert "gap_with_force" not in s["dropped_entries"]     # walls are where the file says
    # the floor carries the 25 unit weights
    assert p.forces[wall].sum(axis=0) == pytest.approx([0.0, 25.0])


def test_a_lees_edwards_cell_reads_its_grains_and_contacts(tmp_path):
    path = ENG / "mercury" / "lees_edwards233.restart"
    raw = raw_restart(path)
    p = load(MercuryRestartSource, ENG / "mercury", restart=path.name)
    assert p.n_grains == raw["n"] == 233 and len(p.contacts) == raw["pp"] == 406
    assert p.periodic == (True, True) and p.box == (0.0, 0.0, 15.0, 15.0)
    net = build_network(p)
    assert net.euler_ok and net.N_C + len(net.wall_pairs) <= 406
    # a shift that leaves an offset δ across the top (modulo the width): a tilted cell, the
    # lattice (15, 0), (δ, 15); the grains stay where the file puts them
    for shift, delta in (("60.015", 0.015), ("67.5", -7.5)):
        (tmp_path / "le.restart").write_text(path.read_text().replace("shift 60 ",
                                                                      f"shift {shift} "))
        q = load(MercuryRestartSource, tmp_path, restart="le.restart")
        assert q.tilt == pytest.approx(delta, abs=1e-9)
        assert q.provenance["lees_edwards"]["shear"] == pytest.approx(delta / 15)
        np.testing.assert_allclose(q.centers, p.centers, atol=1e-12)
        assert q.periodic_box.minimum_image(np.array([0.0, 15.0])) == pytest.approx(
            [-delta, 0.0])                    # (0, L_y) is b - (δ, 0): its image is (-δ, 0)


def test_the_old_restart_version_layout_is_read(tmp_path):
    # restart_version 2 as the old MD class wrote it (numeric rows x y z vx vy vz r ...)
    text = ("restart_version 2\nname old\nxmin 0 xmax 3 ymin 0 ymax 2 zmin 0 zmax 1\n"
            "dt 1e-4 t 0.5 tmax 1 save_count 5\ndim 2 gravity 0 -1 0\n"
            "options_fstat 1 options_data 1 options_stat 1\nSpecies 1\n"
            "k 2000 disp 0 kt 0 dispt 0 mu 0.5 rho 1 dim_particle 2\nWalls 1\n"
            "InfiniteWall normal 0 -1 0 position 0\nWallsPeriodic 1\n"
            "normal 1 0 0 pos_left 0 pos_right 3 shift 3 0 0\nParticles 3\n"
            "0.5 0.5 0 0 0 0 0.5 0 0 0 0 0 0 1 10 0\n"
            "1.5 0.5 0 0 0 0 0.5 0 0 0 0 0 0 1 10 0\n"
            "2.5 0.5 0 0 0 0 0.5 0 0 0 0 0 0 1 10 1 1e-5 0 0 7 -1 0.5\n")
    (tmp_path / "old.restart").write_text(text)
    p = load(MercuryRestartSource, tmp_path, restart="old.restart")
    assert p.n_grains == 3 and p.periodic == (True, False) and p.provenance["time"] == 0.5
    np.testing.assert_allclose(p.centers, [[0.5, 0.5], [1.5, 0.5], [2.5, 0.5]])
    assert p.walls[0].point == (0.0, 0.0) and p.walls[0].normal == (0.0, 1.0)
    assert "restart_version 2" in p.provenance["format"]


# ------------------------------------------------------------------ contacts carry force

def test_the_sticky_pour_keeps_every_force_bearing_contact():
    base = ENG / "jkr"
    _, by_id, bearing, wall = raw_pairs(base, "jkr.atoms", "jkr.pairs", "jkr.walls")
    alive, kept = rattler_free(bearing, wall, by_id)
    nwall = sum(1 for i in wall if i in alive)
    p = load(LammpsDumpSource, base, atoms="jkr.atoms", contacts="jkr.pairs",
             walls="jkr.walls", columns=COLS)
    net = build_network(p)
    s = net.summary()
    assert s["N_RG"] == len(alive) and s["N_C"] == len(kept) == 905
    assert s["N_C_wall"] == nwall and s["z_mean"] == pytest.approx((2 * 905 + nwall)
                                                                   / len(alive))
    assert s["crossings"]["left_out_of_loops"] > 0 and net.euler_ok
    assert s["N_C_loops"] == 905 - s["crossings"]["left_out_of_loops"]
    assert "are left out of the loops" in s["warnings"][0]
    ids = {int(t) for t in s["warnings"][0].split("Grain ids: ")[1].replace("(", " ")
           .replace(")", " ").replace(",", " ").split() if t.isdigit()}
    assert ids <= set(by_id)                                # atom ids, not indices


def test_the_rigid_molecule_pour_treats_each_body_as_one_grain():
    base = ENG / "molecule"
    cols, by_id, bearing, wall = raw_pairs(base, "mol.atoms", "mol.pairs", "mol.walls")
    mol = {i: int(row[cols.index("mol")]) for i, row in by_id.items()}
    _, pr = raw_dump(base / "mol.pairs")
    internal = sum(mol[int(a)] == mol[int(b)] for a, b in pr[:, :2])
    between = [(mol[i], mol[j]) for i, j in bearing if mol[i] != mol[j]]
    p = load(LammpsDumpSource, base, atoms="mol.atoms", contacts="mol.pairs",
             walls="mol.walls", columns=COLS)
    assert p.n_grains == len(set(mol.values())) == 60 and p.radii is None
    assert p.provenance["clumps"]["internal_pairs"] == internal == 240
    net = build_network(p)
    s = net.summary()
    assert s["dropped_entries"]["dropped"]["internal"] == 240
    assert s["N_C"] == len(between) == 131 and s["N_C_wall"] == len(wall)
    assert s["z_mean"] == pytest.approx((2 * 131 + len(wall)) / 60)


def test_a_packing_where_nothing_carries_force_says_so_with_the_counts(tmp_path):
    (tmp_path / "g.txt").write_text("x y r\n0 0 0.4\n1 0 0.4\n2 0 0.4\n")
    (tmp_path / "c.txt").write_text("i j fx fy\n0 1 0 0\n1 2 0 0\n")
    p = load(TableSource, tmp_path, grains="g.txt", contacts="c.txt")
    with pytest.raises(PackingError, match=r"g\.txt: no grain carries force: 3 grains, 2 "
                                           r"contact entries listed, 0 of them contacts"):
        build_network(p)


def test_check_refuses_a_3d_dump_and_reads_its_slab(tmp_path, capsys):
    from workbench.cli.main import main

    base = (ENG / "lammps3d").as_posix()
    case = f"""[case]
name = "pour3d"
[packing]
source = "lammps-dump"
atoms = "{base}/pour3d.atoms"
contacts = "{base}/pour3d.pairs"
[packing.columns]
id1 = "c_pid[1]"
id2 = "c_pid[2]"
fx = ["c_pl[2]", "c_pl[5]"]
fy = ["c_pl[3]", "c_pl[6]"]
[fabric]
estimator = "loop"
[domain]
shape = "packing"
"""
    (tmp_path / "c.toml").write_text(case)
    assert main(["check", str(tmp_path / "c.toml")]) == 2
    err = capsys.readouterr().err
    assert "a 3D packing, not read as 2D" in err and "mean radii" in err
    (tmp_path / "s.toml").write_text(case.replace('source = "lammps-dump"',
                                                  'source = "lammps-dump"\nslab = [0.0, 1.0]'))
    assert main(["check", str(tmp_path / "s.toml")]) == 0


def test_mercury_walls_come_from_the_restart_when_there_is_one(tmp_path):
    """The .fstat contact point is the middle of the overlap, so a wall placed there sits
    half an overlap inside the true one; the restart's InfiniteWall gives it exactly."""
    from stressgeo_plugins.sources.mercury import MercurySource

    src = Path(__file__).resolve().parents[1] / "data" / "mercury"
    for name in ("pack.data", "pack.fstat"):
        (tmp_path / name).write_text((src / name).read_text())
    h = np.sqrt(0.5)
    walls = [("0 0 0.49", f"{h} 0 {h} 0"), ("0 0 4", f"{h} 0 {-h} 0"), ("0 0 0", "0 0 0 1")]
    lines = ["MercuryDPM 0.14 name pack", "xMin 0 xMax 4 yMin 0 yMax 0 zMin 0 zMax 4",
             "timeStep 0.001 time 0.5 ntimeSteps 500 timeMax 0.5", "systemDimensions 3",
             "Species 0", f"Walls {len(walls)}"]
    lines += [f"InfiniteWall id {k} indSpecies 0 position {p} orientation {q} velocity 0 0 0"
              for k, (p, q) in enumerate(walls)]
    lines += ["Boundaries 0", "Particles 1",
              "BaseParticle id 0 indSpecies 0 position 1 0 1.5 radius 0.5 invMass 1"]
    (tmp_path / "pack.restart").write_text("\n".join(lines) + "\n")
    p = load(MercurySource, tmp_path, data="pack.data")     # finds pack.restart beside it
    assert p.provenance["walls_from"] == "the wall definitions of pack.restart"
    np.testing.assert_allclose(p.walls[0].point[1], 0.49)     # not the contacts' 0.5
    np.testing.assert_allclose(p.walls[0].normal, [0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(p.walls[1].point[0], 0.0)
    np.testing.assert_allclose(p.walls[1].normal, [1.0, 0.0], atol=1e-12)
    (tmp_path / "pack.restart").unlink()
    q = load(MercurySource, tmp_path, data="pack.data")
    assert "mean contact point" in q.provenance["walls_from"]
    np.testing.assert_allclose(q.walls[0].point[1], 0.5)


def test_the_report_says_how_the_packing_was_read():
    import json

    p = load(LammpsDumpSource, ENG / "lammps3d", atoms="pour3d.atoms", contacts="pour3d.pairs",
             columns=COLS, slab=[0.0, 1.0])
    s = json.loads(json.dumps(p.summary()))
    assert s["slab"]["slab"] == [0.0, 1.0] and s["planarity"]["planar"] is False
    assert s["planarity"]["spread_in_mean_radii"] > 10
    m = load(LammpsDumpSource, ENG / "molecule", atoms="mol.atoms", contacts="mol.pairs",
             columns=COLS).summary()
    assert m["clumps"]["bodies"] == 60 and m["planarity"]["planar"] is True


def test_a_3d_dump_with_a_floor_wall_is_refused_as_3d_not_for_its_floor(tmp_path):
    cols, a = raw_dump(ENG / "lammps3d" / "pour3d.atoms")
    low = a[a[:, 4] < 0.6]
    head = (ENG / "lammps3d" / "pour3d.atoms").read_text().splitlines()[:8]
    head[3] = str(len(low))
    rows = [f"{int(r[0])} 1 0 0 10 {r[2]:g} {r[3]:g} 0 1" for r in low]
    (tmp_path / "floor.walls").write_text("\n".join(
        head + ["ITEM: ATOMS id " + " ".join(f"f_zlower[{k}]" for k in range(1, 9))] + rows)
        + "\n")
    for name in ("pour3d.atoms", "pour3d.pairs"):
        (tmp_path / name).write_text((ENG / "lammps3d" / name).read_text())
    with pytest.raises(PackingError, match="a 3D packing, not read as 2D"):
        load(LammpsDumpSource, tmp_path, atoms="pour3d.atoms", contacts="pour3d.pairs",
             walls="floor.walls", columns=COLS)
