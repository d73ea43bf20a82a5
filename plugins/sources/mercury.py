"""Packing source ``mercury``: MercuryDPM ``.data`` particle files with their ``.fstat`` contacts.

``.data``: one or more time steps, each a header line then N particle lines, as MercuryDPM's
Kernel writes them (``DPMBase::outputXBallsData``; columns as ``DPMBase::readNextDataFile``
reads formats 8 and 14 back)::

    2D:  N time xmin ymin xmax ymax            rows: x y vx vy radius angleZ omegaZ species
    3D:  N time xmin ymin zmin xmax ymax zmax  rows: x y z vx vy vz radius (3 angles) (3 omega)
                                                     species

A 2D file gives the two in-plane coordinates directly (older MercuryDPM versions called them
x, z); a 3D file is read on ``plane`` (``xy`` or ``xz``; ``auto`` takes x–z when every y is
equal and z is not) through the one planarity check (:mod:`._planar`): a 3D packing is refused
with its out-of-plane spread, or cut to ``slab``. A time step may hold no
particle (``N = 0``: insertion runs start empty); such steps are skipped and ``frame`` counts
the non-empty ones. Grain k is the k-th particle line, which is MercuryDPM's particle index.

``.fstat``: per time step three lines starting with ``#`` (the first one's first number is the
time), then one line per contact::

    time i j cx cy cz delta deltat fn ft nx ny nz tx ty tz

The convention is the one of ``BaseInteraction::writeToFStat`` in MercuryDPM's Kernel (read in
its source; ``DPMBase::readNextFStatFile`` lists the same 16 columns): ``i`` is a particle
index; ``j`` is a particle index, or ``-(w+1)`` for wall number ``w``; ``(cx, cy, cz)`` is the
contact point; ``fn = F·n`` and ``ft = |F_t|``. A particle pair is written twice, once from
each side, with ``n`` (and ``t``) pointing from ``j`` towards ``i``; the force on ``i`` is
then ``fn n + ft t``. For wall contacts the written ``n`` and ``t`` are flipped (a
long-standing quirk marked as such in that source): ``n`` points from
the particle towards the wall and the force on the particle is ``-(fn n + ft t)``. This
importer keeps each pair once (its first row), stores normals from ``i`` towards ``j`` as the
Packing does, forces on ``i``, and makes one Wall per wall index seen (renumbered 0, 1, ...
in order of MercuryDPM index). With ``restart`` (the run's ``.restart`` file; by default
``<data stem>.restart`` when it exists) each wall is the restart's InfiniteWall of that index,
at its exact position; without it a wall is placed at its contacts' mean contact point with
their mean inward normal, which MercuryDPM puts in the middle of the overlap (so about half an
overlap inside the true wall: the report says which).
The in-plane components of the 3-vectors are (x, y) or (x, z): with ``plane = "auto"`` x–z is
taken when the y components of all normals are zero and the z components are not.

The ``.fstat`` block used is the one whose time equals the chosen ``.data`` frame's time.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np

from workbench import Context, PackingSource, hookimpl
from workbench.grains.packing import Packing, Wall

from ._planar import SlabParams, planar
from ._text import (
    fail,
    first_of_pairs,
    head_lines,
    integer_column,
    is_integer,
    is_number,
    parse_block,
    read_lines,
)

DATA_2D = ("x", "y", "vx", "vy", "radius", "angleZ", "omegaZ", "species")
DATA_3D = ("x", "y", "z", "vx", "vy", "vz", "radius", "angleX", "angleY", "angleZ", "omegaX",
           "omegaY", "omegaZ", "species")
FSTAT = ("time", "i", "j", "cx", "cy", "cz", "delta", "deltat", "fn", "ft", "nx", "ny", "nz",
         "tx", "ty", "tz")
_HEADERS = {6: "N time xmin ymin xmax ymax", 8: "N time xmin ymin zmin xmax ymax zmax"}


class MercuryParams(SlabParams):
    data: str
    fstat: str | None = None
    #: when fstat is not given, use <data stem>.fstat beside the .data file if it exists
    find_fstat: bool = True
    #: the run's .restart file, for the exact walls (default: <data stem>.restart if it exists)
    restart: str | None = None
    frame: int = -1
    plane: Literal["auto", "xy", "xz"] = "auto"
    periodic: list[bool] = [False, False]
    mu: float | None = None


def _is_fstat(lines: list[str]) -> bool:
    body = [ln for ln in lines if ln.strip()]
    if not body or not body[0].lstrip().startswith("#"):
        return False
    rows = [ln.split() for ln in body if not ln.lstrip().startswith("#")]
    return bool(rows) and all(len(r) == 16 and all(map(is_number, r)) for r in rows[:5])


def _is_data(lines: list[str]) -> bool:
    body = [ln.split() for ln in lines if ln.strip()]
    while len(body) > 1 and len(body[0]) in _HEADERS and body[0][0] == "0":
        body = body[1:]           # empty time steps (N = 0) of an insertion run
    if len(body) < 2 or len(body[0]) not in _HEADERS:
        return False
    head = body[0]
    if not (is_integer(head[0]) and int(head[0]) >= 1 and all(map(is_number, head))):
        return False
    width = 8 if len(head) == 6 else 14
    return len(body[1]) == width and all(map(is_number, body[1]))


def scan_data(lines: list[str], path: Path) -> list[tuple[int, int, float, tuple, int]]:
    """Frames of a .data file: (header line index, N, time, box values, dimension)."""
    frames = []
    n = len(lines)
    i = 0
    dim = None
    while i < n:
        toks = lines[i].split()
        if not toks:
            i += 1
            continue
        width_ok = len(toks) in _HEADERS if dim is None else len(toks) == (6 if dim == 2 else 8)
        if not width_ok or not all(map(is_number, toks)) or not is_integer(toks[0]):
            expected = (f"'{_HEADERS[6]}' (2D) or '{_HEADERS[8]}' (3D)" if dim is None
                        else f"'{_HEADERS[6 if dim == 2 else 8]}'")
            hint = ""
            if frames:
                hint = (f" (the time step at line {frames[-1][0] + 1} declares "
                        f"{frames[-1][1]} particles; does it have that many?)")
            raise fail(path, f"expected a time-step header {expected}, found "
                             f"{' '.join(toks)[:60]!r}{hint}", i + 1)
        dim = 2 if len(toks) == 6 else 3
        count = int(toks[0])
        if count < 0:
            raise fail(path, f"the number of particles N must be ≥ 0, found {count}", i + 1)
        if i + 1 + count > n:
            raise fail(path, f"file ends after {n - i - 1} particle lines, but the header at "
                             f"line {i + 1} declares N = {count}", n)
        frames.append((i, count, float(toks[1]), tuple(float(t) for t in toks[2:]), dim))
        i += 1 + count
    if not frames:
        raise fail(path, f"empty file, expected a MercuryDPM .data header '{_HEADERS[6]}'", 1)
    return frames


def scan_fstat(lines: list[str], path: Path) -> list[tuple[float, int, list[int]]]:
    """Blocks of a .fstat file: (time, line index of its first '#' line, data line indices)."""
    blocks: list[tuple[float, int, list[int]]] = []
    in_header = False
    for k, line in enumerate(lines):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            if not in_header:
                toks = s[1:].split()
                if not toks or not is_number(toks[0]):
                    raise fail(path, "expected '# time ...' starting a time step, found "
                                     f"{s[:60]!r}", k + 1)
                blocks.append((float(toks[0]), k, []))
                in_header = True
            continue
        in_header = False
        if not blocks:
            raise fail(path, "expected the '# time ...' header lines of a time step before "
                             "the contact lines", k + 1)
        blocks[-1][2].append(k)
    if not blocks:
        raise fail(path, "empty file, expected '# time ...' header lines and contact lines "
                         f"({' '.join(FSTAT)})", 1)
    return blocks


class MercurySource(PackingSource):
    """MercuryDPM .data and .fstat files."""

    name = "mercury"
    description = "MercuryDPM .data (2D or 3D) with its .fstat contact file"
    Params = MercuryParams
    file_key = "data"
    contacts_key = "fstat"
    generic = False

    @classmethod
    def can_open(cls, path: Path) -> bool:
        lines = head_lines(path, 20)
        return _is_data(lines) or _is_fstat(lines)

    def load(self, params: MercuryParams, context: Context) -> Packing:
        dpath = context.resolve(params.data)
        lines = read_lines(dpath)
        if _is_fstat(lines[:20]):
            raise fail(dpath, "this is a MercuryDPM .fstat contact file; name the .data file "
                              "as data = ... (and this one as fstat = ...)", 1)
        if len(params.periodic) != 2:
            raise fail(dpath, f"periodic must be two flags [x, y], got {params.periodic}")
        every = scan_data(lines, dpath)
        frames = [f for f in every if f[1] > 0]     # insertion runs start empty
        if not frames:
            raise fail(dpath, f"none of the {len(every)} time steps has a particle (N = 0 in "
                              "every header)", every[-1][0] + 1)
        nf = len(frames)
        if not -nf <= params.frame < nf:
            times = ", ".join(f"{f[2]:g} at line {f[0] + 1}" for f in frames[:8])
            raise fail(dpath, f"frame {params.frame} is out of range: the file has {nf} time "
                              f"step{'s' if nf != 1 else ''} (times {times}"
                              f"{', ...' if nf > 8 else ''}); expected frame in {-nf}..{nf - 1}")
        k = params.frame % nf
        head, count, time, boxv, dim = frames[k]
        names = DATA_2D if dim == 2 else DATA_3D
        data = parse_block(lines[head + 1:head + 1 + count], head + 2, names, dpath, "particle")
        fpath = None
        if params.fstat is not None:
            fpath = context.resolve(params.fstat)
        elif params.find_fstat and dpath.with_suffix(".fstat").is_file():
            fpath = dpath.with_suffix(".fstat")
        fst = None
        if fpath is not None:
            fst = self._read_fstat(fpath, time, count)
        plane = params.plane
        warnings: list[str] = []
        out = np.zeros(count)            # a 2D file is planar by construction
        if dim == 2:
            centers = data[:, :2]
            box = (boxv[0], boxv[1], boxv[2], boxv[3])
            radii = data[:, 4]
            if plane == "auto":
                plane = "xz" if fst is not None and len(fst) and \
                    np.all(fst[:, 11] == 0) and np.any(fst[:, 12] != 0) else "xy"
        else:
            if plane == "auto":
                flat_y = np.all(data[:, 1] == data[0, 1]) and np.any(data[:, 2] != data[0, 2])
                plane = "xz" if flat_y else "xy"
            c = 2 if plane == "xz" else 1
            centers = data[:, [0, c]]
            out = data[:, 3 - c]
            box = (boxv[0], boxv[c], boxv[3], boxv[3 + c])
            radii = data[:, 6]
        if not (box[2] > box[0] and box[3] > box[1]):
            box = None
        prov = {"file": str(dpath), "source": self.name, "frame": k, "time": time,
                "frame_line": head + 1, "plane": plane, "ids": np.arange(count),
                "empty_frames_skipped": len(every) - nf, "warnings": warnings}
        fields: dict = {}
        walls: tuple[Wall, ...] = ()
        if fst is not None:
            if params.restart is not None:
                rpath = context.resolve(params.restart)
            else:
                rpath = dpath.with_suffix(".restart")
                rpath = rpath if rpath.is_file() else None
            fields, walls = self._contacts(fst, plane, fpath, rpath, prov)
            prov["contacts_file"] = str(fpath)
        periodic = (bool(params.periodic[0]), bool(params.periodic[1]))
        return planar(Packing(centers=centers, radii=radii, box=box, periodic=periodic,
                              walls=walls, mu=params.mu, provenance=prov, **fields), out, params,
                      "xyz"[3 - (2 if plane == "xz" else 1)])

    @staticmethod
    def _read_fstat(fpath: Path, time: float, count: int) -> np.ndarray:
        """The contact rows of the block at ``time``; particle ids checked against ``count``."""
        lines = read_lines(fpath)
        blocks = scan_fstat(lines, fpath)
        match = [b for b in blocks if np.isclose(b[0], time, rtol=1e-9, atol=1e-12)]
        if not match:
            have = ", ".join(f"{b[0]:g}" for b in blocks[:8]) + (", ..." if len(blocks) > 8
                                                                  else "")
            raise fail(fpath, f"no time step at time {time:g} (the .data frame's); the .fstat "
                              f"has times {have}")
        _, start, rows = match[-1]
        if not rows:
            return np.empty((0, 16))
        if rows[-1] - rows[0] + 1 == len(rows):
            block = parse_block(lines[rows[0]:rows[-1] + 1], rows[0] + 1, FSTAT, fpath,
                                "contact")
        else:   # blank lines inside the block
            block = np.vstack([parse_block([lines[r]], r + 1, FSTAT, fpath, "contact")
                               for r in rows])
        offs = np.asarray(rows) - rows[0]
        i = integer_column(block[:, 1], "i", fpath, rows[0] + 1, offs)
        j = integer_column(block[:, 2], "j", fpath, rows[0] + 1, offs)
        bad = (i < 0) | (i >= count) | (j >= count)
        if bad.any():
            k = int(np.argmax(bad))
            which = "i" if not 0 <= i[k] < count else "j"
            raise fail(fpath, f"contact names particle {which} = "
                              f"{int(i[k] if which == 'i' else j[k])}, which is not in the .data "
                              f"frame (particles 0..{count - 1}; j < 0 marks a wall)",
                       rows[k] + 1)
        if np.any(i == j):
            k = int(np.argmax(i == j))
            raise fail(fpath, f"contact joins particle {int(i[k])} to itself", rows[k] + 1)
        block[:, 1], block[:, 2] = i, j
        return block

    @staticmethod
    def _contacts(fst: np.ndarray, plane: str, fpath: Path, rpath: Path | None, prov: dict
                  ) -> tuple[dict, tuple[Wall, ...]]:
        c2 = 5 if plane == "xz" else 4          # column of the second in-plane component
        ij = fst[:, 1:3].astype(np.int64)
        keep = first_of_pairs(ij)
        fst, ij = fst[keep], ij[keep]
        n = fst[:, [10, 10 + c2 - 3]]
        t = fst[:, [13, 13 + c2 - 3]]
        f = fst[:, 8:9] * n + fst[:, 9:10] * t
        wall = ij[:, 1] < 0
        forces = np.where(wall[:, None], -f, f)
        normals = np.where(wall[:, None], n, -n)
        points = fst[:, [3, c2]]
        walls: list[Wall] = []
        exact = None
        if wall.any() and rpath is not None:
            from ._restart_format import read_restart
            from .mercury_restart import restart_walls

            r = read_restart(rpath)
            rw, index, _ = restart_walls(r, 2 if plane == "xz" else 1, rpath)
            exact = (rw, index)
            prov["walls_file"] = str(rpath)
        if wall.any():
            merc = np.unique(-1 - ij[wall, 1])
            remap = {int(w): k for k, w in enumerate(merc)}
            for w in merc:
                if exact is not None:
                    if int(w) not in exact[1]:
                        raise fail(fpath, f"a contact names wall {int(w)}, which is not a plane "
                                          f"wall of {rpath.name} (it has {len(r.walls)} walls)")
                    walls.append(exact[0][exact[1][int(w)]])
                    continue
                sel = wall & (ij[:, 1] == -1 - w)
                inward = -normals[sel].mean(axis=0)
                norm = float(np.hypot(*inward))
                if norm == 0:
                    raise fail(fpath, f"the normals of wall {int(w)}'s contacts cancel out; "
                                      "cannot place the wall")
                p = points[sel].mean(axis=0)
                walls.append(Wall(f"mercury wall {int(w)}", (float(p[0]), float(p[1])),
                                  (float(inward[0] / norm), float(inward[1] / norm))))
            ij = ij.copy()
            ij[wall, 1] = -1 - np.array([remap[int(-1 - v)] for v in ij[wall, 1]])
            prov["walls_from"] = (f"the wall definitions of {rpath.name}" if exact is not None
                                  else "the mean contact point of each wall's contacts (give "
                                       "restart = ... for the exact walls)")
        nn = np.hypot(normals[:, 0], normals[:, 1])
        if np.any(nn == 0):
            raise fail(fpath, "a contact has a zero in-plane normal; is plane right "
                              f"(plane = {plane!r})?")
        return ({"contacts": ij, "forces": forces, "normals": normals / nn[:, None],
                 "contact_points": points}, tuple(walls))


@hookimpl
def stressgeo_packing_sources():
    return [MercurySource]
