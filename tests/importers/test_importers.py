"""DEM file importers: lammps-dump and table (mercury, meshio, auto: test_other_formats.py).

Expected values come from the data files' known content (the hand-written small packing under
tests/data/small, mercury/, meshio/, whose numbers are repeated here) or from physics (the
LAMMPS packing under tests/data/lammps is settled under gravity, so contact forces balance each
grain's weight). Malformed inputs are written to tmp_path and must fail with a PackingError
naming the file, the line and what was expected.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError
from stressgeo_plugins.sources.lammps import LammpsDumpSource
from stressgeo_plugins.sources.mercury import MercurySource
from stressgeo_plugins.sources.table import TableSource

from workbench import Context, PackingSource
from workbench.errors import PackingError
from workbench.grains.packing import Packing

DATA = Path(__file__).resolve().parents[1] / "data"
SMALL = DATA / "small"
LMP = DATA / "lammps"
MERCURY = DATA / "mercury"

# the small packing of tests/data/small (pack.atoms frame 100 = grains.csv), by atom id 1..4
SMALL_CENTERS = np.array([[1.0, 1.0], [2.0, 1.0], [1.5, 1.866], [3.2, 3.0]])
SMALL_RADII = np.array([0.5, 0.5, 0.5, 0.4])
# force on the first grain of each pair (grain indices), from pack.contacts: fx = c_2[1] + c_2[4]
SMALL_FORCES = {(0, 1): (-1.0, 0.25), (0, 2): (-0.5, -0.6428), (1, 2): (0.4, -0.6928)}
SMALL_COLUMNS = {"id1": "c_1[1]", "id2": "c_1[2]", "fx": ["c_2[1]", "c_2[4]"],
                 "fy": ["c_2[2]", "c_2[5]"]}
LMP_COLUMNS = {"id1": "c_ids[1]", "id2": "c_ids[2]", "fx": ["c_frc[1]", "c_frc[4]"],
               "fy": ["c_frc[2]", "c_frc[5]"]}


def load(source: type[PackingSource], folder: Path, **params) -> Packing:
    return source().load(source.Params.model_validate(params), Context(folder))


def oriented(p: Packing) -> dict[tuple[int, int], np.ndarray]:
    """Contact -> force on the lower-index grain (wall contacts keyed (grain, wall))."""
    out = {}
    for (i, j), f in zip(p.contacts, p.forces, strict=True):
        if j >= 0 and j < i:
            out[(int(j), int(i))] = -f
        else:
            out[(int(i), int(j))] = f
    return out


def assert_same_packing(a: Packing, b: Packing, rtol: float = 1e-12) -> None:
    np.testing.assert_allclose(a.centers, b.centers, rtol=rtol, atol=1e-12)
    np.testing.assert_allclose(a.radii, b.radii, rtol=rtol)
    fa, fb = oriented(a), oriented(b)
    assert set(fa) == set(fb)
    for key, f in fa.items():
        np.testing.assert_allclose(f, fb[key], rtol=1e-9, atol=1e-12, err_msg=str(key))


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def raises(match: str):
    return pytest.raises(PackingError, match=match)


# --------------------------------------------------------------------------- lammps-dump

ATOMS_HEAD = """ITEM: TIMESTEP
0
ITEM: NUMBER OF ATOMS
{n}
ITEM: BOX BOUNDS pp ff pp
0 4
0 4
-0.5 0.5
ITEM: ATOMS id type x y z radius
"""
ATOM_LINES = "1 1 1.0 1.0 0 0.5\n2 1 2.0 1.0 0 0.5\n3 1 1.5 1.866 0 0.5\n"
LOCAL = """ITEM: TIMESTEP
0
ITEM: NUMBER OF ENTRIES
2
ITEM: BOX BOUNDS pp ff pp
0 4
0 4
-0.5 0.5
ITEM: ENTRIES id1 id2 fx fy
1 2 -1.0 0.0
{row}
"""


def test_lammps_last_frame_with_contacts_and_summed_force_columns():
    p = load(LammpsDumpSource, SMALL, atoms="pack.atoms", contacts="pack.contacts",
             columns=SMALL_COLUMNS)
    # frame 100 lists the atoms in the order 3 1 4 2; grains are in id order
    np.testing.assert_allclose(p.centers, SMALL_CENTERS)
    np.testing.assert_allclose(p.radii, SMALL_RADII)
    assert p.box == (0.0, 0.0, 4.0, 4.0) and p.periodic == (True, False)
    assert p.provenance["timestep"] == 100 and p.provenance["frame"] == 1
    assert p.provenance["frame_line"] == 14
    assert list(p.provenance["ids"]) == [1, 2, 3, 4]
    got = oriented(p)
    assert set(got) == set(SMALL_FORCES)
    for key, f in SMALL_FORCES.items():
        np.testing.assert_allclose(got[key], f, err_msg=str(key))
    assert p.normals is None and p.contact_points is None


def test_lammps_first_frame_matches_local_frame_by_timestep():
    p = load(LammpsDumpSource, SMALL, atoms="pack.atoms", contacts="pack.contacts", frame=0,
             columns=SMALL_COLUMNS)
    np.testing.assert_allclose(p.centers[:, 1], [1.5, 1.5, 2.5, 3.5])
    assert p.contacts.tolist() == [[0, 1]]
    np.testing.assert_allclose(p.forces, [[-1.0, 0.0]])


def test_lammps_negated_columns_give_normals_and_points(tmp_path):
    atoms = write(tmp_path, "a.dump", ATOMS_HEAD.format(n=3) + ATOM_LINES)
    write(tmp_path, "c.dump", LOCAL.replace("id1 id2 fx fy", "id1 id2 fx fy dx dy")
          .replace("1 2 -1.0 0.0", "1 2 -1.0 0.0 -1.0 0.0").format(row="2 3 0.4 -0.7 0.5 -0.866"))
    cols = {"nx": "-dx", "ny": "-dy"}       # pair/local dx = x1 - x2 points from 2 to 1
    p = load(LammpsDumpSource, tmp_path, atoms=atoms.name, contacts="c.dump", columns=cols)
    np.testing.assert_allclose(p.normals[0], [1.0, 0.0])
    np.testing.assert_allclose(p.normals[1], np.array([-0.5, 0.866]) / np.hypot(0.5, 0.866))


def test_lammps_diameter_column_is_halved(tmp_path):
    text = (ATOMS_HEAD.format(n=3) + ATOM_LINES).replace("z radius", "z diameter")
    write(tmp_path, "a.dump", text)
    p = load(LammpsDumpSource, tmp_path, atoms="a.dump")
    np.testing.assert_allclose(p.radii, [0.25, 0.25, 0.25])
    assert p.contacts is None


@pytest.mark.parametrize("text, frame, radius, match", [
    ("TIMESTEP\n0\n", -1, "radius", r"a\.dump: line 1: expected 'ITEM: TIMESTEP'"),
    (ATOMS_HEAD.format(n=3).replace("ITEM: NUMBER OF ATOMS", "ITEM: NUMBER ATOMS") + ATOM_LINES,
     -1, "radius", r"line 3: expected 'ITEM: NUMBER OF ATOMS' or 'ITEM: NUMBER OF ENTRIES'"),
    (ATOMS_HEAD.format(n=3).replace("BOX BOUNDS pp ff pp", "BOX BOUNDS") + ATOM_LINES,
     -1, "radius", r"line 5: expected three boundary flags"),
    (ATOMS_HEAD.format(n=3).replace("0 4\n0 4", "0 4\n0") + ATOM_LINES,
     -1, "radius", r"line 7: expected 2 numbers \(lo hi\) for the y box bounds"),
    (ATOMS_HEAD.format(n=3).replace("ITEM: ATOMS id type x y z radius", "ITEM: ATOMS") +
     ATOM_LINES, -1, "radius", r"line 9: 'ITEM: ATOMS' has no column names"),
    (ATOMS_HEAD.format(n=3) + "1 1 1.0 1.0 0 0.5\n2 1 2.0 1.0 0\n3 1 1.5 1.866 0 0.5\n",
     -1, "radius", r"line 11: expected 6 columns in this atom line \(id type x y z radius\), "
                   "found 5"),
    (ATOMS_HEAD.format(n=3) + "1 1 1.0 1.0 0 0.5\n2 1 2.0 1.0 0 0.5\n3 1 abc 1.866 0 0.5\n",
     -1, "radius", r"line 12: non-numeric value 'abc' in column 'x'"),
    (ATOMS_HEAD.format(n=4) + ATOM_LINES, -1, "radius",
     r"line 12: file ends after 3 data lines, but the frame at line 1 declares 4 atoms"),
    (ATOMS_HEAD.format(n=4) + ATOM_LINES + ATOMS_HEAD.format(n=3) + ATOM_LINES, -1, "radius",
     r"line 14: expected 'ITEM: TIMESTEP' at the start of a frame, found '0' \(the frame at "
     r"line 1 declares 4 atoms"),
    (ATOMS_HEAD.format(n=15) + ATOM_LINES + ATOMS_HEAD.format(n=3) + ATOM_LINES, 0, "radius",
     r"line 13: atoms count mismatch: the frame at line 1 declares 15 atoms but "
     r"'ITEM: TIMESTEP' follows after 3"),
    (ATOMS_HEAD.format(n=3) + ATOM_LINES, -1, "rad",
     r"line 9: unknown column name 'rad' for the radius \(radius_column\); 'ITEM: ATOMS' has: "
     r"id, type, x, y, z, radius"),
    (ATOMS_HEAD.format(n=3) + ATOM_LINES + ATOMS_HEAD.format(n=3) + ATOM_LINES, 2, "radius",
     r"a\.dump: frame 2 is out of range: the file has 2 frames \(timesteps 0 at line 1, 0 at "
     r"line 13\); expected frame in -2\.\.1"),
    (ATOMS_HEAD.format(n=3) + "1 1 1.0 1.0 0 0.5\n2 1 2.0 1.0 0 0.5\n1 1 1.5 1.866 0 0.5\n",
     -1, "radius", r"line 12: atom id 1 appears twice \(first on line 10\)"),
    (ATOMS_HEAD.format(n=3).replace("pp ff pp", "xy xz yz pp ff pp").replace(
        "0 4\n0 4", "0 4 0.5\n0 4 0").replace("-0.5 0.5", "-0.5 0.5 0") + ATOM_LINES,
     -1, "radius", r"line 5: a tilt xy = 0\.5 needs a periodic y axis, found boundary flags "
     r"'pp ff pp'"),
])
def test_lammps_malformed_atom_dumps(tmp_path, text, frame, radius, match):
    write(tmp_path, "a.dump", text)
    with raises(match):
        load(LammpsDumpSource, tmp_path, atoms="a.dump", frame=frame, radius_column=radius)


@pytest.mark.parametrize("local, columns, match", [
    (LOCAL.format(row="2 9 0.4 -0.7"), None,
     r"c\.dump: line 11: this contact entry names grain id 9, which is not in the grain file "
     r"\(ids 1\.\.3\)"),
    (LOCAL.format(row="2 3 0.4"), None,
     r"c\.dump: line 11: expected 4 columns in this entry line \(id1 id2 fx fy\), found 3"),
    (LOCAL.format(row="2 3 0.4 -0.7").replace("id1 id2", "a b"), None,
     r"c\.dump: line 9: which column is id1\? none of id1, patom1, atom1 is in 'ITEM: ENTRIES' "
     r"\(a, b, fx, fy\)"),
    (LOCAL.format(row="2 3 0.4 -0.7"), {"fx": "c_9[1]", "fy": "fy"},
     r"c\.dump: line 9: unknown column name 'c_9\[1\]' for fx; 'ITEM: ENTRIES' has: id1, id2, "
     r"fx, fy"),
    (LOCAL.format(row="2 3 0.4 -0.7"), {"cx": "fx"}, r"c\.dump: \[packing.columns\] gives cx "
     "without cy"),
    (LOCAL.format(row="2 3 0.4 -0.7").replace("TIMESTEP\n0", "TIMESTEP\n500"), None,
     r"c\.dump: no frame with timestep 0 \(the atom frame's\); the local dump has timesteps 500"),
    (LOCAL.format(row="2 3.5 0.4 -0.7"), None,
     r"c\.dump: line 11: column 'id2' must hold integer ids \(below 2\^53 in magnitude\), "
     r"found 3\.5"),
    (ATOMS_HEAD.format(n=3) + ATOM_LINES, None, r"c\.dump: line 3: this is an atom dump"),
])
def test_lammps_malformed_local_dumps(tmp_path, local, columns, match):
    write(tmp_path, "a.dump", ATOMS_HEAD.format(n=3) + ATOM_LINES)
    write(tmp_path, "c.dump", local)
    with raises(match):
        load(LammpsDumpSource, tmp_path, atoms="a.dump", contacts="c.dump", columns=columns)


def test_lammps_local_dump_named_as_atoms_is_explained():
    with raises(r"pack\.contacts: line 3: this is a local dump .*name it as contacts = "):
        load(LammpsDumpSource, SMALL, atoms="pack.contacts")


def test_lammps_params_are_strict():
    with pytest.raises(ValidationError, match="extra_forbidden|Extra inputs"):
        LammpsDumpSource.Params.model_validate({"atoms": "a", "framee": 1})
    with pytest.raises(ValidationError, match="Extra inputs"):
        LammpsDumpSource.Params.model_validate({"atoms": "a", "columns": {"idx": "c_1[1]"}})


def test_lammps_real_dump_is_a_settled_packing():
    """tests/data/lammps: 320 disks settled by LAMMPS (in.pack2d); contacts balance weights."""
    p = load(LammpsDumpSource, LMP, atoms="pack2d.atoms", contacts="pack2d.contacts",
             columns=LMP_COLUMNS)
    assert p.n_grains == 320 and len(p.contacts) == 545
    assert p.provenance["timestep"] == 40000
    assert p.box == (0.0, 0.0, 20.0, 40.0) and p.periodic == (True, False)
    # atom id 1 of the last frame, as written on line 339 of pack2d.atoms
    np.testing.assert_allclose(p.centers[0], [0.671267549, 0.418251586])
    assert p.radii[0] == pytest.approx(0.422453046)
    assert np.all((p.radii >= 0.4) & (p.radii <= 0.5))         # diameters 0.8-1.0
    # every listed pair touches (overlaps), across the periodic x boundary too
    d = p.centers[p.contacts[:, 1]] - p.centers[p.contacts[:, 0]]
    d[:, 0] -= 20.0 * np.round(d[:, 0] / 20.0)
    gap = np.hypot(d[:, 0], d[:, 1]) - p.radii[p.contacts].sum(axis=1)
    assert np.all(gap < 0) and np.all(gap > -0.05)     # overlaps are small (kn = 2000)
    # static equilibrium of the grains off the floor (floor forces are not in the local dump):
    # sum of contact forces (normal + tangential, on i; opposite on j) = m g upwards
    lines = (LMP / "pack2d.atoms").read_text().splitlines()[338:338 + 320]
    mass = np.array([float(ln.split()[5]) for ln in lines])
    total = np.zeros((p.n_grains, 2))
    np.add.at(total, p.contacts[:, 0], p.forces)
    np.add.at(total, p.contacts[:, 1], -p.forces)
    total[:, 1] -= mass * 1.0
    off_floor = p.centers[:, 1] - p.radii > 0.01
    assert off_floor.sum() == 300
    assert np.max(np.hypot(*total[off_floor].T) / mass[off_floor]) < 2e-3
    # the normal part alone does not balance (the tangential columns matter)
    normal_only = load(LammpsDumpSource, LMP, atoms="pack2d.atoms", contacts="pack2d.contacts",
                       columns={**LMP_COLUMNS, "fx": "c_frc[1]", "fy": "c_frc[2]"})
    total[:] = 0.0
    np.add.at(total, normal_only.contacts[:, 0], normal_only.forces)
    np.add.at(total, normal_only.contacts[:, 1], -normal_only.forces)
    total[:, 1] -= mass
    assert np.max(np.hypot(*total[off_floor].T) / mass[off_floor]) > 1.0


def test_lammps_real_dump_first_frame():
    p = load(LammpsDumpSource, LMP, atoms="pack2d.atoms", frame=0)
    assert p.provenance["timestep"] == 35000 and p.contacts is None
    np.testing.assert_allclose(p.centers[0], [0.671304231, 0.418257326])


# --------------------------------------------------------------------------- equivalence

def test_lammps_pair_and_table_pair_give_the_same_small_packing():
    a = load(LammpsDumpSource, SMALL, atoms="pack.atoms", contacts="pack.contacts",
             columns=SMALL_COLUMNS)
    b = load(TableSource, SMALL, grains="grains.csv", contacts="contacts.csv")
    assert_same_packing(a, b)
    assert list(b.provenance["ids"]) == [1, 2, 3, 4]


def test_lammps_pair_and_table_pair_give_the_same_real_packing():
    """pack2d_grains.txt / pack2d_contacts.csv were written from the dumps by make_data.py."""
    a = load(LammpsDumpSource, LMP, atoms="pack2d.atoms", contacts="pack2d.contacts",
             columns=LMP_COLUMNS)
    b = load(TableSource, LMP, grains="pack2d_grains.txt", contacts="pack2d_contacts.csv",
             index_base=1, box=[0, 0, 20, 40], periodic=[True, False])
    assert_same_packing(a, b)
    assert a.box == b.box and a.periodic == b.periodic
    # the table lists every other contact reversed; the importers still agree pair by pair
    assert (b.contacts[:, 0] > b.contacts[:, 1]).sum() > 200


def test_imported_packings_give_the_same_network_and_satisfy_euler():
    from workbench.grains import network
    a = load(LammpsDumpSource, LMP, atoms="pack2d.atoms", contacts="pack2d.contacts",
             columns=LMP_COLUMNS)
    b = load(TableSource, LMP, grains="pack2d_grains.txt", contacts="pack2d_contacts.csv",
             index_base=1, box=[0, 0, 20, 40], periodic=[True, False])
    geo = load(LammpsDumpSource, LMP, atoms="pack2d.atoms")        # contacts from overlaps
    sa, sb, sg = (network.build_network(p).summary() for p in (a, b, geo))
    keys = ("N", "N_RG", "N_C", "N_L", "z_mean", "loop_size_histogram")
    assert {k: sa[k] for k in keys} == {k: sb[k] for k in keys} == {k: sg[k] for k in keys}
    assert sa["euler_ok"] and sa["N_C"] == sa["N_L"] + sa["N_RG"]       # periodic in x
    assert sa["crossings"]["found"] == 0
    m = network.build_network(load(MercurySource, MERCURY, data="pack.data")).summary()
    assert m["euler_ok"] and m["N_C_wall"] == 3


# --------------------------------------------------------------------------- table

def test_table_whitespace_pegs_style_fn_ft_and_duplicates(tmp_path):
    write(tmp_path, "centres.txt", "# x y r\n0 0 1\n2 0 1\n\n1 1.7320508 1\n")
    write(tmp_path, "adj.txt", "i j fn ft\n1 2 2.0 0\n2 3 1.0 0.5\n2 1 2.0 0\n")
    p = load(TableSource, tmp_path, grains="centres.txt", contacts="adj.txt", index_base=1)
    np.testing.assert_allclose(p.centers, [[0, 0], [2, 0], [1, 1.7320508]])
    assert p.contacts.tolist() == [[0, 1], [1, 2]]            # "2 1" repeats "1 2"
    np.testing.assert_allclose(p.forces[0], [-2.0, 0.0])      # fn > 0 pushes 1 away from 2
    n = np.array([-0.5, 0.8660254])                            # from grain 2 towards grain 3
    t = np.array([-n[1], n[0]])
    np.testing.assert_allclose(p.forces[1], -1.0 * n + 0.5 * t, atol=1e-7)


def test_table_wall_contacts_negative_ids_either_column(tmp_path):
    write(tmp_path, "g.csv", "x,y,d\n1.0,0.5,1.0\n2.0,0.5,1.0\n")
    write(tmp_path, "c.csv", "i,j,fx,fy,nx,ny\n0,1,-1,0,1,0\n0,-1,0,2.5,0,-1\n-1,1,0,-3,0,1\n")
    p = load(TableSource, tmp_path, grains="g.csv", contacts="c.csv",
             walls=[{"name": "floor", "point": [0.0, 0.0], "normal": [0.0, 1.0]}])
    np.testing.assert_allclose(p.radii, [0.5, 0.5])
    assert p.contacts.tolist() == [[0, 1], [0, -1], [1, -1]]
    np.testing.assert_allclose(p.forces, [[-1, 0], [0, 2.5], [0, 3]])
    np.testing.assert_allclose(p.normals, [[1, 0], [0, -1], [0, -1]])
    assert p.walls[0].name == "floor"


def test_table_columns_by_index_without_header(tmp_path):
    write(tmp_path, "g.txt", "7 0.0 0.0 0.5\n9 1.0 0.0 0.5\n")
    write(tmp_path, "c.txt", "9 7 0.3 0.1\n")
    p = load(TableSource, tmp_path, grains="g.txt", contacts="c.txt",
             grain_columns={"id": 0, "x": 1, "y": 2, "r": 3},
             contact_columns={"i": 0, "j": 1, "fx": 2, "fy": 3})
    assert list(p.provenance["ids"]) == [7, 9]
    assert p.contacts.tolist() == [[1, 0]]
    np.testing.assert_allclose(p.forces, [[0.3, 0.1]])


@pytest.mark.parametrize("grains, contacts, extra, match", [
    ("x,y,r\n0,0,1\n2,0\n", None, {}, r"g\.csv: line 3: expected 3 columns in this grain line "
                                      r"\(x y r\), found 2"),
    ("x,y,r\n0,0,1\n2,zero,1\n", None, {}, r"g\.csv: line 3: non-numeric value 'zero' in column "
                                           "'y'"),
    ("x,y,r\n0,0,1\n", None, {"grain_columns": {"r": "rr"}},
     r"g\.csv: line 1: unknown column name 'rr' for r; the header has: x, y, r"),
    ("0 0 1\n", None, {"grain_columns": {"x": 0, "y": 1, "r": 5}},
     r"g\.csv: column index 5 for r is outside 0\.\.2"),
    ("0 0 1\n", None, {"grain_columns": {"x": "x", "y": 1, "r": 2}},
     r"g\.csv: column 'x' for x is named, but the file has no header line"),
    ("id,x,y,r\n1,0,0,1\n1,2,0,1\n", None, {},
     r"g\.csv: line 3: grain id 1 appears twice \(first on line 2\)"),
    ("x,y,r\n0,0,1\n2,0,1\n", "i,j\n0,1\n1,7\n", {},
     r"c\.csv: line 3: this contact names grain id 7, which is not in the grain file "
     r"\(ids 0\.\.1\)"),
    ("x,y,r\n0,0,1\n2,0,1\n", "i,j\n0,1\n1,2\n", {"index_base": 1},
     r"c\.csv: line 2: this contact names grain id 0"),
    ("x,y,r\n0,0,1\n2,0,1\n", "i,j,fn\n0,-1,1.0\n", {},
     r"c\.csv: line 2: a wall contact with fn needs its normal"),
    ("x,y,r\n0,0,1\n2,0,1\n", "i,j,fx\n0,1,1.0\n", {},
     r"c\.csv: column fx is given without fy"),
    ("# only comments\n", None, {}, r"g\.csv: line 1: no grain lines"),
])
def test_table_malformed(tmp_path, grains, contacts, extra, match):
    write(tmp_path, "g.csv", grains)
    if contacts is not None:
        write(tmp_path, "c.csv", contacts)
    with raises(match):
        load(TableSource, tmp_path, grains="g.csv",
             contacts="c.csv" if contacts is not None else None, **extra)


# --------------------------------------------------------------------------- mercury


# --------------------------------------------------------------------------- slow: regenerate

def lammps_executable() -> str:
    """The `lmp` of the dem extra; the slow tests fail without it rather than skip."""
    lmp = shutil.which("lmp") or str(Path(sys.executable).with_name("lmp"))
    if not Path(lmp).exists():
        pytest.fail("LAMMPS (lmp) is not installed: pip install -e '.[dem]'")
    return lmp


@pytest.mark.slow
def test_regenerate_lammps_data(tmp_path):
    """Re-run in.pack2d with LAMMPS (needs `pip install 'lammps[mpi]'`) and check the output."""
    lammps_executable()  # make_data finds lmp the same way
    sys.path.insert(0, str(LMP))
    try:
        import make_data
    finally:
        sys.path.pop(0)
    make_data.main(tmp_path)
    a = load(LammpsDumpSource, tmp_path, atoms="pack2d.atoms", contacts="pack2d.contacts",
             columns=LMP_COLUMNS)
    b = load(TableSource, tmp_path, grains="pack2d_grains.txt", contacts="pack2d_contacts.csv",
             index_base=1)
    assert a.n_grains == 320 and 450 < len(a.contacts) < 650
    assert_same_packing(a, b)
    for name in ("pack2d.atoms", "pack2d.contacts", "pack2d_grains.txt", "pack2d_contacts.csv"):
        assert (tmp_path / name).stat().st_size < 50_000


# --------------------------------------------------------------------------- case files

CASE = """[case]
name = "imported"
[domain]
shape = "rectangle"
bounds = [0.0, 0.0, 4.0, 4.0]
[fabric]
estimator = "expression"
Fxx = "1"
Fyy = "1"
[loading]
kind = "uniform"
[loading.stress]
xx = 0.0
yy = -1.0
xy = 0.0
[packing]
source = "lammps-dump"
atoms = "data/pack.atoms"          # relative to the case file
contacts = "data/pack.contacts"
frame = -1
[packing.columns]
id1 = "c_1[1]"
id2 = "c_1[2]"
fx = ["c_2[1]", "c_2[4]"]
fy = ["c_2[2]", "c_2[5]"]
{extra}
"""


def test_case_file_contract_loads_relative_to_the_case(tmp_path):
    from workbench import load_case
    from workbench.errors import CaseError

    shutil.copytree(SMALL, tmp_path / "data")
    (tmp_path / "case.toml").write_text(CASE.format(extra=""))
    case = load_case(tmp_path / "case.toml")
    p = LammpsDumpSource().load(case.params["packing"], Context(case.base_dir))
    got = oriented(p)
    for key, f in SMALL_FORCES.items():
        np.testing.assert_allclose(got[key], f)
    (tmp_path / "bad.toml").write_text(CASE.format(extra='nz = "c_2[3]"'))
    with pytest.raises(CaseError, match=r"\[packing.columns\] nz: unknown key"):
        load_case(tmp_path / "bad.toml")


@pytest.mark.slow
def test_regenerate_periodic_lammps_packing(tmp_path):
    """Re-run tests/data/lammps-periodic/in.periodic (about a minute): LAMMPS is
    deterministic on one process, so the dumps come out byte for byte as committed."""
    lmp = lammps_executable()
    src = LMP.parent / "lammps-periodic"
    shutil.copy(src / "in.periodic", tmp_path / "in.periodic")
    subprocess.run([lmp, "-in", "in.periodic", "-log", "none", "-screen", "none"],
                   cwd=tmp_path, check=True)
    for name in ("pack.atoms", "pack.contacts"):
        assert (tmp_path / name).read_bytes() == (src / name).read_bytes(), name
