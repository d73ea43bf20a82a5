"""Packing source ``liggghts``: LIGGGHTS dumps of atoms with its local dumps of contacts.

Atoms: ``dump custom`` (LIGGGHTS keeps LAMMPS' layout, e.g. ``id type x y z ix iy iz vx vy
vz fx fy fz omegax omegay omegaz radius``), read as in :mod:`._lammps_dump` (same frame,
``frames``, radius and periodic-wrap rules as ``lammps-dump``).

Contacts: ``dump local`` of ``compute pair/gran/local`` (``contacts``) and of ``compute
wall/gran/local`` (``walls``), the dump listing the compute's columns in order (``dump local
... c_1[1] c_1[2] ... c_1[n]``). The column layout is the one LIGGGHTS' source writes
(``ComputePairGranLocal::add_pair`` / ``add_wall_1`` / ``add_wall_2`` in LIGGGHTS-PUBLIC 3.x),
whatever order the keywords were given in: ``pos`` (6), ``vel`` (6), ``id`` (3), ``force``
(3), ``force_normal`` (3), ``force_tangential`` (3), ``torque`` (3), ``history`` (the pair
style's count), ``contactArea`` (1), ``delta`` (1), ``heatFlux`` (1). ``pair_keywords`` /
``wall_keywords`` name the keywords used (default: the compute's own default, ``pos vel id
force torque history contactArea``); the number of history values is what the column count
leaves for it.

Pairs: ``id`` = the two atom ids and a periodic flag; ``force`` is the force on the first atom
(the pair styles pass the force they add to atom i, e.g. ``PairGranHookeHistory::compute``);
``pair/gran/local`` lists only pairs whose centres are closer than the radius sum
(``count_pairs``). Walls: ``pos`` = contact point, then the atom's position; ``id`` = mesh id,
triangle id, atom id; ``force`` is the force on the atom (``FixWallGran::cwl_add_wall_2``).
Each (mesh id) becomes one straight Wall, placed at its mean contact point with the mean
inward normal; walls that are not planar are refused. The atoms' ``z`` goes through the one
planarity check (a 3D packing is refused with its spread, or cut to ``slab``). The slow engine
test runs LIGGGHTS 3.8.0 (Debian's ``liggghts``) and reads what the documented recipe writes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from workbench import Context, PackingSource, hookimpl
from workbench.grains.packing import Packing, Wall

from ._lammps_dump import DumpFrame, frame_at, frame_block
from ._text import fail, first_of_pairs, integer_column, map_ids
from .lammps import DumpParams, load_dump_series

#: (keyword, number of columns) in the order LIGGGHTS writes them; None = the rest
LAYOUT = (("pos", 6), ("vel", 6), ("id", 3), ("force", 3), ("force_normal", 3),
          ("force_tangential", 3), ("torque", 3), ("history", None), ("contactArea", 1),
          ("delta", 1), ("heatFlux", 1))
DEFAULT_KEYWORDS = ["pos", "vel", "id", "force", "torque", "history", "contactArea"]


class LiggghtsParams(DumpParams):
    pair_keywords: list[str] = DEFAULT_KEYWORDS
    wall_keywords: list[str] = DEFAULT_KEYWORDS


def column_layout(keywords: list[str], ncol: int, fr: DumpFrame, path: Path, which: str
                  ) -> dict[str, slice]:
    """Where each keyword's columns are in a pair/gran/local or wall/gran/local frame."""
    known = dict(LAYOUT)
    bad = [k for k in keywords if k not in known]
    if bad:
        raise fail(path, f"{which}: unknown keyword {bad[0]!r}; compute {which} knows "
                         f"{', '.join(known)}")
    fixed = sum(n for k, n in LAYOUT if k in keywords and n is not None)
    rest = ncol - fixed
    if rest < 0 or (rest and "history" not in keywords):
        extra = " plus the history values" if "history" in keywords else ""
        raise fail(path, f"expected {fixed} columns for compute {which} with keywords "
                         f"{' '.join(keywords)}{extra}, found {ncol} in 'ITEM: ENTRIES'",
                   fr.data_start)
    out, k = {}, 0
    for name, n in LAYOUT:
        if name in keywords:
            n = rest if n is None else n
            out[name] = slice(k, k + n)
            k += n
    for need in ("id",):
        if need not in out:
            raise fail(path, f"compute {which} needs the 'id' keyword to name the grains")
    if "force" not in out and not {"force_normal", "force_tangential"} <= set(out):
        raise fail(path, f"compute {which} has no force: give the 'force' keyword (or both "
                         "force_normal and force_tangential)")
    return out


def _force(data: np.ndarray, lay: dict[str, slice]) -> np.ndarray:
    if "force" in lay:
        return data[:, lay["force"]][:, :2]
    return data[:, lay["force_normal"]][:, :2] + data[:, lay["force_tangential"]][:, :2]


def read_pairs(lines, frames, path: Path, atoms: dict, keywords: list[str]) -> dict:
    fr = frame_at(frames, atoms["timestep"], path, "pair/gran/local dump")
    lay = column_layout(keywords, len(fr.columns), fr, path, "pair/gran/local")
    data = frame_block(lines, fr, path, "entry")
    first = fr.data_start + 1
    ids = data[:, lay["id"]]
    i1 = integer_column(ids[:, 0], fr.columns[lay["id"].start], path, first)
    i2 = integer_column(ids[:, 1], fr.columns[lay["id"].start + 1], path, first)
    ij = np.stack([map_ids(i1, atoms["ids"], path, first, "this contact entry"),
                   map_ids(i2, atoms["ids"], path, first, "this contact entry")], 1)
    keep = first_of_pairs(ij)
    return {"contacts": ij[keep], "forces": _force(data, lay)[keep],
            "duplicates": int(len(ij) - len(keep))}


def read_mesh_walls(lines, frames, path: Path, atoms: dict, keywords: list[str]) -> dict:
    fr = frame_at(frames, atoms["timestep"], path, "wall/gran/local dump")
    lay = column_layout(keywords, len(fr.columns), fr, path, "wall/gran/local")
    if "pos" not in lay:
        raise fail(path, "compute wall/gran/local needs the 'pos' keyword (the contact point) "
                         "to place the walls")
    data = frame_block(lines, fr, path, "entry")
    first = fr.data_start + 1
    ids = data[:, lay["id"]]
    mesh = integer_column(ids[:, 0], fr.columns[lay["id"].start], path, first)
    atom = integer_column(ids[:, 2], fr.columns[lay["id"].start + 2], path, first)
    g = map_ids(atom, atoms["ids"], path, first, "this wall-contact entry")
    p = data[:, lay["pos"]][:, :2]
    inward = atoms["centers"][g] - p
    walls: list[Wall] = []
    wk = np.zeros(len(g), np.int64)
    for k, m in enumerate(np.unique(mesh)):
        sel = mesh == m
        n = inward[sel].mean(axis=0)
        n = n / np.hypot(*n)
        spread = np.abs((p[sel] - p[sel].mean(axis=0)) @ n)
        if spread.max(initial=0.0) > 1e-3 * max(float(atoms["radii"].mean()), 1e-300):
            row = int(np.nonzero(sel)[0][np.argmax(spread)])
            raise fail(path, f"the contact points of mesh {int(m)} do not lie on one straight "
                             "line in the x-y plane; only plane walls are read", first + row)
        pt = p[sel].mean(axis=0)
        walls.append(Wall(f"liggghts mesh {int(m)}", (float(pt[0]), float(pt[1])),
                          (float(n[0]), float(n[1]))))
        wk[sel] = k
    normals = -np.array([walls[k].normal for k in wk]).reshape(-1, 2)
    return {"contacts": np.stack([g, -1 - wk], 1), "forces": _force(data, lay),
            "contact_points": p, "normals": normals, "walls": tuple(walls)}


class LiggghtsSource(PackingSource):
    """LIGGGHTS: dump custom of atoms, local dumps of pair/gran/local and wall/gran/local."""

    name = "liggghts"
    description = ("LIGGGHTS dump custom of atoms with local dumps of compute pair/gran/local "
                   "and wall/gran/local")
    Params = LiggghtsParams
    file_key = "atoms"
    contacts_key = "contacts"
    generic = False

    @classmethod
    def can_open(cls, path: Path) -> bool:
        return False    # a LIGGGHTS dump is a LAMMPS dump: auto picks lammps-dump for it

    def load(self, params: LiggghtsParams, context: Context) -> Packing:
        return load_dump_series(
            self.name, params, context,
            lambda local, a: read_pairs(local[1], local[2], local[0], a, params.pair_keywords),
            lambda walls, a: read_mesh_walls(walls[1], walls[2], walls[0], a,
                                             params.wall_keywords))


@hookimpl
def stressgeo_packing_sources():
    return [LiggghtsSource]
