"""Wall contacts of LAMMPS' ``fix wall/gran ... contacts`` from a per-atom dump.

With the ``contacts`` keyword (LAMMPS manual, fix wall/gran, "Restart, fix_modify, output")
the fix has a per-atom array whose columns are: 1 the contact flag (1.0 in contact), 2-4 the
force the wall exerts on the atom, 5-7 the contact point on the wall, 8 the atom's radius. The
recipe is a dump of ``id`` and ``f_ID[*]`` for each wall fix, at the atom dump's timesteps::

    fix  floor all wall/gran hertz/history 4000.0 NULL 100.0 NULL 0 1 yplane 0 NULL contacts
    dump walls all custom 1000 walls.dump id f_floor[*]

(optionally only the touching atoms: ``variable touch atom f_floor[1]`` and ``dump_modify
walls thresh v_touch > 0``). Each fix's columns are found by name (``f_ID[1]``, ``[2]``,
``[3]``, ``[5]``, ``[6]``); every (fix, plane) pair becomes one straight Wall named after the
fix, with the inward normal from the contact point towards the atoms. Plane walls
(``xplane``, ``yplane``, a plane region) are read so: contacts whose points do not lie on one
line x = c or y = c are refused, unless their fix is named in ``profiled``.

Profiled walls (``[packing] profiled_walls = ["ID", ...]``): a ``fix wall/gran/region`` on a
region whose surface is not one line (a stepped block, a cylinder: a platen with a profile).
Each of its contacts keeps its own contact point, and its normal is the unit vector from the
atom's centre towards that point (the wall force of a disk acts along it); the fix becomes one
profiled Wall named ``fix ID (profiled)`` at the contacts' mean point and mean facing. LAMMPS
keeps one contact per atom and fix, so a profile should be convex towards the grains (a block,
a cylinder) or split into fixes, one per convex piece. A named fix that a dump does not have
is not used (one list serves the states of a study with and without the platen), a name that
is a column (``f_ID[1]``, ``f_ID``) rather than a fix ID is refused, and so is a contact point
at its atom's centre (no normal).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from workbench.grains.packing import Wall

from ._lammps_dump import DumpFrame, frame_at, frame_block
from ._text import fail, integer_column, map_ids

_FIX_COLUMN = re.compile(r"^f_(.+)\[(\d+)\]$")
_NEEDED = (1, 2, 3, 5, 6)


def wall_fixes(fr: DumpFrame, path: Path) -> dict[str, dict[int, int]]:
    """Per fix ID, the column index of each of its array columns."""
    fixes: dict[str, dict[int, int]] = {}
    for k, name in enumerate(fr.columns):
        m = _FIX_COLUMN.match(name)
        if m:
            fixes.setdefault(m.group(1), {})[int(m.group(2))] = k
    if not fixes:
        raise fail(path, "no wall-contact columns: expected f_ID[1] .. f_ID[6] of a fix "
                         f"wall/gran with the contacts keyword (dump ... id f_ID[*]), found "
                         f"{', '.join(fr.columns)}", fr.data_start)
    for fid, cols in fixes.items():
        missing = [c for c in _NEEDED if c not in cols]
        if missing:
            raise fail(path, f"fix {fid!r}: columns {', '.join(f'f_{fid}[{c}]' for c in missing)}"
                             " are missing (needed: the contact flag [1], the force [2] [3] and "
                             "the contact point [5] [6]; dump f_ID[*] writes them all)",
                       fr.data_start)
    if "id" not in fr.columns:
        raise fail(path, "the wall-contact dump needs an 'id' column to match atoms",
                   fr.data_start)
    return fixes


def read_walls(lines: list[str], frames: list[DumpFrame], path: Path, atoms: dict,
               profiled: tuple[str, ...] = ()) -> dict:
    """Wall contact entries (grain, -1 - wall), forces on the grains, points, normals and the
    walls of the frame at the atom frame's timestep; the fixes in ``profiled`` are surfaces
    with a profile (one profiled wall each, contacts with their own points and normals)."""
    fr = frame_at(frames, atoms["timestep"], path, "wall-contact dump")
    if fr.section != "ATOMS":
        raise fail(path, "expected a per-atom dump (ITEM: NUMBER OF ATOMS) of the wall fixes",
                   fr.start + 3)
    fixes = wall_fixes(fr, path)
    column = [f for f in profiled if f not in fixes and f.startswith("f_")]
    if column:
        raise fail(path, f"[packing] profiled_walls names {column[0]!r}, a column; expected "
                         f"the fix ID of columns f_ID[*], e.g. {next(iter(fixes))!r}",
                   fr.data_start)
    data = frame_block(lines, fr, path, "atom")
    first = fr.data_start + 1
    ids = integer_column(data[:, fr.columns.index("id")], "id", path, first)
    grain = map_ids(ids, atoms["ids"], path, first, "this wall-contact line")
    c, r = atoms["centers"], atoms["radii"]
    rows_g, forces, points, walls, wall_of, normals = [], [], [], [], [], []
    for fid, col in fixes.items():
        on = data[:, col[1]] != 0
        if not on.any():
            continue
        g = grain[on]
        f = data[on][:, [col[2], col[3]]]
        p = data[on][:, [col[5], col[6]]]
        inward = c[g] - p
        if fid in profiled:
            wall, unit = _profiled_wall(fid, inward, p, path, first + np.nonzero(on)[0])
            walls.append(wall)
            rows_g.append(g)
            forces.append(f)
            points.append(p)
            wall_of.append(np.full(len(g), len(walls) - 1))
            normals.append(-unit)
            continue
        axis = np.argmax(np.abs(inward), axis=1)
        side = np.sign(inward[np.arange(len(g)), axis])
        level = p[np.arange(len(g)), axis]
        other = np.abs(inward[np.arange(len(g)), 1 - axis])
        off = other > 1e-2 * r[g]
        if off.any():
            k = int(np.nonzero(on)[0][np.argmax(off)])
            raise fail(path, f"fix {fid!r}: this contact point does not lie straight below or "
                             "beside the atom's centre, so it is not on a plane wall (xplane, "
                             "yplane); a wall with a profile (fix wall/gran/region on a curved "
                             f"or stepped region) is read with [packing] profiled_walls = "
                             f"[\"{fid}\"]", first + k)
        scale = max(float(np.abs(level).max()), 1.0)
        key = np.stack([axis, side, np.round(level / (1e-6 * scale))], 1)
        uniq, inv = np.unique(key, axis=0, return_inverse=True)
        for u, (ax, sd, _) in enumerate(uniq):
            sel = inv.reshape(-1) == u
            at = float(level[sel].mean())
            normal = (float(sd), 0.0) if ax == 0 else (0.0, float(sd))
            point = (at, float(p[sel, 1].mean())) if ax == 0 else (float(p[sel, 0].mean()), at)
            walls.append(Wall(f"fix {fid} at {'xy'[int(ax)]} = {at:g}", point, normal))
            wall_of.append(np.full(int(sel.sum()), len(walls) - 1))
            rows_g.append(g[sel])
            forces.append(f[sel])
            points.append(p[sel])
            normals.append(np.tile(-np.array(normal), (int(sel.sum()), 1)))
    if not walls:
        z = np.zeros((0, 2))
        return {"contacts": np.zeros((0, 2), np.int64), "forces": z, "contact_points": z,
                "normals": z, "walls": ()}
    g = np.concatenate(rows_g)
    wk = np.concatenate(wall_of)
    return {"contacts": np.stack([g, -1 - wk], 1), "forces": np.concatenate(forces),
            "contact_points": np.concatenate(points), "normals": np.concatenate(normals),
            "walls": tuple(walls)}


def _profiled_wall(fid: str, inward: np.ndarray, points: np.ndarray, path: Path,
                   lines: np.ndarray) -> tuple[Wall, np.ndarray]:
    """The profiled wall of one fix, at its contacts' mean point and mean inward facing, and
    the unit inward vectors (atom centre minus contact point) of its contacts."""
    dist = np.hypot(inward[:, 0], inward[:, 1])
    zero = dist <= 1e-12 * max(float(np.abs(points).max()), 1.0)
    if zero.any():
        raise fail(path, f"fix {fid!r} (profiled_walls): this contact point is the atom's "
                         "centre, so the contact has no normal; expected a point on the "
                         "wall's surface, about a radius from the centre",
                   int(lines[np.argmax(zero)]))
    unit = inward / dist[:, None]
    mean = unit.mean(axis=0)
    facing = mean / np.hypot(*mean) if np.hypot(*mean) > 1e-9 else np.array([0.0, 1.0])
    at = points.mean(axis=0)
    return Wall(f"fix {fid} (profiled)", (float(at[0]), float(at[1])),
                (float(facing[0]), float(facing[1])), profiled=True), unit
