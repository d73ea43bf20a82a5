"""DEM file importers: mercury, meshio, auto.

Expected values come from the data files' known content (mercury/, meshio/ under tests/data,
whose numbers are repeated here). Malformed inputs are written to tmp_path and must fail with
a PackingError naming the file, the line and what was expected.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from stressgeo_plugins.sources.auto import AutoSource, choose_importer, packing_importers
from stressgeo_plugins.sources.lammps import LammpsDumpSource
from stressgeo_plugins.sources.mercury import MercurySource
from stressgeo_plugins.sources.meshio_points import MeshioSource
from stressgeo_plugins.sources.table import TableSource

from tests.importers.test_importers import (
    DATA,
    LMP,
    MERCURY,
    SMALL,
    SMALL_CENTERS,
    SMALL_COLUMNS,
    SMALL_RADII,
    assert_same_packing,
    load,
    raises,
    write,
)
from workbench import PackingSource
from workbench.grains.packing import Packing


def test_mercury_fstat_conventions_in_the_xz_plane():
    """pack.fstat follows BaseInteraction::writeToFStat (pairs twice, walls j = -(w+1))."""
    p = load(MercurySource, MERCURY, data="pack.data")          # finds pack.fstat beside it
    assert p.provenance["plane"] == "xz" and p.provenance["time"] == 0.5
    np.testing.assert_allclose(p.centers, SMALL_CENTERS)
    np.testing.assert_allclose(p.radii, SMALL_RADII)
    assert p.box == (0.0, 0.0, 4.0, 4.0)
    assert p.contacts.tolist() == [[0, 1], [0, 2], [1, 2], [0, -1], [1, -1], [0, -2]]
    np.testing.assert_allclose(p.forces, [[-1.0, 0.25], [-0.5, -0.6428], [0.4, -0.6928],
                                          [0.0, 1.5], [0.1, 1.2], [0.8, 0.0]], atol=1e-12)
    np.testing.assert_allclose(p.normals[[0, 3, 5]], [[1, 0], [0, -1], [-1, 0]], atol=1e-12)
    np.testing.assert_allclose(p.contact_points[3], [1.0, 0.5])
    assert [w.name for w in p.walls] == ["mercury wall 0", "mercury wall 2"]
    np.testing.assert_allclose(p.walls[0].point, [1.5, 0.5])
    np.testing.assert_allclose(p.walls[0].normal, [0.0, 1.0])
    np.testing.assert_allclose(p.walls[1].normal, [1.0, 0.0])


def test_mercury_agrees_with_the_table_of_the_same_grains():
    a = load(MercurySource, MERCURY, data="pack.data", fstat="pack.fstat")
    b = load(TableSource, SMALL, grains="grains.csv", contacts="contacts.csv")
    pairs = a.contacts[:, 1] >= 0
    sub = Packing(centers=a.centers, radii=a.radii, contacts=a.contacts[pairs],
                  forces=a.forces[pairs])
    assert_same_packing(sub, b)


def test_mercury_first_frame_uses_the_fstat_block_at_its_time():
    p = load(MercurySource, MERCURY, data="pack.data", frame=0)
    assert p.provenance["time"] == 0.0
    np.testing.assert_allclose(p.centers[:, 1], [1.5, 1.5, 2.366, 3.5])
    assert p.contacts.tolist() == [[0, 1]]
    np.testing.assert_allclose(p.forces, [[-1.0, 0.0]])


DATA_OK = "2 0.5 0 0 4 4\n1 1 0 0 0.5 0 0 1\n2 1 0 0 0.5 0 0 1\n"
FSTAT_HEAD = "# 0.5 1\n# 0 0 0\n# 4 0 4\n"


@pytest.mark.parametrize("data, fstat, frame, match", [
    ("2 0.5 0 0 4\n1 1 0 0 0.5 0 0 1\n", None, -1,
     r"d\.data: line 1: expected a time-step header 'N time xmin ymin xmax ymax' \(2D\) or "
     r"'N time xmin ymin zmin xmax ymax zmax' \(3D\)"),
    ("2 0.5 0 0 4 4\n1 1 0 0 0.5 0 0\n2 1 0 0 0.5 0 0 1\n", None, -1,
     r"d\.data: line 2: expected 8 columns in this particle line \(x y vx vy radius angleZ "
     r"omegaZ species\), found 7"),
    ("2 0.5 0 0 4 4\n1 1 0 0 0.5 0 0 1\n2 one 0 0 0.5 0 0 1\n", None, -1,
     r"d\.data: line 3: non-numeric value 'one' in column 'y'"),
    ("3 0.5 0 0 4 4\n1 1 0 0 0.5 0 0 1\n2 1 0 0 0.5 0 0 1\n", None, -1,
     r"d\.data: line 3: file ends after 2 particle lines, but the header at line 1 declares "
     r"N = 3"),
    ("3 0 0 0 4 4\n1 1 0 0 0.5 0 0 1\n2 1 0 0 0.5 0 0 1\n" + DATA_OK, None, -1,
     r"d\.data: line 5: expected a time-step header 'N time xmin ymin xmax ymax', found "
     r"'1 1 0 0 0.5 0 0 1' \(the time step at line 1 declares 3 particles"),
    (DATA_OK, None, 1, r"d\.data: frame 1 is out of range: the file has 1 time step "
                       r"\(times 0.5 at line 1\); expected frame in -1\.\.0"),
    (DATA_OK, FSTAT_HEAD + "0.5 0 7 1.5 0 1 0 0 1 0 -1 0 0 0 0 0\n", -1,
     r"d\.fstat: line 4: contact names particle j = 7, which is not in the \.data frame "
     r"\(particles 0\.\.1; j < 0 marks a wall\)"),
    (DATA_OK, FSTAT_HEAD + "0.5 0 1 1.5 0 1 0 0 1 0 -1 0 0 0 0\n", -1,
     r"d\.fstat: line 4: expected 16 columns in this contact line \(time i j cx cy cz delta "
     r"deltat fn ft nx ny nz tx ty tz\), found 15"),
    (DATA_OK, FSTAT_HEAD.replace("# 0.5", "# 0.25") + "0.25 0 1 1.5 0 1 0 0 1 0 -1 0 0 0 0 0\n",
     -1, r"d\.fstat: no time step at time 0.5 \(the \.data frame's\); the \.fstat has times "
         r"0.25"),
    (DATA_OK, "0.5 0 1 1.5 0 1 0 0 1 0 -1 0 0 0 0 0\n", -1,
     r"d\.fstat: line 1: expected the '# time \.\.\.' header lines"),
])
def test_mercury_malformed(tmp_path, data, fstat, frame, match):
    write(tmp_path, "d.data", data)
    if fstat is not None:
        write(tmp_path, "d.fstat", fstat)
    with raises(match):
        load(MercurySource, tmp_path, data="d.data", frame=frame)


def test_mercury_fstat_named_as_data_is_explained():
    with raises(r"pack\.fstat: line 1: this is a MercuryDPM \.fstat contact file"):
        load(MercurySource, MERCURY, data="pack.fstat")


def test_mercury_3d_data_projected_on_xz(tmp_path):
    row = "{x} 0.0 {z} 0 0 0 0.5 0 0 0 0 0 0 1\n"
    write(tmp_path, "d.data", "2 0 0 0 0 4 1 4\n" + row.format(x=1, z=1) + row.format(x=2, z=3))
    p = load(MercurySource, tmp_path, data="d.data")
    assert p.provenance["plane"] == "xz" and p.box == (0.0, 0.0, 4.0, 4.0)
    np.testing.assert_allclose(p.centers, [[1, 1], [2, 3]])


# --------------------------------------------------------------------------- meshio

def test_meshio_legacy_vtk_points_lines_and_forces():
    p = load(MeshioSource, DATA / "meshio", file="pack.vtk", force="force")
    np.testing.assert_allclose(p.centers, SMALL_CENTERS)
    np.testing.assert_allclose(p.radii, SMALL_RADII)
    assert p.contacts.tolist() == [[0, 1], [0, 2], [2, 1]]
    np.testing.assert_allclose(p.forces, [[-1.0, 0.25], [-0.5, -0.6428], [-0.4, 0.6928]])
    b = load(TableSource, SMALL, grains="grains.csv", contacts="contacts.csv")
    assert_same_packing(p, b)


def test_meshio_vtu_in_the_xz_plane_with_diameters():
    p = load(MeshioSource, DATA / "meshio", file="pack_xz.vtu", plane="xz")
    np.testing.assert_allclose(p.centers, SMALL_CENTERS)
    np.testing.assert_allclose(p.radii, SMALL_RADII)
    assert p.contacts is None


def test_meshio_errors(tmp_path):
    with raises(r"pack\.vtk: unknown point-data array 'rad'; the file has: radius"):
        load(MeshioSource, DATA / "meshio", file="pack.vtk", radius="rad")
    with raises(r"pack_xz\.vtu: no radius array in the point data .* the file has: size, "
                "species"):
        _meshio_without_diameter(tmp_path)
    write(tmp_path, "bad.vtk", "# vtk DataFile Version 3.0\nx\nASCII\nDATASET POLYGONS\n")
    with raises(r"bad\.vtk: meshio cannot read it"):
        load(MeshioSource, tmp_path, file="bad.vtk")
    with raises(r"pack\.vtk: unknown cell-data array 'f' for the force; the file has: force"):
        load(MeshioSource, DATA / "meshio", file="pack.vtk", force="f")


def _meshio_without_diameter(tmp_path: Path) -> None:
    text = (DATA / "meshio" / "pack_xz.vtu").read_text()
    write(tmp_path, "pack_xz.vtu", text.replace('Name="Diameter"', 'Name="size"'))
    load(MeshioSource, tmp_path, file="pack_xz.vtu", plane="xz")


# --------------------------------------------------------------------------- auto

@pytest.mark.parametrize("path, name", [
    (SMALL / "pack.atoms", "lammps-dump"),
    (SMALL / "pack.contacts", "lammps-dump"),
    (MERCURY / "pack.data", "mercury"),
    (MERCURY / "pack.fstat", "mercury"),
    (SMALL / "grains.csv", "table"),
    (LMP / "pack2d_grains.txt", "table"),
    (LMP / "pack2d_contacts.csv", "table"),
    (DATA / "meshio" / "pack.vtk", "meshio"),
    (DATA / "meshio" / "pack_xz.vtu", "meshio"),
])
def test_auto_recognises_each_format_by_content(tmp_path, path, name):
    assert choose_importer(path, packing_importers()).name == name
    # the extension does not decide: the same content under a neutral name
    copy = tmp_path / "packing.bin"
    shutil.copy(path, copy)
    assert choose_importer(copy, packing_importers()).name == name


def test_auto_loads_like_the_named_importer():
    p = load(AutoSource, SMALL, file="pack.atoms", contacts="pack.contacts",
             options={"columns": SMALL_COLUMNS})
    q = load(LammpsDumpSource, SMALL, atoms="pack.atoms", contacts="pack.contacts",
             columns=SMALL_COLUMNS)
    assert_same_packing(p, q)
    assert p.provenance["importer"] == "lammps-dump"
    m = load(AutoSource, MERCURY, file="pack.data")
    assert m.provenance["importer"] == "mercury" and len(m.walls) == 2


def test_auto_errors(tmp_path):
    write(tmp_path, "notes.txt", "hello world\nthis is not a packing\n")
    with raises(r"notes\.txt: no importer recognises this file's content; it starts with "
                r"'hello world'; tried: lammps-data \(no\), lammps-dump \(no\), liggghts \(no\), "
                r"mercury \(no\), mercury-restart \(no\), meshio \(no\), table \(no\), "
                r"yade \(no\)"):
        load(AutoSource, tmp_path, file="notes.txt")
    with raises(r"pack\.contacts: line 3: this is a local dump"):
        load(AutoSource, SMALL, file="pack.contacts")
    with raises(r"pack\.atoms: options for importer 'lammps-dump' are not valid: "
                r"\[packing\.options\] frmes: unknown key"):
        load(AutoSource, SMALL, file="pack.atoms", options={"frmes": 1})
    with raises(r"pack\.vtk: importer 'meshio' reads no separate contacts file"):
        load(AutoSource, DATA / "meshio", file="pack.vtk", contacts="x")
    with raises(r"missing\.dat: file not found"):
        load(AutoSource, tmp_path, file="missing.dat")


def test_auto_several_specific_importers_is_an_error(tmp_path):
    class A(PackingSource):
        name, file_key, contacts_key, generic = "fmt-a", "file", None, False

        @classmethod
        def can_open(cls, path):
            return True

    class B(A):
        name = "fmt-b"

    class Generic(A):
        name, generic = "catch-all", True

    path = write(tmp_path, "x.txt", "1 2 3\n")
    with raises(r"x\.txt: several importers recognise this file: fmt-a, fmt-b \(tried: fmt-a "
                r"\(yes\), fmt-b \(yes\), catch-all \(yes\)\)"):
        choose_importer(path, [A, B, Generic])
    assert choose_importer(path, [A, Generic]) is A          # specific beats generic
    assert choose_importer(path, [Generic]) is Generic
