"""MercuryDPM ``.restart`` files, in the layouts MercuryDPM has written them.

* **Current** (``DPMBase::write``): a first line ``MercuryDPM <version> name <name> ...``, the
  file settings, ``xMin .. xMax .. yMin .. yMax .. zMin .. zMax ..``, ``timeStep .. time ..``,
  ``systemDimensions ..``, then the handlers, each object on one line of keyword-value pairs:
  ``Species N``, ``Walls N`` (``InfiniteWall id .. position x y z orientation q0 q1 q2 q3``: the
  wall's outward normal is the quaternion's rotation of (1, 0, 0), ``Quaternion::getAxis``;
  older Kernels wrote ``normal nx ny nz`` instead), ``Boundaries N`` (``PeriodicBoundary ..
  normal .. distanceLeft .. distanceRight ..``, ``LeesEdwardsBoundary .. left .. right .. down
  .. up .. shift .. vel ..``), ``Particles N`` (``BaseParticle id .. position x y z .. radius
  r ..``, ``BaseInteractable::write`` then ``BaseParticle::write``) and ``Interactions N``
  (``<Type>Interaction particleIds P I`` or ``particleWallIds P W``, ``timeStamp ..``, optionally
  ``contactPoint x y z``, then ``force fx fy fz``: the force on P, ``BaseInteraction::write``).
* **restart_version 1** (Kernels of about 2014): ``restart_version 1.0 name ..`` on line 1,
  then the same keyword lines.
* **restart_version 2 and 3** (the old ``MD`` class): lower-case ``xmin .. xmax ..``,
  ``dim ..``, walls as ``InfiniteWall normal nx ny nz position p`` or ``numFiniteWalls 0 normal
  .. position p`` (the plane n·x = p), ``WallsPeriodic N`` with ``normal .. pos_left ..
  pos_right ..`` lines, and ``Particles N`` followed by N rows of numbers, ``x y z vx vy vz r``
  first (``BaseParticle::oldRead``), then angles, angular velocities, inverse mass and inertia,
  the tangential springs and the species.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._text import fail, is_integer, is_number, read_lines

_SECTIONS = ("Species", "Walls", "Boundaries", "Particles", "Interactions", "WallsPeriodic",
             "FixedParticles")


@dataclass
class RestartWall:
    """A plane wall: points x with n·(x - point) = 0, n the outward normal (3D)."""

    name: str
    wall_id: int
    point: np.ndarray
    normal: np.ndarray


@dataclass
class Restart:
    layout: str                        # "current", "restart_version 1", "restart_version 2"..
    version: str
    box: dict
    time: float | None
    dims: int
    positions: np.ndarray              # (N, 3)
    radii: np.ndarray                  # (N,)
    particle_ids: np.ndarray           # (N,) the particles' own ids
    particle_line: int
    walls: list[RestartWall] = field(default_factory=list)
    other_walls: list[str] = field(default_factory=list)
    periodic: dict = field(default_factory=dict)       # axis (0, 1, 2) -> (lo, hi)
    lees_edwards: dict | None = None
    #: interactions: kind (0 particle-particle, 1 particle-wall), P id, partner id, force,
    #: contact point (NaN when not written), line numbers
    kinds: np.ndarray | None = None
    pids: np.ndarray | None = None
    partners: np.ndarray | None = None
    forces: np.ndarray | None = None
    points: np.ndarray | None = None
    interaction_lines: np.ndarray | None = None


def numbers_after(toks: list[str], key: str) -> list[float]:
    """The run of numbers that follows ``key`` in a keyword-value line ([] without the key)."""
    if key not in toks:
        return []
    out = []
    for t in toks[toks.index(key) + 1:]:
        if not is_number(t):
            break
        out.append(float(t))
    return out


def need(toks: list[str], key: str, n: int, path: Path, line: int, what: str) -> list[float]:
    vals = numbers_after(toks, key)
    if key not in toks:
        raise fail(path, f"{what} has no '{key}' entry, expected '{key}' followed by {n} "
                         f"number{'s' if n > 1 else ''}", line)
    if len(vals) < n:
        shown = " ".join(toks[toks.index(key) + 1:toks.index(key) + 1 + n])
        raise fail(path, f"expected {n} number{'s' if n > 1 else ''} after '{key}' in this "
                         f"{what}, found {shown or 'nothing'!r}", line)
    return vals[:n]


def quaternion_axis(q: list[float]) -> np.ndarray:
    """The rotation of (1, 0, 0) by the unit quaternion (q0, q1, q2, q3) = (w, x, y, z)."""
    w, x, y, z = q
    return np.array([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)])


def layout_of(first: str) -> tuple[str, str] | None:
    toks = first.split()
    if len(toks) >= 2 and toks[0] == "MercuryDPM":
        return "current", toks[1]
    if len(toks) >= 2 and toks[0] == "restart_version":
        v = toks[1]
        major = v.split(".")[0]
        return (f"restart_version {major}" if major in ("2", "3") else "restart_version 1"), v
    return None


def read_restart(path: Path) -> Restart:
    lines = read_lines(path)
    first = next((k for k, ln in enumerate(lines) if ln.strip()), None)
    lay = layout_of(lines[first]) if first is not None else None
    if lay is None:
        raise fail(path, "expected a MercuryDPM restart file: its first line starts with "
                         "'MercuryDPM <version> name ...' (DPMBase::write) or, in older "
                         "files, 'restart_version <n>'", 1 if first is None else first + 1)
    layout, version = lay
    old = layout in ("restart_version 2", "restart_version 3")
    sections = _sections(lines, path)
    box, time, dims = _settings(lines, path, old)
    if "Particles" not in sections:
        raise fail(path, "no 'Particles N' section (the particle handler's lines)", len(lines))
    start, count = sections["Particles"]
    if count == 0:
        raise fail(path, "the restart file has no particles ('Particles 0')", start)
    rows = _rows(lines, start, count, path, "particle", "Particles")
    if box is None:
        raise fail(path, "no 'xMin .. xMax .. yMin .. yMax .. zMin .. zMax ..' line before the "
                         "particles", start)
    if old:
        pos, rad = _old_particles(rows, path)
        ids = np.arange(count)
    else:
        pos = np.array([need(t, "position", 3, path, j, "particle line") for j, t in rows])
        rad = np.array([need(t, "radius", 1, path, j, "particle line")[0] for j, t in rows])
        ids = np.array([int(need(t, "id", 1, path, j, "particle line")[0]) if "id" in t else k
                        for k, (j, t) in enumerate(rows)], np.int64)
    r = Restart(layout=layout, version=version, box=box, time=time, dims=dims, positions=pos,
                radii=rad, particle_ids=ids, particle_line=rows[0][0])
    if "Walls" in sections:
        _walls(r, _rows(lines, *sections["Walls"], path, "wall", "Walls"), path, old)
    if "Boundaries" in sections:
        _boundaries(r, _rows(lines, *sections["Boundaries"], path, "boundary", "Boundaries"),
                    path)
    if "WallsPeriodic" in sections:
        for j, t in _rows(lines, *sections["WallsPeriodic"], path, "periodic wall",
                          "WallsPeriodic"):
            n = np.asarray(need(t, "normal", 3, path, j, "periodic wall line"))
            lo = need(t, "pos_left", 1, path, j, "periodic wall line")[0]
            hi = need(t, "pos_right", 1, path, j, "periodic wall line")[0]
            _periodic_axis(r, n, lo, hi, path, j)
    if "Interactions" in sections:
        _interactions(r, _rows(lines, *sections["Interactions"], path, "interaction",
                               "Interactions"), path)
    return r


def _sections(lines: list[str], path: Path) -> dict[str, tuple[int, int]]:
    """Section name -> (index of its first object line, declared count)."""
    out: dict[str, tuple[int, int]] = {}
    for k, ln in enumerate(lines):
        toks = ln.split()
        if toks and toks[0] in _SECTIONS and toks[0] not in out:
            if len(toks) != 2 or not is_integer(toks[1]) or int(toks[1]) < 0:
                if toks[0] == "Particles":
                    raise fail(path, "expected 'Particles N' with N the number of particle "
                                     "lines", k + 1)
                continue
            out[toks[0]] = (k + 1, int(toks[1]))
    return out


def _settings(lines: list[str], path: Path, old: bool):
    box = time = dims = None
    keys = ("xmin", "xmax", "ymin", "ymax", "zmin", "zmax") if old else \
        ("xMin", "xMax", "yMin", "yMax", "zMin", "zMax")
    for k, ln in enumerate(lines):
        toks = ln.split()
        if not toks:
            continue
        if toks[0] == keys[0] and box is None:
            v = [need(toks, key, 1, path, k + 1, "domain line")[0] for key in keys]
            box = dict(zip(("xMin", "xMax", "yMin", "yMax", "zMin", "zMax"), v, strict=True))
        elif toks[0] == ("dt" if old else "timeStep") and time is None:
            time = need(toks, "t" if old else "time", 1, path, k + 1, "time line")[0]
        elif toks[0] == ("dim" if old else "systemDimensions") and dims is None:
            dims = int(need(toks, toks[0], 1, path, k + 1, "dimensions line")[0])
        elif toks[0] == "Particles":
            break
    return box, time, dims or 3


def _rows(lines: list[str], start: int, count: int, path: Path, what: str, section: str
          ) -> list[tuple[int, list[str]]]:
    rows = []
    k = start
    while len(rows) < count and k < len(lines):
        if lines[k].strip():
            rows.append((k + 1, lines[k].split()))
        k += 1
    if len(rows) < count:
        raise fail(path, f"file ends after {len(rows)} {what} lines, but '{section} {count}' "
                         f"declares {count}", len(lines))
    return rows


def _old_particles(rows, path: Path) -> tuple[np.ndarray, np.ndarray]:
    """x y z vx vy vz r of the old numeric particle rows (BaseParticle::oldRead)."""
    out = np.empty((len(rows), 7))
    for k, (j, t) in enumerate(rows):
        head = t[:7]
        if len(head) < 7 or not all(map(is_number, head)):
            raise fail(path, "expected an old-style particle row starting with the 7 numbers "
                             f"x y z vx vy vz r, found {' '.join(head)!r}", j)
        out[k] = [float(v) for v in head]
    return out[:, :3], out[:, 6]


def _walls(r: Restart, rows, path: Path, old: bool) -> None:
    for k, (j, t) in enumerate(rows):
        kind = t[0]
        wid = int(need(t, "id", 1, path, j, "wall line")[0]) if "id" in t else k
        plane = kind == "InfiniteWall" or (kind == "numFiniteWalls" and t[1:2] == ["0"])
        if not plane:
            r.other_walls.append(f"{kind} (id {wid}, line {j})")
            continue
        if "normal" in t:
            n = np.asarray(need(t, "normal", 3, path, j, "wall line"))
            pos = numbers_after(t, "position")
            if len(pos) >= 3:
                p = float(np.dot(n, pos[:3]))
            elif len(pos) >= 1:      # old layout: the plane n·x = position
                p = pos[0]
            else:
                raise fail(path, "expected 'position' after the wall's normal", j)
        else:
            q = need(t, "orientation", 4, path, j, "wall line")
            n = quaternion_axis(q)
            p = float(np.dot(n, need(t, "position", 3, path, j, "wall line")))
        norm = float(np.linalg.norm(n))
        if not norm > 0:
            raise fail(path, "the wall's normal is zero", j)
        n, p = n / norm, p / norm
        r.walls.append(RestartWall(f"{kind} {wid}", wid, n * p, n))


def _periodic_axis(r: Restart, n: np.ndarray, lo: float, hi: float, path: Path, line: int):
    n = np.asarray(n, float)
    ax = int(np.argmax(np.abs(n)))
    if np.count_nonzero(np.abs(n) > 1e-12) != 1:
        raise fail(path, "only periodic boundaries normal to x, y or z are read, this one has "
                         f"normal {n.tolist()}", line)
    s = np.sign(n[ax])
    r.periodic[ax] = tuple(sorted((s * lo, s * hi)))


def _boundaries(r: Restart, rows, path: Path) -> None:
    for j, t in rows:
        if t[0] == "PeriodicBoundary":
            n = np.asarray(need(t, "normal", 3, path, j, "boundary line"))
            lo = need(t, "distanceLeft", 1, path, j, "boundary line")[0]
            hi = need(t, "distanceRight", 1, path, j, "boundary line")[0]
            _periodic_axis(r, n, lo, hi, path, j)
        elif t[0] == "LeesEdwardsBoundary":
            v = {key: need(t, key, 1, path, j, "Lees-Edwards boundary line")[0]
                 for key in ("left", "right", "down", "up", "shift")}
            r.lees_edwards = {**v, "line": j}
            r.periodic[0] = (v["left"], v["right"])
            r.periodic[1] = (v["down"], v["up"])


def _interactions(r: Restart, rows, path: Path) -> None:
    m = len(rows)
    kinds = np.zeros(m, np.int64)
    pid = np.zeros(m, np.int64)
    partner = np.zeros(m, np.int64)
    forces = np.zeros((m, 3))
    points = np.full((m, 3), np.nan)
    for k, (j, t) in enumerate(rows):
        if "particleIds" in t:
            a, b = need(t, "particleIds", 2, path, j, "interaction line")
        elif "particleWallIds" in t:
            a, b = need(t, "particleWallIds", 2, path, j, "interaction line")
            kinds[k] = 1
        else:
            raise fail(path, "expected 'particleIds P I' or 'particleWallIds P W' in this "
                             "interaction line", j)
        pid[k], partner[k] = int(a), int(b)
        forces[k] = need(t, "force", 3, path, j, "interaction line")
        if "contactPoint" in t:
            points[k] = need(t, "contactPoint", 3, path, j, "interaction line")
    r.kinds, r.pids, r.partners, r.forces, r.points = kinds, pid, partner, forces, points
    r.interaction_lines = np.array([j for j, _ in rows], np.int64)
