"""DEM output as LAMMPS writes it: its own pour example, LAMMPS data files, the contact rule.

tests/data/lammps-pour holds LAMMPS's examples/pour/in.pour.2d run with added dumps (the slow
test regenerates it). Expected values are counted here from the raw files with plain text
processing and a KD-tree overlap test, independently of the importers: a real contact is a
pair of disks that overlap. The slow tests run the engines: LAMMPS (the dem extra) on its pour
and on tests/data/engines' 3D, sticky and rigid-molecule pours (byte for byte), LIGGGHTS 3.8.0
and YADE 2023.02a (Debian's packages: apt-get install -y liggghts yade; skipped, saying so,
without them) on the recipes of docs/importers.md, each read back and checked against counts
from the raw files. The other engines' formats are tested in test_engine_formats.py and
test_real_engine_files.py.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree
from stressgeo_plugins.sources.lammps import LammpsDumpSource
from stressgeo_plugins.sources.lammps_data import LammpsDataSource
from stressgeo_plugins.sources.liggghts import LiggghtsSource
from stressgeo_plugins.sources.meshio_points import MeshioSource
from stressgeo_plugins.sources.yade import YadeSource

from tests.importers.test_importers import lammps_executable
from workbench import Context
from workbench.errors import PackingError
from workbench.grains.contact_filter import real_contacts
from workbench.grains.network import build_network
from workbench.grains.packing import Packing

DATA = Path(__file__).resolve().parents[1] / "data"
POUR = DATA / "lammps-pour"
ENG = DATA / "engines"
COLUMNS = {"id1": "c_pid[1]", "id2": "c_pid[2]", "fx": ["c_pl[2]", "c_pl[5]"],
           "fy": ["c_pl[3]", "c_pl[6]"]}


def load(source, base: Path, **params) -> Packing:
    return source().load(source.Params.model_validate(params), Context(base))


def raises(pattern: str):
    return pytest.raises(PackingError, match=pattern)


def write(tmp: Path, name: str, text: str) -> Path:
    p = tmp / name
    p.write_text(text)
    return p


def raw_frame(path: Path, step: int) -> tuple[list[str], np.ndarray]:
    """Column names and rows of the frame at ``step`` of a LAMMPS dump (plain parsing)."""
    lines = path.read_text().splitlines()
    k = next(i for i in range(len(lines)) if lines[i] == "ITEM: TIMESTEP"
             and int(lines[i + 1]) == step)
    n = int(lines[k + 3])
    cols = lines[k + 8].split()[2:]
    return cols, np.array([[float(v) for v in ln.split()] for ln in lines[k + 9:k + 9 + n]])


def overlaps(step: int = 25000) -> tuple[np.ndarray, np.ndarray, set, set]:
    """Atom ids, (x, y, r) rows of the custom dump, overlapping id pairs and the ids of atoms
    overlapping each wall, counted from the raw dump alone."""
    _, a = raw_frame(POUR / "pour.xyr", step)
    ids, xyr = a[:, 0].astype(int), a[:, 2:5]
    pairs = cKDTree(xyr[:, :2]).query_pairs(2 * xyr[:, 2].max(), output_type="ndarray")
    d = np.hypot(*(xyr[pairs[:, 0], :2] - xyr[pairs[:, 1], :2]).T)
    touch = pairs[d < xyr[pairs[:, 0], 2] + xyr[pairs[:, 1], 2]]
    pair_set = {tuple(sorted((int(ids[i]), int(ids[j])))) for i, j in touch}
    x, y, r = xyr.T
    walls = {("x", 0): set(ids[x - r < 0]), ("x", 100): set(ids[x + r > 100]),
             ("y", 0): set(ids[y - r < 0])}
    return ids, xyr, pair_set, walls


def pour(**extra) -> Packing:
    return load(LammpsDumpSource, POUR, atoms="pour.atom", data_file="pour.data",
                contacts="pour.pairs", walls="pour.walls", columns=COLUMNS, **extra)


def id_pairs(p: Packing, keep: np.ndarray | None = None) -> set:
    ids = p.provenance["ids"]
    ij = p.contacts if keep is None else p.contacts[keep]
    ij = ij[ij[:, 1] >= 0]
    return {tuple(sorted((int(ids[i]), int(ids[j])))) for i, j in ij}


# --------------------------------------------------------------------------- the pour example

def test_pour_network_keeps_exactly_the_overlapping_pairs():
    """pair/local lists every neighbour pair; only the overlapping ones are contacts."""
    ids, xyr, touching, walls = overlaps()
    p = pour()
    _, raw = raw_frame(POUR / "pour.pairs", 25000)
    assert len(raw) == 2290 and len(touching) == 1451          # the skin pairs are 839
    keep, _ = real_contacts(p, None)
    assert id_pairs(p, keep) == touching
    grain = p.contacts[:, 1] >= 0
    assert int((~keep & grain).sum()) == len(raw) - len(touching)
    # wall contacts: the atoms that overlap each wall plane, counted from x, y, r
    names = {w.name: k for k, w in enumerate(p.walls)}
    assert set(names) == {"fix xwalls at x = 0", "fix xwalls at x = 100", "fix ywalls at y = 0"}
    for (axis, at), expect in walls.items():
        k = names[f"fix {axis}walls at {axis} = {at}"]
        got = {int(p.provenance["ids"][g]) for g in p.contacts[p.contacts[:, 1] == -1 - k, 0]}
        assert got == expect
    net = build_network(p)
    s = net.summary()
    assert s["dropped_entries"]["dropped"] == {"zero_force": 839, "duplicate": 0}
    assert s["dropped_entries"]["listed"] == 2290 + sum(map(len, walls.values()))
    # the coordination is that of the touching pairs: the same network as geometry finds
    geo = build_network(Packing(centers=p.centers, radii=p.radii, box=p.box,
                                walls=p.walls), tolerance=0.0)
    assert (net.N_C, len(net.wall_pairs), net.N_RG) == (geo.N_C, len(geo.wall_pairs), geo.N_RG)
    assert net.z_mean == pytest.approx(geo.z_mean, abs=1e-12)
    # listing every entry as a contact would have inflated z by the 839 skin pairs
    assert 2 * len(raw) / len(ids) > 2 * len(touching) / len(ids) + 1.5


def test_pour_dump_atom_scaled_positions_and_radii_from_the_data_file():
    _, xyr, _, _ = overlaps()
    p = pour()
    custom = load(LammpsDumpSource, POUR, atoms="pour.xyr")
    np.testing.assert_allclose(p.centers, custom.centers, atol=1e-4)   # xs ys are %g
    np.testing.assert_allclose(p.radii, custom.radii, rtol=1e-5)        # data file vs dump
    np.testing.assert_allclose(custom.centers, xyr[np.argsort(
        raw_frame(POUR / "pour.xyr", 25000)[1][:, 0])][:, :2])
    assert p.provenance["timestep"] == 25000 and p.provenance["empty_frames_skipped"] == 1


def test_pour_frames_skip_the_empty_first_frame_and_average_the_fabric():
    first = load(LammpsDumpSource, POUR, atoms="pour.xyr", frame=0)
    assert first.provenance["timestep"] == 12500 and first.provenance["frame"] == 0
    ts = pour(frames=[0, -1])
    assert ts.provenance["timesteps"] == [12500, 25000]
    assert [f.provenance["timestep"] for f in ts.provenance["frames"]] == [12500, 25000]
    from stressgeo_plugins.fabric.loop import GrainFabricParams, frame_networks, loop_field

    from workbench.grains.coarse_grain import make_kernel

    nets = frame_networks(ts, GrainFabricParams())
    k = make_kernel("gaussian", 6.0)
    pts = np.array([[30.0, 2.0], [50.0, 3.0], [70.0, 2.5]])
    pooled = loop_field(nets[-1], k, 40.0, frames=nets)
    assert pooled.time_average["timesteps"] == [12500, 25000]
    one = [loop_field(n, k, 40.0).values(pts) for n in nets]
    both = pooled.values(pts)
    # the pooled field is a positive-weight mix of the two frames' fields at every point
    lo, hi = np.minimum(*one), np.maximum(*one)
    assert np.all(both >= lo - 1e-12) and np.all(both <= hi + 1e-12)
    assert not np.allclose(both, one[0]) and not np.allclose(both, one[1])
    same = Packing(centers=nets[-1].packing.centers, radii=nets[-1].packing.radii,
                   contacts=nets[-1].packing.contacts, forces=nets[-1].packing.forces,
                   box=nets[-1].packing.box, walls=nets[-1].packing.walls)
    twice = frame_networks(Packing(**{**same.__dict__, "provenance": {
        "frames": (same, same)}}), GrainFabricParams())
    np.testing.assert_allclose(loop_field(twice[-1], k, 40.0, frames=twice).values(pts),
                               loop_field(twice[-1], k, 40.0).values(pts), rtol=1e-12)


def test_pour_radius_options_and_the_message_without_radius(tmp_path):
    one = load(LammpsDumpSource, POUR, atoms="pour.atom", radius=0.4)
    assert np.all(one.radii == 0.4)
    typed = load(LammpsDumpSource, POUR, atoms="pour.atom", type_radius={1: 0.3})
    assert np.all(typed.radii == 0.3)
    with raises(r"pour\.atom: line 1027: no radius: 'ITEM: ATOMS' has no radius or diameter "
                r"column \(id, type, xs, ys, zs\); give radius = R"):
        load(LammpsDumpSource, POUR, atoms="pour.atom")
    with raises(r"pour\.atom: line 1028: atom type 1 has no entry in type_radius"):
        load(LammpsDumpSource, POUR, atoms="pour.atom", type_radius={2: 0.3})
    with raises(r"give one of radius, type_radius, data_file, not radius and data_file"):
        load(LammpsDumpSource, POUR, atoms="pour.atom", radius=1.0, data_file="pour.data")
    lines = (POUR / "pour.data").read_text().splitlines()
    short = [ln for ln in lines if not ln.startswith("297 ")]
    write(tmp_path, "short.data", "\n".join(short).replace("1000 atoms", "999 atoms"))
    shutil.copy(POUR / "pour.atom", tmp_path)
    with raises(r"short\.data: atom id 297 of .*pour\.atom is not in this data file \(it has "
                r"999 atoms"):
        load(LammpsDumpSource, tmp_path, atoms="pour.atom", data_file="short.data")


PERIODIC = """ITEM: TIMESTEP
0
ITEM: NUMBER OF ATOMS
3
ITEM: BOX BOUNDS pp ff pp
0 10
0 5
-0.5 0.5
ITEM: ATOMS id type {cols}
1 1 {a}
2 1 {b}
3 2 {c}
"""


@pytest.mark.parametrize("cols, rows", [
    ("xu yu", ("12.5 1", "-0.5 2", "3 3")),
    ("xsu ysu", ("1.25 0.2", "-0.05 0.4", "0.3 0.6")),
    ("xs ys", ("0.25 0.2", "0.95 0.4", "0.3 0.6")),
    ("x y", ("2.5 1", "10.5 2", "3 3")),      # x a little outside the box between re-neighbourings
])
def test_positions_of_every_kind_are_wrapped_on_periodic_axes(tmp_path, cols, rows):
    write(tmp_path, "p.dump", PERIODIC.format(cols=cols, a=rows[0], b=rows[1], c=rows[2]))
    p = load(LammpsDumpSource, tmp_path, atoms="p.dump", type_radius={1: 0.5, 2: 0.25})
    expect = {"x y": [[2.5, 1], [0.5, 2], [3, 3]]}.get(cols, [[2.5, 1], [9.5, 2], [3, 3]])
    np.testing.assert_allclose(p.centers, expect, atol=1e-12)
    np.testing.assert_allclose(p.radii, [0.5, 0.5, 0.25])
    assert p.periodic == (True, False)


WALLS_HEAD = ("ITEM: TIMESTEP\n25000\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS ff fm pp\n"
              "0 100\n0 50\n-0.5 0.5\nITEM: ATOMS ")


@pytest.mark.parametrize("cols, row, match", [
    ("id f_w[1] f_w[2] f_w[3]", "14 1 0 1", r"w\.dump: line 9: fix 'w': columns f_w\[5\], "
     r"f_w\[6\] are missing"),
    ("id c_1", "14 1", r"w\.dump: line 9: no wall-contact columns: expected f_ID\[1\]"),
    ("f_w[1] f_w[2] f_w[3] f_w[5] f_w[6]", "1 0 1 1 0",
     r"w\.dump: line 9: the wall-contact dump needs an 'id' column"),
    ("id f_w[1] f_w[2] f_w[3] f_w[5] f_w[6]", "14 1 0 1 1.5 0",
     r"w\.dump: line 10: fix 'w': this contact point does not lie straight below"),
    ("id f_w[1] f_w[2] f_w[3] f_w[5] f_w[6]", "99999 1 0 1 1.1 0",
     r"w\.dump: line 10: this wall-contact line names grain id 99999"),
])
def test_malformed_wall_contact_dumps(tmp_path, cols, row, match):
    for name in ("pour.atom", "pour.data"):
        shutil.copy(POUR / name, tmp_path)
    write(tmp_path, "w.dump", WALLS_HEAD + cols + "\n" + row + "\n")
    with raises(match):
        load(LammpsDumpSource, tmp_path, atoms="pour.atom", data_file="pour.data",
             walls="w.dump")


# --------------------------------------------------------------------------- LAMMPS data file

def test_lammps_data_file_source_matches_the_custom_dump():
    d = load(LammpsDataSource, POUR, data="pour.data")
    c = load(LammpsDumpSource, POUR, atoms="pour.xyr")
    assert d.n_grains == 1000 and d.box == (0.0, 0.0, 100.0, 50.0)
    np.testing.assert_allclose(d.centers, c.centers, atol=1e-4)
    np.testing.assert_allclose(d.radii, c.radii, rtol=1e-5)
    assert build_network(d).summary()["contacts_from"] == "geometry"


DATA_OK = ("LAMMPS data file\n\n2 atoms\n1 atom types\n\n0 10 xlo xhi\n0 5 ylo yhi\n"
           "-0.5 0.5 zlo zhi\n\nAtoms # sphere\n\n1 1 1.0 1 2 2 0\n2 1 1.0 1 3 2 0\n")


@pytest.mark.parametrize("text, match", [
    ("", r"d\.data: line 1: empty file, expected a LAMMPS data file"),
    (DATA_OK.replace("2 atoms", "2 atomz"), r"d\.data: line 3: expected a header line such as "
     r"'1000 atoms'"),
    (DATA_OK.replace("2 atoms\n", ""), r"d\.data: line \d+: the header has no 'N atoms' line"),
    (DATA_OK.replace("0 5 ylo yhi\n", ""), r"d\.data: line \d+: the header has no 'ylo yhi'"),
    (DATA_OK.replace("# sphere", "# full"), r"d\.data: line 10: atom style 'full': only atom "
     r"style sphere"),
    (DATA_OK.replace("1 1 1.0 1 2 2 0\n", "1 1 1.0 2 2 0\n"), r"d\.data: line 12: expected 7 "
     r"columns \(atom-ID atom-type diameter density x y z\)"),
    (DATA_OK.replace("2 1 1.0 1 3 2 0\n", ""), r"d\.data: line 12: the 'Atoms' section has 1 "
     r"atom lines, but the header declares 2 atoms"),
    (DATA_OK.replace("2 1 1.0", "2 1 0.0"), r"d\.data: line 13: atom 2 has diameter 0\.0"),
    (DATA_OK.replace("2 1 1.0", "1 1 1.0"), r"d\.data: line 13: atom id 1 appears twice"),
    (DATA_OK.replace("\n\n2 atoms", "\n\n2 atoms\n0.5 0 0 xy xz yz"),
     r"d\.data: line 4: the box is tilted \(xy = 0\.5\), a sheared periodic cell: give "
     r"periodic = \[true, true\]"),
    (DATA_OK.replace("Atoms # sphere", "Velocities"), r"d\.data: line \d+: no 'Atoms' section"),
])
def test_malformed_lammps_data_files(tmp_path, text, match):
    write(tmp_path, "d.data", text)
    with raises(match):
        load(LammpsDataSource, tmp_path, data="d.data")


# --------------------------------------------------------------------------- slow: regenerate

@pytest.mark.slow
def test_regenerate_the_pour_example_with_lammps(tmp_path):
    """Run in.pour.2d: the files match the shipped ones, the added `contacts` keyword changes
    no trajectory, and the network of the regenerated data is the overlap network."""
    lmp = lammps_executable()
    shutil.copy(POUR / "in.pour.2d", tmp_path)
    subprocess.run([lmp, "-in", "in.pour.2d", "-log", "none", "-screen", "none"],
                   cwd=tmp_path, check=True)
    for name in ("pour.atom", "pour.xyr", "pour.pairs", "pour.walls"):
        assert (tmp_path / name).read_text() == (POUR / name).read_text(), name
    plain = tmp_path / "plain"
    plain.mkdir()
    text = (POUR / "in.pour.2d").read_text().replace(" contacts\t", "\t")
    text = "\n".join(ln for ln in text.splitlines() if "walls" not in ln or ln.startswith("fix"))
    (plain / "in.pour.2d").write_text(text.replace("variable\ttouch", "#"))
    subprocess.run([lmp, "-in", "in.pour.2d", "-log", "none", "-screen", "none"],
                   cwd=plain, check=True)
    assert (plain / "pour.xyr").read_text() == (tmp_path / "pour.xyr").read_text()
    p = load(LammpsDumpSource, tmp_path, atoms="pour.atom", data_file="pour.data",
             contacts="pour.pairs", walls="pour.walls", columns=COLUMNS)
    keep, _ = real_contacts(p, None)
    assert id_pairs(p, keep) == overlaps()[2]


# --------------------------------------------------------------------------- the contact rule

def test_contact_rule_without_forces_uses_the_gap_and_warns_of_forces_across_gaps():
    c = np.array([[0.0, 0.0], [1.0, 0.0], [2.5, 0.0], [2.5, 1.0005]])
    r = np.full(4, 0.5)
    ij = np.array([[0, 1], [1, 2], [2, 3]])
    p = Packing(centers=c, radii=r, contacts=ij)
    keep, info = real_contacts(p, None)               # gaps 0, 0.5, 0.0005 (of 1.0)
    assert keep.tolist() == [True, False, True] and info.dropped == {"gap": 1}
    assert info.warnings == ["1 of 3 contact entries without a force were dropped for a gap "
                             "above the tolerance; a list measured from images may need a "
                             "larger [fabric] gap_tolerance"]
    keep, info = real_contacts(p, None, gap_tolerance=1e-4)
    assert keep.tolist() == [True, False, False]
    f = np.array([[1.0, 0.0], [0.5, 0.0], [0.0, 0.0]])
    keep, info = real_contacts(Packing(centers=c, radii=r, contacts=ij, forces=f), None)
    assert keep.tolist() == [True, True, False] and info.dropped == {"zero_force": 1}
    assert info.gap_with_force == 1 and "carry a force although" in info.warnings[0]
    keep, info = real_contacts(Packing(centers=c, contacts=ij), None)
    assert keep.all() and info.unchecked == 3
    s = build_network(Packing(centers=c, radii=r, contacts=ij, forces=f),
                      min_contacts=1).summary()["dropped_entries"]
    assert s["dropped"] == {"zero_force": 1} and s["gap_with_force"] == 1 and s["warnings"]


@pytest.mark.parametrize("extra, match", [
    ({"frames": [1, 0]}, r"pour\.atom: frames = \[1, 0\]: the last frame \(0\) comes before the "
                         r"first \(1\)"),
    ({"frames": [0]}, r"pour\.atom: frames must be \[first, last\], got \[0\]"),
    ({"frames": [0, 1], "frame": 0}, r"pour\.atom: give frame = 0 or frames = \[0, 1\], not both"),
    ({"frame": 2}, r"pour\.atom: frame 2 is out of range: the file has 2 frames \(timesteps "
                   r"12500 at line 10, 25000 at line 1019\); expected frame in -2\.\.1"),
])
def test_frame_choices_out_of_range_are_refused(extra, match):
    with raises(match):
        pour(**extra)


def test_a_contacts_or_walls_dump_without_the_atom_frames_timestep_is_refused(tmp_path):
    for name in ("pour.atom", "pour.data"):
        shutil.copy(POUR / name, tmp_path)
    write(tmp_path, "w.dump", WALLS_HEAD.replace("25000", "24000") + "id f_w[1] f_w[2] f_w[3] "
          "f_w[5] f_w[6]\n14 1 0 1 1.1 0\n")
    with raises(r"w\.dump: no frame with timestep 25000 \(the atom frame's\); the wall-contact "
                r"dump has timesteps 24000"):
        load(LammpsDumpSource, tmp_path, atoms="pour.atom", data_file="pour.data",
             walls="w.dump")
    with raises(r"pour\.atom: line 3: this is an atom dump \(ITEM: NUMBER OF ATOMS\), expected "
                r"a local dump of contacts"):
        load(LammpsDumpSource, POUR, atoms="pour.xyr", contacts="pour.atom")


def test_both_grain_fabrics_report_the_time_average_of_a_frame_range():
    from stressgeo_plugins.fabric.contact import ContactEstimator
    from stressgeo_plugins.fabric.loop import LoopEstimator

    ts = pour(frames=[0, 1])
    pts = np.array([[40.0, 2.0], [60.0, 2.5]])
    for est in (LoopEstimator, ContactEstimator):
        field = est().estimate(est.Params(M=20.0), Context(POUR, packing_loader=lambda: ts))
        s = field.summary(pts)
        assert s["time_average"]["timesteps"] == [12500, 25000]
        assert s["time_average"]["frames"] == 2
        one = est().estimate(est.Params(M=20.0), Context(POUR, packing_loader=pour))
        assert "time_average" not in one.summary(pts)


# --------------------------------------------------------------------------- slow: the engines

def engine(name: str) -> str:
    """The engine's executable (Debian's package of that name), or a skip that says so."""
    exe = shutil.which(name)
    if exe is None:
        pytest.skip(f"{name} is not installed (Debian: apt-get install -y liggghts yade)")
    return exe


def raw_rows(path: Path, skip: int = 9) -> np.ndarray:
    return np.loadtxt(path, skiprows=skip, ndmin=2, comments="#")


@pytest.mark.slow
@pytest.mark.parametrize("folder, script, outputs", [
    ("lammps3d", "in.pour3d", ("pour3d.atoms", "pour3d.pairs")),
    ("jkr", "in.jkr2d", ("jkr.atoms", "jkr.pairs", "jkr.walls")),
    ("molecule", "in.pour.molecule", ("mol.atoms", "mol.pairs", "mol.walls")),
])
def test_the_lammps_engine_files_regenerate_byte_for_byte(tmp_path, folder, script, outputs):
    """The 3D, sticky and rigid-molecule pours are what LAMMPS writes from their inputs."""
    lmp = lammps_executable()
    for f in (ENG / folder).iterdir():
        if f.name.startswith("in.") or f.suffix == ".vshape":
            shutil.copy(f, tmp_path)
    subprocess.run([lmp, "-in", script, "-log", "none", "-screen", "none"], cwd=tmp_path,
                   check=True)
    for name in outputs:
        assert (tmp_path / name).read_text() == (ENG / folder / name).read_text(), name


@pytest.mark.slow
def test_the_mercury_restarts_regenerate(tmp_path):
    lammps_executable()
    for name in ("make_restarts.py", "in.cell"):
        shutil.copy(ENG / "mercury" / name, tmp_path)
    env = {"PATH": f"{Path(sys.executable).parent}:/usr/bin:/bin"}
    subprocess.run([sys.executable, "make_restarts.py"], cwd=tmp_path, check=True, env=env)
    for name in ("square25.restart", "lees_edwards233.restart"):
        assert (tmp_path / name).read_text() == (ENG / "mercury" / name).read_text(), name


@pytest.mark.slow
def test_liggghts_runs_the_documented_recipe_and_its_files_read_back(tmp_path):
    """LIGGGHTS 3.8.0 on the monolayer recipe of docs/importers.md; grains, contacts and z
    counted from the raw dumps (pair/gran/local: pos 6, id 3, force 3)."""
    exe = engine("liggghts")
    shutil.copy(ENG / "liggghts2d" / "in.monolayer", tmp_path)
    subprocess.run([exe, "-in", "in.monolayer"], cwd=tmp_path, check=True,
                   capture_output=True)
    atoms, pairs = raw_rows(tmp_path / "monolayer.atoms"), raw_rows(tmp_path / "monolayer.pairs")
    touching = {tuple(sorted((int(a), int(b)))) for a, b, fx, fy in pairs[:, [6, 7, 9, 10]]
                if np.hypot(fx, fy) > 0}
    p = load(LiggghtsSource, tmp_path, atoms="monolayer.atoms", contacts="monolayer.pairs",
             pair_keywords=["pos", "id", "force"])
    keep, _ = real_contacts(p, None)
    assert p.n_grains == len(atoms) and p.provenance["planarity"]["planar"]
    assert id_pairs(p, keep) == touching and len(touching) > p.n_grains
    assert 2 * keep.sum() / p.n_grains == pytest.approx(2 * len(touching) / len(atoms))
    net = build_network(p)
    assert net.euler_ok and net.N_C <= len(touching)
    v = load(MeshioSource, tmp_path, file="monolayer.vtu")
    np.testing.assert_allclose(np.sort(v.radii), np.sort(atoms[:, 5]))
    assert sorted(v.provenance["ids"]) == sorted(atoms[:, 0].astype(int))


@pytest.mark.slow
def test_yade_runs_the_documented_export_and_its_files_read_back(tmp_path):
    """YADE 2023.02a on the 2D pile with the export of docs/importers.md; grains, contacts,
    wall contacts and z counted from the raw text files."""
    exe = engine("yade")
    shutil.copy(ENG / "yade2d" / "pile2d.py", tmp_path)
    subprocess.run([exe, "-n", "-x", "pile2d.py"], cwd=tmp_path, check=True,
                   capture_output=True)
    spheres = raw_rows(tmp_path / "pile2d.spheres", 0)
    ids = set(spheres[:, 0].astype(int))
    inter = raw_rows(tmp_path / "pile2d.interactions", 0)
    f = np.hypot(inter[:, 2], inter[:, 3])
    bearing = inter[f > 1e-12 * np.median(f[f > 0])]
    pp = {tuple(sorted((int(a), int(b)))) for a, b in bearing[:, :2]
          if int(a) in ids and int(b) in ids}
    pw = sum(1 for a, b in bearing[:, :2] if (int(a) in ids) != (int(b) in ids))
    p = load(YadeSource, tmp_path, spheres="pile2d.spheres", interactions="pile2d.interactions")
    keep, _ = real_contacts(p, None)
    assert p.n_grains == len(spheres) and p.provenance["planarity"]["planar"]
    assert id_pairs(p, keep) == pp and int((p.contacts[keep, 1] < 0).sum()) == pw
    assert (2 * len(pp) + pw) / len(spheres) == pytest.approx(
        (2 * int((p.contacts[keep, 1] >= 0).sum()) + pw) / p.n_grains)
    assert len(p.walls) == 3 and build_network(p).euler_ok
