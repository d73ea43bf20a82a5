"""LAMMPS wall contacts of a platen with a profile (``profiled_walls``), on a hand-written dump.

Five disks of radius 0.5: two on the floor (a plane ``fix wall/gran``, ``wbot``) and three
touching a rigid stepped block (``fix wall/gran/region``, ``wplat``): one under its bottom face,
one at its corner, one beside its side face. The expected counts, points, normals and forces
are parsed from the dump text here with plain string splitting, not by the importer.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from stressgeo_plugins.sources.lammps import LammpsDumpSource

from workbench import Context
from workbench.errors import PackingError
from workbench.grains.contact_filter import real_contacts
from workbench.grains.packing import Packing

# the block: x in [2.5, 4.5], y >= 2; the corner grain sits 0.499 from the corner (2.5, 2)
# along (-0.6, -0.8)
ATOMS = """ITEM: TIMESTEP
7
ITEM: NUMBER OF ATOMS
5
ITEM: BOX BOUNDS pp ff pp
0 6
0 4
-0.5 0.5
ITEM: ATOMS id type x y radius
1 1 1.0 0.4999 0.5
2 1 3.0 0.4998 0.5
3 1 3.0 1.5002 0.5
4 1 2.2006 1.6008 0.5
5 1 4.9995 2.3 0.5
"""
COLS = " ".join([f"f_wbot[{k}]" for k in range(1, 9)] + [f"f_wplat[{k}]" for k in range(1, 9)])
WALLS = f"""ITEM: TIMESTEP
7
ITEM: NUMBER OF ATOMS
5
ITEM: BOX BOUNDS pp ff pp
0 6
0 4
-0.5 0.5
ITEM: ATOMS id {COLS}
1 1 0 1.0 0 1.0 0 0 0.5 0 0 0 0 0 0 0 0
2 1 0 2.0 0 3.0 0 0 0.5 0 0 0 0 0 0 0 0
3 0 0 0 0 0 0 0 0 1 0 -1.5 0 3.0 2.0 0 0.5
4 0 0 0 0 0 0 0 0 1 -0.42 -0.56 0 {{corner}} 0 0.5
5 0 0 0 0 0 0 0 0 1 0.3 0 0 4.5 2.3 0 0.5
"""


def files(tmp_path: Path, corner: str = "2.5 2.0") -> Path:
    (tmp_path / "p.atoms").write_text(ATOMS)
    (tmp_path / "p.walls").write_text(WALLS.format(corner=corner))
    return tmp_path


def load(folder: Path, **params) -> Packing:
    src = LammpsDumpSource()
    return src.load(src.Params.model_validate({"atoms": "p.atoms", "walls": "p.walls",
                                               "mu": 0.5} | params), Context(folder))


def raw_wall_rows(path: Path) -> dict[str, list[tuple[int, list[float]]]]:
    """Per fix ID, (atom id, its eight numbers) of the rows whose contact flag is set."""
    lines = path.read_text().splitlines()
    head = next(i for i, s in enumerate(lines) if s.startswith("ITEM: ATOMS"))
    names = lines[head].split()[2:]
    out: dict[str, list] = {}
    for row in lines[head + 1:]:
        v = row.split()
        for fix in ("wbot", "wplat"):
            k = names.index(f"f_{fix}[1]")
            if float(v[k]) != 0:
                out.setdefault(fix, []).append((int(v[0]), [float(x) for x in v[k:k + 8]]))
    return out


def raw_centres(path: Path) -> dict[int, tuple[float, float]]:
    lines = path.read_text().splitlines()
    head = next(i for i, s in enumerate(lines) if s.startswith("ITEM: ATOMS"))
    return {int(v[0]): (float(v[2]), float(v[3])) for v in (s.split() for s in lines[head + 1:])}


def test_profiled_wall_contacts_keep_their_points_and_normals(tmp_path):
    folder = files(tmp_path)
    p = load(folder, profiled_walls=["wplat"])
    rows, centre = raw_wall_rows(folder / "p.walls"), raw_centres(folder / "p.atoms")
    assert [w.name for w in p.walls] == ["fix wbot at y = 0", "fix wplat (profiled)"]
    assert [w.profiled for w in p.walls] == [False, True]
    for k, fix in enumerate(("wbot", "wplat")):
        on = p.contacts[:, 1] == -1 - k
        assert on.sum() == len(rows[fix])                         # 2 floor, 3 platen contacts
        ids = [p.provenance["ids"][g] for g in p.contacts[on, 0]]
        assert sorted(ids) == sorted(i for i, _ in rows[fix])
        for i, (aid, v) in zip(np.nonzero(on)[0], sorted(rows[fix]), strict=True):
            assert p.provenance["ids"][p.contacts[i, 0]] == aid
            np.testing.assert_allclose(p.forces[i], v[1:3])
            np.testing.assert_allclose(p.contact_points[i], v[4:6])
            towards = np.subtract(v[4:6], centre[aid])
            np.testing.assert_allclose(p.normals[i], towards / np.hypot(*towards), atol=1e-12)
    corner = p.normals[np.nonzero(p.contacts[:, 1] == -2)[0][1]]
    np.testing.assert_allclose(corner, [0.6, 0.8], atol=1e-6)   # oblique: not a plane wall
    keep, info = real_contacts(p, p.periodic_box)
    assert keep.all() and info.gap_with_force == 0                  # every contact touches


def test_profiled_wall_gap_comes_from_the_contact_point(tmp_path):
    """A contact point 1.0 from the centre of a disk of radius 0.5 is a gap, whatever the
    profiled wall's mean line says."""
    p = load(files(tmp_path, corner="2.8006 2.4008"), profiled_walls=["wplat"])
    _, info = real_contacts(p, p.periodic_box)
    assert info.gap_with_force == 1


def test_absent_profiled_fix_is_not_used(tmp_path):
    """One list serves dumps with and without the platen: a fix the dump lacks is skipped."""
    folder = files(tmp_path)
    p = load(folder, profiled_walls=["wplat", "wstep"])
    assert [w.profiled for w in p.walls] == [False, True]


@pytest.mark.parametrize(("params", "corner", "match"), [
    ({}, "2.5 2.0", r"fix 'wplat'.*not on a plane wall.*profiled_walls = \[\"wplat\"\]"),
    ({"profiled_walls": ["f_wplat[1]"]}, "2.5 2.0", r"names 'f_wplat\[1\]', a column; "
                                                     r"expected the fix ID"),
    ({"profiled_walls": ["wplat"]}, "2.2006 1.6008", r"line 13: fix 'wplat'.*atom's centre, "
                                                     r"so the contact has no normal"),
])
def test_profiled_wall_errors(tmp_path, params, corner, match):
    with pytest.raises(PackingError, match=match) as info:
        load(files(tmp_path, corner), **params)
    assert "p.walls" in str(info.value)


def test_profiled_walls_need_a_walls_file(tmp_path):
    folder = files(tmp_path)
    src = LammpsDumpSource()
    with pytest.raises(PackingError, match=r"p.atoms: .*profiled_walls.*no wall-contact dump"):
        src.load(src.Params.model_validate({"atoms": "p.atoms", "profiled_walls": ["wplat"]}),
                 Context(folder))

