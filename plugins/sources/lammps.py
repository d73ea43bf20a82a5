"""Packing source ``lammps-dump``: LAMMPS text dumps of atoms, optionally with a local dump of
pair contacts and a per-atom dump of wall contacts.

Atom dump (``dump atom`` or ``dump custom``; layout and position/radius rules in
:mod:`._lammps_dump`): grains are ordered by atom ``id`` (file order when there is no id
column; ids are then 1, 2, ...), so grain index k is the k-th smallest id. ``frame`` picks one
non-empty frame (default the last); ``frames = [first, last]`` picks a range, which the loop
and contact fabrics average over time (the report lists the timesteps).

Local dump (``dump local`` of ``compute property/local patom1 patom2`` and
``compute pair/local dist fx fy fz p1 p2 ...``): the frame with the atom frame's timestep is
used. ``[packing.columns]`` says which column is which: ``id1``, ``id2`` (atom ids), ``fx``,
``fy`` (force on atom id1 from atom id2), and optionally ``cx``, ``cy`` (contact point) and
``nx``, ``ny`` (a vector from atom id1 towards atom id2, normalised on import). A force entry may
be a list of columns that are summed (``pair/local fx`` of the granular pair styles is the
normal part only; the tangential part on atom I is ``p1 p2``, LAMMPS manual pair_gran, single()),
and a name may start with ``-`` to negate that column. Without a mapping the columns
``id1``/``patom1``, ``id2``/``patom2``, ``fx``, ``fy`` are looked for by name. Each unordered
atom pair is kept once (the first entry; newton-off runs list some twice). ``pair/local``
lists every pair of the neighbour list, touching or not: the network keeps only real contacts
(:mod:`workbench.grains.contact_filter`) and reports what it dropped.

A ``mol`` column names each atom's rigid body (``fix rigid ... molecule``): pairs inside one
body are internal, not contacts, and a body is one grain (:mod:`workbench.grains.clumps`).
The ``z`` column is checked for planarity (a 3D dump is refused, or cut to ``slab``).

Wall contacts (``walls``): a ``dump custom`` of ``id`` and the per-atom array of ``fix
wall/gran ... contacts`` (LAMMPS manual fix_wall_gran: column 1 the contact flag, 2-4 the force
the wall exerts, 5-7 the contact point), written as ``f_ID[*]``; see :mod:`._lammps_walls`.
Plane walls are found from the contact points; ``profiled_walls = ["ID"]`` names the fixes
whose surface has a profile (``fix wall/gran/region`` on a stepped or curved region, a platen):
their contacts keep their own points, with normals from the atom's centre to the point.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
from pydantic import BeforeValidator

from workbench import Context, PackingSource, Params, hookimpl
from workbench.grains.clumps import merge_clumps
from workbench.grains.packing import Packing

from ._lammps_dump import (
    DumpFrame,
    _column,
    _combined,
    frame_at,
    frame_block,
    read_atoms,
    scan_dump,
)
from ._lammps_walls import read_walls
from ._planar import SlabParams, planar
from ._text import fail, first_of_pairs, head_lines, integer_column, map_ids, read_lines


def _type_keys(table):
    """type_radius = {1 = 0.5}: TOML table keys are strings; whole-number keys are types."""
    if not isinstance(table, dict):
        return table
    out = {}
    for k, v in table.items():
        if isinstance(k, str) and k.strip().lstrip("+").isdigit():
            k = int(k)
        out[k] = v
    return out


class LocalColumns(Params):
    """Meaning of the local dump's columns (names as in its ``ITEM: ENTRIES`` line)."""

    id1: str | None = None
    id2: str | None = None
    fx: str | list[str] | None = None
    fy: str | list[str] | None = None
    cx: str | None = None
    cy: str | None = None
    nx: str | None = None
    ny: str | None = None


class DumpParams(SlabParams):
    """What every LAMMPS-style dump source takes: the atom dump, its frames and radii."""

    atoms: str
    contacts: str | None = None
    walls: str | None = None
    frame: int = -1
    #: [first, last] non-empty frames (inclusive) to average the fabric over
    frames: list[int] | None = None
    mu: float | None = None
    radius_column: str = "radius"
    #: radius of every atom, when the dump has no radius column (dump atom)
    radius: float | None = None
    #: radius per atom type, e.g. {1 = 0.5, 2 = 0.4} (TOML keys are strings: "1" is type 1)
    type_radius: Annotated[dict[int, float], BeforeValidator(_type_keys)] | None = None
    #: a LAMMPS data file (write_data) whose diameters give the radii by atom id
    data_file: str | None = None


class LammpsParams(DumpParams):
    columns: LocalColumns | None = None
    #: fix IDs of the walls dump whose surface has a profile (not one line): their contacts
    #: keep their own points and normals (see _lammps_walls)
    profiled_walls: list[str] = []


_DEFAULT_NAMES = {"id1": ("id1", "patom1", "atom1"), "id2": ("id2", "patom2", "atom2"),
                  "fx": ("fx",), "fy": ("fy",)}


def local_frames(path: Path) -> tuple[list[str], list[DumpFrame]]:
    """Lines and frames of a local dump (refusing an atom dump)."""
    lines = read_lines(path)
    frames = scan_dump(lines, path)
    bad = next((f for f in frames if f.section != "ENTRIES"), None)
    if bad is not None:
        raise fail(path, "this is an atom dump (ITEM: NUMBER OF ATOMS), expected a local dump "
                         "of contacts (ITEM: NUMBER OF ENTRIES)", bad.start + 3)
    return lines, frames


def read_local(lines: list[str], frames: list[DumpFrame], path: Path, timestep: int,
               ids: np.ndarray, columns: LocalColumns | None) -> dict:
    """Contacts (grain indices), forces, points and normals of the local-dump frame at timestep."""
    fr = frame_at(frames, timestep, path, "local dump")
    spec = (columns or LocalColumns()).model_dump()
    for key, names in _DEFAULT_NAMES.items():
        if spec[key] is None:
            spec[key] = next((c for c in names if c in fr.columns), None)
    for key in ("id1", "id2"):
        if spec[key] is None:
            raise fail(path, f"which column is {key}? none of {', '.join(_DEFAULT_NAMES[key])} "
                             f"is in 'ITEM: ENTRIES' ({', '.join(fr.columns)}); map it in "
                             f"[packing.columns], e.g. {key} = \"{fr.columns[0]}\"",
                       fr.data_start)
    for a, b in (("fx", "fy"), ("cx", "cy"), ("nx", "ny")):
        if (spec[a] is None) != (spec[b] is None):
            raise fail(path, f"[packing.columns] gives {a if spec[a] else b} without "
                             f"{b if spec[a] else a}; give both or neither")
    data = frame_block(lines, fr, path, "entry")
    first = fr.data_start + 1
    i1 = integer_column(data[:, _column(fr, spec["id1"], path, "id1")], spec["id1"], path, first)
    i2 = integer_column(data[:, _column(fr, spec["id2"], path, "id2")], spec["id2"], path, first)
    ij = np.stack([map_ids(i1, ids, path, first, "this contact entry"),
                   map_ids(i2, ids, path, first, "this contact entry")], axis=1)
    keep = first_of_pairs(ij)
    out: dict = {"contacts": ij[keep], "timestep": fr.timestep, "line": fr.start + 1,
                 "duplicates": int(len(ij) - len(keep))}
    for (a, b), key in ((("fx", "fy"), "forces"), (("cx", "cy"), "contact_points"),
                        (("nx", "ny"), "normals")):
        if spec[a] is None:
            continue
        v = np.stack([_combined(data, fr, spec[a], path, a),
                      _combined(data, fr, spec[b], path, b)], axis=1)[keep]
        if key == "normals":
            norm = np.hypot(v[:, 0], v[:, 1])
            if np.any(norm == 0):
                k = int(keep[int(np.argmax(norm == 0))])
                raise fail(path, "zero normal vector (nx, ny) in this contact entry", first + k)
            v = v / norm[:, None]
        out[key] = v
    return out


def radius_options(params: DumpParams, context: Context) -> dict:
    return {"radius_column": params.radius_column, "radius": params.radius,
            "type_radius": params.type_radius,
            "data_file": None if params.data_file is None else context.resolve(params.data_file)}


def assemble(atoms: dict, pairs: dict | None, walls: dict | None, path: Path, source: str,
             mu: float | None) -> Packing:
    """One frame's Packing from its atoms, pair contacts and wall contacts."""
    prov = {"file": str(path), "source": source, "frame": atoms["frame"],
            "timestep": atoms["timestep"], "frame_line": atoms["line"], "ids": atoms["ids"],
            "empty_frames_skipped": atoms["empty_frames_skipped"]}
    fields: dict = {}
    keys = ("contacts", "forces", "contact_points", "normals")
    parts = [p for p in (pairs, walls) if p is not None]
    if parts:
        if pairs is not None and walls is not None and ("forces" in pairs) != ("forces" in walls):
            raise fail(path, "the wall contacts carry forces but the pair contacts do not (or "
                             "the other way round); map fx, fy in [packing.columns]")
        for k in keys:
            if all(k in p for p in parts):
                fields[k] = np.concatenate([p[k] for p in parts])
        prov["dropped_entries"] = {"duplicate": sum(p.get("duplicates", 0) for p in parts)}
    return Packing(centers=atoms["centers"], radii=atoms["radii"], box=atoms["box"],
                   periodic=atoms["periodic"], walls=walls["walls"] if walls else (), mu=mu,
                   provenance=prov, tilt=atoms.get("tilt", 0.0), **fields)


def time_series(frames: list[Packing], path: Path) -> Packing:
    """The last frame, carrying all frames of a range for time averaging."""
    last = frames[-1]
    if len(frames) > 1:
        boxes = {(p.box, p.tilt) for p in frames}
        if len(boxes) > 1:
            raise fail(path, "the frames of frames = [...] have different boxes; time "
                             "averaging needs one box")
        last.provenance["frames"] = tuple(frames)
    last.provenance["timesteps"] = [int(p.provenance["timestep"]) for p in frames]
    return last


class LammpsDumpSource(PackingSource):
    """LAMMPS text dumps: atoms, optionally pair contacts (local dump) and wall contacts."""

    name = "lammps-dump"
    description = ("LAMMPS dump atom/custom of atoms, optional local dump of pair contacts "
                   "and dump of fix wall/gran contacts")
    Params = LammpsParams
    #: parameter names that the ``auto`` source fills with the file it was given
    file_key = "atoms"
    contacts_key = "contacts"
    generic = False

    @classmethod
    def can_open(cls, path: Path) -> bool:
        return is_dump(path)

    def load(self, params: LammpsParams, context: Context) -> Packing:
        if params.contacts is None and params.columns is not None:
            raise fail(context.resolve(params.atoms), "[packing.columns] maps local-dump "
                       "columns, but no contacts file is given (contacts = ...)")
        if params.profiled_walls and params.walls is None:
            raise fail(context.resolve(params.atoms), "[packing] profiled_walls names wall "
                       "fixes, but no wall-contact dump is given (walls = ...)")
        profiled = tuple(params.profiled_walls)
        return load_dump_series(
            self.name, params, context,
            lambda local, a: read_local(local[1], local[2], local[0], a["timestep"], a["ids"],
                                        params.columns),
            lambda walls, a: read_walls(walls[1], walls[2], walls[0], a, profiled))


def load_dump_series(name: str, params, context: Context, pairs_of, walls_of) -> Packing:
    """The packing (or time series of packings) of an atom dump and its optional local dump
    of pairs and dump of wall contacts: LAMMPS and LIGGGHTS differ only in how those two are
    read (``pairs_of(local, atoms)``, ``walls_of(walls, atoms)``)."""
    apath = context.resolve(params.atoms)
    atoms = read_atoms(apath, params.frame, radius_options(params, context), params.frames)
    local = walls = None
    if params.contacts is not None:
        cpath = context.resolve(params.contacts)
        local = (cpath, *local_frames(cpath))
    if params.walls is not None:
        wpath = context.resolve(params.walls)
        wl = read_lines(wpath)
        walls = (wpath, wl, scan_dump(wl, wpath))
    out = []
    for a in atoms:
        pairs = pairs_of(local, a) if local is not None else None
        if walls is not None and params.slab is None:   # a 3D file: say so before its walls
            planar(assemble(a, pairs, None, apath, name, params.mu), a["z"], params)
        wall = walls_of(walls, a) if walls is not None else None
        p = assemble(a, pairs, wall, apath, name, params.mu)
        if local is not None:
            p.provenance["contacts_file"] = str(local[0])
        if walls is not None:
            p.provenance["walls_file"] = str(walls[0])
        if a["mol"] is not None:
            p.provenance["mol"] = a["mol"]
        p = planar(p, a["z"], params)
        if a["mol"] is not None:
            out.append(merge_clumps(p, bodies(p.provenance.pop("mol"))))
        else:
            out.append(p)
    return time_series(out, apath)


def bodies(mol: np.ndarray) -> np.ndarray:
    """Rigid-body id of each atom from LAMMPS' ``mol`` column: molecule ID 0 means no
    molecule (LAMMPS manual, read_data), so each such atom is a body of its own."""
    free = mol <= 0
    return np.where(free, -1 - np.arange(len(mol)), mol)


def is_dump(path: Path) -> bool:
    """Whether a file starts like a LAMMPS text dump."""
    for line in head_lines(path, 5):
        s = line.strip()
        if s:
            return s in ("ITEM: TIMESTEP", "ITEM: UNITS", "ITEM: TIME")
    return False


@hookimpl
def stressgeo_packing_sources():
    return [LammpsDumpSource]
