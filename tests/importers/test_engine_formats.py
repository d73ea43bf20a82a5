"""LIGGGHTS, MercuryDPM, YADE and VTK files as those engines write them.

tests/data/engines/{liggghts,mercury,yade} hold files written from the last frame of LAMMPS's
pour example in the layouts of each engine's documentation and source (make_engine_files.py),
so that each importer must read the same grains, contacts and forces as lammps-dump reads from
the LAMMPS files; malformed variants must be refused with file, line and what was expected.
Files the engines wrote themselves are tested in test_real_engine_files.py and, by running
LIGGGHTS and YADE, in the slow tests of test_dem_engines.py.
"""

from __future__ import annotations

import shutil
import subprocess
import sys

import numpy as np
import pytest
from stressgeo_plugins.sources.auto import AutoSource
from stressgeo_plugins.sources.liggghts import LiggghtsSource
from stressgeo_plugins.sources.mercury import MercurySource
from stressgeo_plugins.sources.mercury_restart import MercuryRestartSource
from stressgeo_plugins.sources.meshio_points import MeshioSource
from stressgeo_plugins.sources.yade import YadeSource

from tests.importers.test_dem_engines import ENG, POUR, load, pour, raises, write
from workbench.grains.contact_filter import real_contacts
from workbench.grains.packing import Packing

# --------------------------------------------------------------------------- other engines

def reference() -> tuple[Packing, dict]:
    """lammps-dump's reading of the pour frame restricted to x < 30: {id pair: force}."""
    p = pour()
    ids = p.provenance["ids"]
    keep, _ = real_contacts(p, None)
    sub = {}
    for (i, j), f in zip(p.contacts[keep], p.forces[keep], strict=True):
        if j >= 0 and p.centers[i, 0] < 30 and p.centers[j, 0] < 30:
            sub[(int(ids[i]), int(ids[j]))] = tuple(f)
    return p, sub


def same_forces(got: dict, expect: dict) -> None:
    assert set(got) == set(expect)
    keys = sorted(expect)
    np.testing.assert_allclose([got[k] for k in keys], [expect[k] for k in keys], rtol=1e-9,
                               atol=1e-12)


def forces_by_ids(p: Packing, offset: int = 0) -> dict:
    ids = p.provenance["ids"] - offset
    return {(int(ids[i]), int(ids[j])): tuple(f)
            for (i, j), f in zip(p.contacts, p.forces, strict=True) if j >= 0}


def test_liggghts_dumps_give_the_lammps_contacts_and_wall_forces():
    ref, pairs = reference()
    p = load(LiggghtsSource, ENG / "liggghts", atoms="pour.liggghts", contacts="pairs.local",
             walls="walls.local")
    same_forces(forces_by_ids(p), pairs)
    sel = ref.centers[:, 0] < 30
    np.testing.assert_allclose(p.centers, ref.centers[sel], atol=1e-4)
    names = sorted(w.name for w in p.walls)
    assert names == ["liggghts mesh 0", "liggghts mesh 1"]
    floor = next(w for w in p.walls if w.name == "liggghts mesh 1")
    assert floor.normal == pytest.approx((0.0, 1.0)) and floor.point[1] == pytest.approx(0.0)
    wall = p.contacts[:, 1] < 0
    ref_wall = (ref.contacts[:, 1] < 0) & (ref.centers[ref.contacts[:, 0], 0] < 30)
    np.testing.assert_allclose(p.forces[wall].sum(0), ref.forces[ref_wall].sum(0), rtol=1e-9)


@pytest.mark.parametrize("keywords, match", [
    (["pos", "id", "force"], r"pairs\.local: line 9: expected 12 columns for compute "
     r"pair/gran/local with keywords pos id force, found 25"),
    (["pos", "vel", "force", "torque", "history", "contactArea"],
     r"compute pair/gran/local needs the 'id' keyword"),
    (["pos", "vel", "id", "torque", "history", "contactArea"],
     r"compute pair/gran/local has no force"),
    (["pos", "speed"], r"pair/gran/local: unknown keyword 'speed'"),
])
def test_liggghts_wrong_keywords_are_refused(keywords, match):
    with raises(match):
        load(LiggghtsSource, ENG / "liggghts", atoms="pour.liggghts", contacts="pairs.local",
             pair_keywords=keywords)


def test_yade_text_export_and_interactions_give_the_lammps_contacts():
    ref, pairs = reference()
    p = load(YadeSource, ENG / "yade", spheres="spheres.txt", interactions="interactions.txt")
    assert p.provenance["format"] == "id_x_y_z_r_matId" and p.provenance["warnings"] == []
    same_forces(forces_by_ids(p, offset=1), pairs)
    assert sorted(w.name for w in p.walls) == ["yade body 0", "yade body 1"]
    wall = p.contacts[:, 1] < 0
    ref_wall = (ref.contacts[:, 1] < 0) & (ref.centers[ref.contacts[:, 0], 0] < 30)
    # the file gives the force on the wall body (id1); the importer keeps the force on the sphere
    np.testing.assert_allclose(p.forces[wall].sum(0), ref.forces[ref_wall].sum(0), rtol=1e-9)


@pytest.mark.parametrize("spheres, inter, match", [
    ("1 2 0 0.5\n", None, r"s\.txt: line 1: expected a YADE text export starting with "
     r"'#format x_y_z_r'"),
    ("#format x_y_r\n1 2 0.5\n", None, r"s\.txt: line 1: unknown format 'x_y_r'"),
    ("#format x_y_z_r\n# c\n1\t2\t0\n", None, r"s\.txt: line 3: expected 4 columns in this "
     r"sphere line \(x y z r\), found 3"),
    ("#format x_y_z_r\n", None, r"s\.txt: line 1: no sphere lines"),
    ("#format id_x_y_z_r_matId\n4\t1\t1\t0\t0.5\t0\n", "# h\n7 8 1 0 0 0 0 0\n",
     r"i\.txt: line 2: interaction between bodies 7 and 8, neither of which is a sphere"),
    ("#format x_y_z_r\n1\t1\t0\t0.5\n", "0 1 1 0 0\n", r"i\.txt: line 1: expected 8 columns in "
     r"this interaction line \(id1 id2 fx fy fz cx cy cz\), found 5"),
])
def test_malformed_yade_files(tmp_path, spheres, inter, match):
    write(tmp_path, "s.txt", spheres)
    kw = {}
    if inter is not None:
        write(tmp_path, "i.txt", inter)
        kw["interactions"] = "i.txt"
    with raises(match):
        load(YadeSource, tmp_path, spheres="s.txt", **kw)


def test_yade_non_planar_packing_is_refused_or_cut_to_a_slab(tmp_path):
    write(tmp_path, "s.txt", "#format x_y_z_r\n0\t0\t0\t0.5\n1\t0\t2\t0.5\n")
    with raises(r"s\.txt: a 3D packing, not read as 2D: grain centres spread over z = 0 \.\. 2 "
                r"\(4 mean radii"):
        load(YadeSource, tmp_path, spheres="s.txt")
    p = load(YadeSource, tmp_path, spheres="s.txt", slab=[-0.1, 0.1])
    assert p.n_grains == 1 and p.provenance["slab"]["grains_outside"] == 1
    assert p.summary()["warnings"] == p.provenance["warnings"]


def test_mercury_insertion_run_starting_empty_imports_its_last_frame():
    ref, _ = reference()
    p = load(MercurySource, ENG / "mercury", data="insertion.data", find_fstat=False)
    assert p.provenance["empty_frames_skipped"] == 1 and p.provenance["time"] == 0.5
    sel = ref.centers[:, 0] < 30
    np.testing.assert_allclose(p.centers, ref.centers[sel], atol=1e-4)
    assert load(MercurySource, ENG / "mercury", data="insertion.data",
                frame=0).provenance["time"] == 0.5


def test_mercury_empty_and_3d_non_planar(tmp_path):
    write(tmp_path, "e.data", "0 0 0 0 1 1\n0 1 0 0 1 1\n")
    with raises(r"e\.data: line 2: none of the 2 time steps has a particle"):
        load(MercurySource, tmp_path, data="e.data")
    row = "{x} {y} {z} 0 0 0 0.5 0 0 0 0 0 0 1\n"
    write(tmp_path, "d.data", "2 0 0 0 0 4 4 4\n" + row.format(x=1, y=1, z=0)
          + row.format(x=2, y=3, z=1.5))
    with raises(r"d\.data: a 3D packing, not read as 2D: grain centres spread over z = 0 \.\. "
                r"1\.5 \(3 mean radii"):
        load(MercurySource, tmp_path, data="d.data", plane="xy")


def test_mercury_restart_file_gives_the_particles():
    ref, _ = reference()
    p = load(MercuryRestartSource, ENG / "mercury", restart="pour.restart")
    sel = ref.centers[:, 0] < 30
    np.testing.assert_allclose(p.centers, ref.centers[sel], atol=1e-4)
    np.testing.assert_allclose(p.radii, ref.radii[sel], rtol=1e-5)
    assert p.box == (0.0, 0.0, 30.0, 50.0) and p.provenance["time"] == 25.0


@pytest.mark.parametrize("text, match", [
    ("name x\n", r"r\.restart: line 1: expected a MercuryDPM restart file: its first line "
     r"starts with 'MercuryDPM <version> name \.\.\.' \(DPMBase::write\) or, in older files, "
     r"'restart_version <n>'"),
    ("restart_version 1.0\nxMin 0 xMax 1 yMin 0 yMax 1 zMin 0 zMax 1\n",
     r"r\.restart: line 2: no 'Particles N' section"),
    ("restart_version 1.0\nxMin 0 xMax 1 yMin 0 yMax 1 zMin 0 zMax 1\nParticles two\n",
     r"r\.restart: line 3: expected 'Particles N'"),
    ("restart_version 1.0\nxMin 0 xMax 1 yMin 0 yMax 1 zMin 0 zMax 1\nParticles 1\n"
     "BaseParticle id 0 position 0.5 0.5 radius 0.1\n",
     r"r\.restart: line 4: expected 3 numbers after 'position' in this particle line"),
    ("restart_version 1.0\nxMin 0 xMax 1 yMin 0 yMax 1 zMin 0 zMax 1\nParticles 1\n"
     "BaseParticle id 0 position 0.5 0.5 0\n",
     r"r\.restart: line 4: particle line has no 'radius' entry"),
    ("restart_version 1.0\nxMin 0 xMax 1 yMin 0 yMax 1 zMin 0 zMax 1\nParticles 2\n"
     "BaseParticle id 0 position 0.5 0.5 0 radius 0.1\n",
     r"r\.restart: line 4: file ends after 1 particle lines, but 'Particles 2' declares 2"),
])
def test_malformed_mercury_restart_files(tmp_path, text, match):
    write(tmp_path, "r.restart", text)
    with raises(match):
        load(MercuryRestartSource, tmp_path, restart="r.restart")


@pytest.mark.parametrize("folder, name, radius", [("liggghts", "pour.vtk", "radius"),
                                                  ("yade", "pour.spheres.25000.vtu", "radii")])
def test_engine_vtk_files_through_meshio(folder, name, radius):
    ref, _ = reference()
    p = load(MeshioSource, ENG / folder, file=name)
    sel = ref.centers[:, 0] < 30
    np.testing.assert_allclose(p.centers, ref.centers[sel], atol=1e-4)
    np.testing.assert_allclose(p.radii, ref.radii[sel], rtol=1e-5)


@pytest.mark.parametrize("folder, name, importer", [
    (POUR, "pour.data", "lammps-data"), (POUR, "pour.atom", "lammps-dump"),
    (ENG / "mercury", "pour.restart", "mercury-restart"),
    (ENG / "mercury", "insertion.data", "mercury"), (ENG / "yade", "spheres.txt", "yade"),
    (ENG / "yade", "pour.spheres.25000.vtu", "meshio"),
])
def test_auto_recognises_each_engine_file_and_says_so(folder, name, importer):
    opts = {"radius": 0.5} if name == "pour.atom" else {}
    p = load(AutoSource, folder, file=name, options=opts)
    s = p.summary()
    assert s["importer"] == importer
    assert s["importers_tried"][importer]
    assert [k for k, yes in s["importers_tried"].items() if yes and k != "table"] == [importer]


def test_plugins_lists_the_new_importers():
    out = subprocess.run([sys.executable, "-m", "workbench.cli.main", "plugins"],
                         capture_output=True, text=True, check=True).stdout
    for key in ("lammps-data", "liggghts", "mercury-restart", "yade", "data_file",
                "type_radius", "walls", "frames", "pair_keywords", "interactions"):
        assert key in out


def test_polydata_vtk_is_refused_with_the_reason(tmp_path):
    write(tmp_path, "p.vtk", "# vtk DataFile Version 2.0\nx\nASCII\nDATASET POLYDATA\n"
          "POINTS 1 float\n0 0 0\n")
    with raises(r"p\.vtk: VTK PolyData \(legacy POLYDATA or \.vtp\) is not read by meshio; "
                r"write the particles as an XML unstructured grid \(\.vtu\): LIGGGHTS dump "
                r"custom/vtk with a \.vtu file name \(to a \.vtk name it writes this POLYDATA\)"):
        load(MeshioSource, tmp_path, file="p.vtk")


def test_liggghts_mesh_wall_that_is_not_a_plane_is_refused(tmp_path):
    for name in ("pour.liggghts",):
        shutil.copy(ENG / "liggghts" / name, tmp_path)
    lines = (ENG / "liggghts" / "walls.local").read_text().splitlines()
    row = lines[9].split()
    row[1] = str(float(row[1]) + 0.5)          # move one floor contact point off the plane
    lines[9] = " ".join(row)
    write(tmp_path, "walls.local", "\n".join(lines) + "\n")
    with raises(r"walls\.local: line \d+: the contact points of mesh \d do not lie on one "
                r"straight line"):
        load(LiggghtsSource, tmp_path, atoms="pour.liggghts", walls="walls.local")


