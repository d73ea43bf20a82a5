"""LAMMPS / LIGGGHTS text dumps: frame headers, numeric blocks, atom frames.

Shared by the ``lammps-dump`` and ``liggghts`` sources. The layout is the one LAMMPS' ``dump``
command documents (``dump atom``, ``dump custom``, ``dump local``; LIGGGHTS keeps it): per
frame ``ITEM: TIMESTEP``, ``ITEM: NUMBER OF ATOMS`` (or ``ENTRIES``), ``ITEM: BOX BOUNDS`` with
three boundary flags, ``ITEM: ATOMS <columns>`` (or ``ENTRIES``), then the data lines.

A tilted (triclinic) box, ``ITEM: BOX BOUNDS xy xz yz pp pp pp``, gives each axis as ``lo_bound
hi_bound tilt``: the bounding box of the parallelepiped (LAMMPS manual, Howto triclinic), from
which the cell is ``xlo = xlo_bound - min(0, xy)``, ``xhi = xhi_bound - max(0, xy)``. A 2D cell
is sheared by xy alone (the lattice (L_x, 0), (xy, L_y)); a non-zero xz or yz is refused.

Atom frames: positions from ``x y``, else ``xu yu``, else the scaled ``xs ys`` / ``xsu ysu``
(what ``dump atom`` writes by default), mapped into box units (x = xlo + xs L_x + ys xy in a
tilted box), with the matching ``z`` column for the planarity check (:mod:`._planar`); a
``mol`` column names each atom's rigid body (a clump is one grain,
:mod:`workbench.grains.clumps`); along a periodic axis every position is wrapped into the box
(unwrapped images and atoms a little outside the box between re-neighbourings alike; a tilted
cell wraps into its rectangle [xlo, xhi) x [ylo, yhi), a fundamental domain of the sheared
lattice). Radii: the ``radius`` column (a ``diameter`` column is halved), else one of the
options ``radius`` (every atom), ``type_radius`` (per atom type) or ``data_file`` (a
``write_data`` file, by atom id). Frames without atoms (a pour's first frames) are skipped:
frame numbers count the non-empty frames.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench.errors import PackingError
from workbench.geometry.periodic import PeriodicBox

from ._text import fail, integer_column, parse_block, read_lines, unique_ids

_FLAG_CHARS = set("pfsm")


@dataclass(frozen=True)
class DumpFrame:
    """Where one frame of a dump is and what its header says (line indices are 0-based)."""

    start: int
    timestep: int
    count: int
    bounds: tuple[tuple[float, float], ...]
    flags: tuple[str, ...]
    section: str
    columns: tuple[str, ...]
    data_start: int
    #: the tilt factor xy of a triclinic box (0 for an orthogonal one)
    tilt: float = 0.0


def _short(line: str) -> str:
    line = line.strip()
    return line if len(line) <= 60 else line[:57] + "..."


def _need(lines: list[str], i: int, path: Path, expected: str) -> str:
    if i >= len(lines):
        raise fail(path, f"file ends inside a frame header, expected {expected}", len(lines))
    return lines[i].strip()


def _int_at(lines: list[str], i: int, path: Path, expected: str) -> int:
    s = _need(lines, i, path, expected)
    try:
        return int(s)
    except ValueError:
        raise fail(path, f"expected {expected}, found {_short(s)!r}", i + 1) from None


def scan_dump(lines: list[str], path: Path) -> list[DumpFrame]:
    """Validate every frame header of a LAMMPS text dump and locate its data lines.

    Only header lines are visited (a frame's data lines are skipped by count), so scanning a
    long trajectory costs a few lines per frame.
    """
    frames: list[DumpFrame] = []
    n = len(lines)
    i = 0
    while i < n:
        if not lines[i].strip():
            i += 1
            continue
        start = i
        while lines[i].strip() in ("ITEM: UNITS", "ITEM: TIME"):
            i += 2
            _need(lines, i, path, "'ITEM: TIMESTEP'")
        if lines[i].strip() != "ITEM: TIMESTEP":
            hint = ""
            if frames:
                p = frames[-1]
                hint = (f" (the frame at line {p.start + 1} declares {p.count} "
                        f"{p.section.lower()}; does it have that many lines?)")
            raise fail(path, f"expected 'ITEM: TIMESTEP' at the start of a frame, found "
                             f"{_short(lines[i])!r}{hint}", i + 1)
        timestep = _int_at(lines, i + 1, path, "the timestep (an integer)")
        i += 2
        item = _need(lines, i, path, "'ITEM: NUMBER OF ATOMS' or 'ITEM: NUMBER OF ENTRIES'")
        if item == "ITEM: NUMBER OF ATOMS":
            section = "ATOMS"
        elif item == "ITEM: NUMBER OF ENTRIES":
            section = "ENTRIES"
        else:
            raise fail(path, "expected 'ITEM: NUMBER OF ATOMS' or 'ITEM: NUMBER OF ENTRIES', "
                             f"found {_short(item)!r}", i + 1)
        count = _int_at(lines, i + 1, path, f"the number of {section.lower()} (an integer)")
        if count < 0:
            raise fail(path, f"the number of {section.lower()} must be ≥ 0, found {count}", i + 2)
        i += 2
        item = _need(lines, i, path, "'ITEM: BOX BOUNDS'")
        if not item.startswith("ITEM: BOX BOUNDS"):
            raise fail(path, f"expected 'ITEM: BOX BOUNDS' with three boundary flags, found "
                             f"{_short(item)!r}", i + 1)
        toks = item.split()[3:]
        if "abc" in toks or "origin" in toks:
            raise fail(path, "general triclinic boxes (BOX BOUNDS abc origin) are not "
                             "supported, expected an orthogonal box", i + 1)
        triclinic = toks[:3] == ["xy", "xz", "yz"]
        flags = tuple(toks[3:] if triclinic else toks)
        if len(flags) != 3 or not all(len(f) == 2 and set(f) <= _FLAG_CHARS for f in flags):
            raise fail(path, "expected three boundary flags after 'ITEM: BOX BOUNDS' (such as "
                             f"'pp ff pp'), found {' '.join(flags) or 'none'!r}", i + 1)
        bounds, tilts = [], []
        for d in range(3):
            f = _need(lines, i + 1 + d, path, f"the {'xyz'[d]} box bounds").split()
            need = 3 if triclinic else 2
            try:
                vals = [float(v) for v in f]
            except ValueError:
                vals = []
            if len(vals) != need:
                form = "lo hi tilt" if triclinic else "lo hi"
                raise fail(path, f"expected {need} numbers ({form})"
                                 f" for the {'xyz'[d]} box bounds, found {_short(' '.join(f))!r}",
                           i + 2 + d)
            if triclinic and d > 0 and vals[2] != 0.0:
                raise fail(path, f"the {'xz' if d == 1 else 'yz'} tilt factor is {vals[2]:g}: "
                                 "only a 2D cell sheared in the xy plane is read (tilt xy; "
                                 "expected xz = yz = 0)", i + 2 + d)
            bounds.append((vals[0], vals[1]))
            tilts.append(vals[2] if triclinic else 0.0)
        xy = tilts[0]
        if xy:   # bounding box -> cell (LAMMPS manual, Howto triclinic)
            bounds[0] = (bounds[0][0] - min(0.0, xy), bounds[0][1] - max(0.0, xy))
            if flags[1] != "pp":
                raise fail(path, f"a tilt xy = {xy:g} needs a periodic y axis, found boundary "
                                 f"flags {' '.join(flags)!r}", i + 1)
        i += 4
        item = _need(lines, i, path, f"'ITEM: {section}' and column names")
        if not item.startswith(f"ITEM: {section}"):
            raise fail(path, f"expected 'ITEM: {section}' followed by column names, found "
                             f"{_short(item)!r}", i + 1)
        cols = tuple(item.split()[2:])
        if not cols:
            raise fail(path, f"'ITEM: {section}' has no column names", i + 1)
        if len(set(cols)) != len(cols):
            dup = next(c for c in cols if cols.count(c) > 1)
            raise fail(path, f"column {dup!r} appears twice in 'ITEM: {section}'", i + 1)
        data_start = i + 1
        end = data_start + count
        if end > n:
            raise fail(path, f"file ends after {n - data_start} data lines, but the frame at "
                             f"line {start + 1} declares {count} {section.lower()}", n)
        frames.append(DumpFrame(start, timestep, count, tuple(bounds), flags, section, cols,
                                data_start, xy))
        i = end
    if not frames:
        raise fail(path, "empty file, expected a LAMMPS dump starting with 'ITEM: TIMESTEP'", 1)
    return frames


def frame_block(lines: list[str], fr: DumpFrame, path: Path, what: str) -> np.ndarray:
    """The numeric data of one frame; a short frame running into the next one is named so."""
    block = lines[fr.data_start:fr.data_start + fr.count]
    try:
        return parse_block(block, fr.data_start + 1, fr.columns, path, what)
    except PackingError:
        k = next((k for k, ln in enumerate(block) if ln.lstrip().startswith("ITEM:")), None)
        if k is None:
            raise
        raise fail(path, f"{fr.section.lower()} count mismatch: the frame at line "
                         f"{fr.start + 1} declares {fr.count} {fr.section.lower()} but "
                         f"{_short(block[k])!r} follows after {k}", fr.data_start + k + 1) from None


def _column(fr: DumpFrame, name: str, path: Path, role: str) -> int:
    if name not in fr.columns:
        raise fail(path, f"unknown column name {name!r} for {role}; 'ITEM: {fr.section}' has: "
                         f"{', '.join(fr.columns)}", fr.data_start)
    return fr.columns.index(name)


def _combined(data: np.ndarray, fr: DumpFrame, spec: str | list[str], path: Path,
              role: str) -> np.ndarray:
    """Sum of the named columns; a name starting with '-' is negated."""
    names = [spec] if isinstance(spec, str) else list(spec)
    if not names:
        raise fail(path, f"an empty list of columns for {role}")
    out = np.zeros(len(data))
    for name in names:
        sign = -1.0 if name.startswith("-") else 1.0
        out += sign * data[:, _column(fr, name.lstrip("-"), path, role)]
    return out


def _pick_frame(frames: list[DumpFrame], frame: int, path: Path) -> tuple[int, DumpFrame]:
    n = len(frames)
    if not -n <= frame < n:
        listing = ", ".join(f"{f.timestep} at line {f.start + 1}" for f in frames[:8])
        if n > 8:
            listing += ", ..."
        raise fail(path, f"frame {frame} is out of range: the file has {n} frame"
                         f"{'s' if n != 1 else ''} (timesteps {listing}); expected frame in "
                         f"{-n}..{n - 1}")
    k = frame % n
    return k, frames[k]


def atom_frames(lines: list[str], path: Path) -> tuple[list[DumpFrame], int]:
    """The non-empty frames of an atom dump and how many empty ones were skipped."""
    frames = scan_dump(lines, path)
    if frames[0].section != "ATOMS":
        raise fail(path, "this is a local dump (ITEM: NUMBER OF ENTRIES), expected an atom "
                         "dump (ITEM: NUMBER OF ATOMS); name it as contacts = ... beside "
                         "atoms = ...", frames[0].start + 3)
    bad = next((f for f in frames if f.section != "ATOMS"), None)
    if bad is not None:
        raise fail(path, "expected 'ITEM: NUMBER OF ATOMS' in every frame of an atom dump",
                   bad.start + 3)
    full = [f for f in frames if f.count > 0]
    if not full:
        raise fail(path, f"none of the {len(frames)} frames has atoms", frames[-1].start + 4)
    return full, len(frames) - len(full)


def pick_frames(frames: list[DumpFrame], frame: int, span: list[int] | None,
                path: Path) -> list[tuple[int, DumpFrame]]:
    """The chosen frame, or the frames ``span = [first, last]`` (inclusive, negative counts
    from the end), as (index, frame) pairs."""
    if span is None:
        return [_pick_frame(frames, frame, path)]
    if frame != -1:
        raise fail(path, f"give frame = {frame} or frames = {span}, not both")
    if len(span) != 2:
        raise fail(path, f"frames must be [first, last], got {span}")
    a, _ = _pick_frame(frames, span[0], path)
    b, _ = _pick_frame(frames, span[1], path)
    if b < a:
        raise fail(path, f"frames = {span}: the last frame ({b}) comes before the first ({a})")
    return [(k, frames[k]) for k in range(a, b + 1)]


def _positions(data: np.ndarray, fr: DumpFrame, path: Path
               ) -> tuple[np.ndarray, np.ndarray | None]:
    """In-plane positions (N, 2), and the z of each atom (None without a z column)."""
    cols = fr.columns
    (xlo, xhi), (ylo, yhi) = fr.bounds[0], fr.bounds[1]
    z = None
    for names, scaled in ((("x", "y", "z"), False), (("xu", "yu", "zu"), False),
                          (("xs", "ys", "zs"), True), (("xsu", "ysu", "zsu"), True)):
        if names[0] in cols and names[1] in cols:
            xy = data[:, [cols.index(names[0]), cols.index(names[1])]].copy()
            if names[2] in cols:
                z = data[:, cols.index(names[2])].copy()
            if scaled:
                xy[:, 0] = xlo + xy[:, 0] * (xhi - xlo) + xy[:, 1] * fr.tilt
                xy[:, 1] = ylo + xy[:, 1] * (yhi - ylo)
                if z is not None and len(fr.bounds) > 2:
                    zlo, zhi = fr.bounds[2]
                    z = zlo + z * (zhi - zlo)
            break
    else:
        raise fail(path, "no position columns: expected x y (or xu yu, xs ys, xsu ysu) in "
                         f"'ITEM: ATOMS', found {', '.join(cols)}", fr.data_start)
    per = [fr.flags[d] == "pp" and hi > lo for d, (lo, hi) in enumerate(fr.bounds[:2])]
    if any(per):
        xy = PeriodicBox.from_box((xlo, ylo, xhi, yhi), per, fr.tilt).wrap(xy)
    if z is not None and len(fr.flags) > 2 and fr.flags[2] == "pp" and len(fr.bounds) > 2:
        zlo, zhi = fr.bounds[2]
        if zhi > zlo:
            z = zlo + np.mod(z - zlo, zhi - zlo)
    return xy, z


def _radii(data: np.ndarray, fr: DumpFrame, ids: np.ndarray, path: Path, opts: dict
           ) -> np.ndarray:
    """Radii from the dump's own column or from one of the radius options (``opts``)."""
    cols = fr.columns
    rname = opts.get("radius_column", "radius")
    if rname == "radius" and "radius" not in cols and "diameter" in cols:
        rname = "diameter"
    given = [k for k in ("radius", "type_radius", "data_file") if opts.get(k) is not None]
    if rname in cols and not given:
        return data[:, cols.index(rname)] * (0.5 if rname.lower() == "diameter" else 1.0)
    if len(given) > 1:
        raise fail(path, f"give one of radius, type_radius, data_file, not {' and '.join(given)}")
    if not given:
        if rname != "radius":
            raise fail(path, f"unknown column name {rname!r} for the radius (radius_column); "
                             f"'ITEM: ATOMS' has: {', '.join(cols)}", fr.data_start)
        raise fail(path, "no radius: 'ITEM: ATOMS' has no radius or diameter column "
                         f"({', '.join(cols)}); give radius = R (every atom), type_radius = "
                         "{1 = R1, 2 = R2} (per atom type) or data_file = \"...\" (a LAMMPS "
                         "write_data file)", fr.data_start)
    if given[0] == "radius":
        return np.full(len(data), float(opts["radius"]))
    if given[0] == "type_radius":
        if "type" not in cols:
            raise fail(path, "type_radius needs a 'type' column in 'ITEM: ATOMS', found "
                             f"{', '.join(cols)}", fr.data_start)
        types = integer_column(data[:, cols.index("type")], "type", path, fr.data_start + 1)
        table = {int(k): float(v) for k, v in opts["type_radius"].items()}
        missing = [t for t in np.unique(types) if int(t) not in table]
        if missing:
            k = int(np.argmax(types == missing[0]))
            raise fail(path, f"atom type {int(missing[0])} has no entry in type_radius (it "
                             f"gives types {', '.join(map(str, sorted(table))) or 'none'})",
                       fr.data_start + 1 + k)
        keys = np.array(sorted(table))
        return np.array([table[k] for k in keys])[np.searchsorted(keys, types)]
    from .lammps_data import radii_by_id

    return radii_by_id(opts["data_file"], ids, path)


def read_atom_frame(lines: list[str], fr: DumpFrame, path: Path, opts: dict) -> dict:
    """Centres, radii, sorted ids, box and periodic flags of one atom frame."""
    data = frame_block(lines, fr, path, "atom")
    cols = fr.columns
    if "id" in cols:
        ids = integer_column(data[:, cols.index("id")], "id", path, fr.data_start + 1)
        order = unique_ids(ids, path, fr.data_start + 1, "atom id")
    else:
        ids = np.arange(1, fr.count + 1, dtype=np.int64)
        order = np.arange(fr.count)
    xy, z = _positions(data, fr, path)
    radii = _radii(data, fr, ids, path, opts)
    mol = None
    if "mol" in cols:
        mol = integer_column(data[:, cols.index("mol")], "mol", path, fr.data_start + 1)[order]
    (xlo, xhi), (ylo, yhi) = fr.bounds[0], fr.bounds[1]
    periodic = (fr.flags[0] == "pp", fr.flags[1] == "pp")
    box = (xlo, ylo, xhi, yhi) if xhi > xlo and yhi > ylo else None
    return {"centers": xy[order], "radii": radii[order], "ids": ids[order], "box": box,
            "periodic": periodic, "tilt": fr.tilt, "timestep": fr.timestep, "line": fr.start + 1,
            "z": None if z is None else z[order], "mol": mol}


def read_atoms(path: Path, frame: int, opts: dict, span: list[int] | None = None
               ) -> list[dict]:
    """The chosen atom frame(s) of a dump, each as :func:`read_atom_frame` gives it."""
    lines = read_lines(path)
    frames, empty = atom_frames(lines, path)
    out = []
    for k, fr in pick_frames(frames, frame, span, path):
        rec = read_atom_frame(lines, fr, path, opts)
        rec.update(frame=k, empty_frames_skipped=empty)
        out.append(rec)
    return out


def frame_at(frames: list[DumpFrame], timestep: int, path: Path, what: str) -> DumpFrame:
    """The (last) frame of a dump with the atom frame's timestep."""
    match = [f for f in frames if f.timestep == timestep]
    if not match:
        have = ", ".join(str(f.timestep) for f in frames[:8]) + (", ..." if len(frames) > 8 else "")
        raise fail(path, f"no frame with timestep {timestep} (the atom frame's); the {what} "
                         f"has timesteps {have}")
    return match[-1]
