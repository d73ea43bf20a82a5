"""Packing source ``table``: CSV or whitespace tables of grains and, optionally, of contacts.

This is what photoelastic-disk pipelines (PeGS-style particle centres and contact/adjacency
lists) and many DEM post-processors write.

Grain table: one grain per line, columns ``x y r`` (or a diameter ``d``) and optionally ``id``.
Contact table: one contact per line, columns ``i j`` (grain ids) and optionally the force on
grain ``i`` from its partner as ``fx fy``, or as a normal/tangential pair ``fn ft`` (then the
force on ``i`` is ``-fn n + ft t`` with ``n`` the unit vector from ``i`` towards ``j`` —
from ``nx ny`` when given, else from the centres — and ``t = (-n_y, n_x)``, so ``fn > 0`` is
repulsive), optionally a contact point ``cx cy`` and a normal ``nx ny`` (from ``i`` towards
``j``, normalised on import).

Conventions:

* Delimiter: ``,`` or ``;`` when the first data line has one, else whitespace (``delimiter``
  overrides). Lines starting with ``comment`` (``#``) and blank lines are skipped.
* Header: detected when the first line has a non-numeric field; a comment line just before the
  data whose fields are all names, as many as the data columns (``numpy.savetxt`` writes
  ``# x y r``), is taken as a header too. ``header = true/false`` overrides. ``header``,
  ``delimiter`` and ``comment`` apply to both tables (each is detected on its own when unset).
* Columns: ``grain_columns`` / ``contact_columns`` map each role to a header name or a 0-based
  column index. Defaults: with a header, by name (case-insensitive: ``id``; ``x``; ``y``;
  ``z``; ``r``/``radius``/``rad`` or ``d``/``diameter``; ``i``/``id1``; ``j``/``id2``; ``fx``,
  ``fy``, ``fn``, ``ft``, ``cx``, ``cy``, ``nx``, ``ny``; YADE's ``#format x_y_z_r`` line
  names the columns too); without one, the grain columns are told from the content
  (:mod:`._sniff`: ``x y r`` or YADE's ``x y z r``, refused with the reasons when unsure), and
  contacts are ``i j fx fy`` = columns 0 1 2 3 (as many as there are).
* A ``z`` column goes through the one planarity check (:mod:`._planar`): a 3D table is refused
  with its out-of-plane spread, or cut to ``slab``.
* Grain ids and ``index_base``: a grain's id is its ``id`` column when there is one; otherwise
  its row number counted from ``index_base`` (0 or 1; MATLAB/PeGS tables count from 1). The
  contact table's ``i``/``j`` name these ids. Grains are stored in id order.
* Walls: a negative id ``-k`` in a contact names wall ``k - 1`` (so ``-1`` is the first wall),
  which is the Packing's own convention whatever ``index_base`` is; ``walls`` may describe
  them. A wall may stand in either column; it is moved to the second (force and normal
  negated accordingly).
* A contact listed twice (``i j`` and ``j i``, as adjacency lists do) is kept once: the first.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np

from workbench import Context, PackingSource, Params, hookimpl
from workbench.grains.packing import Packing, Wall

from ._planar import SlabParams, planar
from ._sniff import grain_layout
from ._text import (
    fail,
    first_of_pairs,
    head_lines,
    integer_column,
    is_number,
    map_ids,
    parse_block,
    read_lines,
    resolve_column,
    split_fields,
    unique_ids,
)


class GrainColumns(Params):
    id: str | int | None = None
    x: str | int | None = None
    y: str | int | None = None
    z: str | int | None = None
    r: str | int | None = None
    d: str | int | None = None


class ContactColumns(Params):
    i: str | int | None = None
    j: str | int | None = None
    fx: str | int | None = None
    fy: str | int | None = None
    fn: str | int | None = None
    ft: str | int | None = None
    cx: str | int | None = None
    cy: str | int | None = None
    nx: str | int | None = None
    ny: str | int | None = None


class WallSpec(Params):
    name: str = ""
    point: list[float]
    normal: list[float]


class TableParams(SlabParams):
    grains: str
    contacts: str | None = None
    grain_columns: GrainColumns | None = None
    contact_columns: ContactColumns | None = None
    index_base: Literal[0, 1] = 0
    header: bool | None = None
    delimiter: str | None = None
    comment: str = "#"
    walls: list[WallSpec] = []
    box: list[float] | None = None
    periodic: list[bool] = [False, False]
    mu: float | None = None


_GRAIN_NAMES = {"id": ("id", "index", "particle", "particle_id"), "x": ("x",), "y": ("y",),
                "z": ("z",),
                "r": ("r", "radius", "rad"), "d": ("d", "diameter", "diam")}
_CONTACT_NAMES = {"i": ("i", "id1", "i1", "p1"), "j": ("j", "id2", "i2", "p2"),
                  "fx": ("fx",), "fy": ("fy",), "fn": ("fn",), "ft": ("ft",), "cx": ("cx",),
                  "cy": ("cy",), "nx": ("nx",), "ny": ("ny",)}


class Table:
    """A numeric table read from a text file: data, header names and the line of each row."""

    def __init__(self, path: Path, header: bool | None, delimiter: str | None, comment: str,
                 what: str):
        self.path = path
        lines = read_lines(path)
        rows: list[int] = []
        last_comment: int | None = None
        comment_before_data: int | None = None
        for k, line in enumerate(lines):
            s = line.strip()
            if not s:
                continue
            if comment and s.startswith(comment):
                if not rows:
                    last_comment = k
                continue
            if not rows:
                comment_before_data = last_comment
            rows.append(k)
        if not rows:
            raise fail(path, f"no {what} lines (the file is empty or all comments)", 1)
        first = lines[rows[0]]
        if delimiter is None:
            delimiter = "," if "," in first else ";" if ";" in first else None
        self.delimiter = delimiter
        fields = split_fields(first, delimiter)
        self.header: list[str] | None = None
        self.header_line: int | None = None
        if header is None:
            header = not all(is_number(f) for f in fields)
            if not header and comment_before_data is not None:
                ctext = lines[comment_before_data].strip()[len(comment):]
                if ctext.startswith("format "):      # YADE's '#format x_y_z_r'
                    ctext = ctext[len("format "):].replace("_", " ")
                cfields = split_fields(ctext, delimiter)
                if len(cfields) == len(fields) and not any(map(is_number, cfields)) and \
                        all(cfields):
                    self.header, self.header_line = cfields, comment_before_data + 1
        if header:
            self.header, self.header_line = fields, rows[0] + 1
            rows = rows[1:]
            if not rows:
                raise fail(path, f"only a header line, expected {what} lines after it",
                           self.header_line)
        if self.header is not None:
            if len(set(self.header)) != len(self.header):
                dup = next(h for h in self.header if self.header.count(h) > 1)
                raise fail(path, f"column name {dup!r} appears twice in the header",
                           self.header_line)
            names = self.header
        else:
            names = [f"column {c}" for c in range(len(split_fields(lines[rows[0]], delimiter)))]
        self.ncol = len(names)
        self.linenos = np.asarray(rows) + 1
        self.data = parse_block([lines[r] for r in rows], int(self.linenos[0]), names, path,
                                what, delimiter, self.linenos)

    def column(self, spec: str | int, role: str) -> np.ndarray:
        return self.data[:, resolve_column(spec, self.header, self.ncol, self.path, role,
                                           self.header_line)]

    def defaults(self, given: dict, names: dict, positional: tuple[str, ...]) -> dict:
        """Column spec per role: the given ones, else by header name, else by position."""
        spec = dict(given)
        if self.header is not None:
            lower = [h.lower() for h in self.header]
            for role, cands in names.items():
                if spec.get(role) is None:
                    spec[role] = next((self.header[lower.index(c)] for c in cands if c in lower),
                                      None)
        elif not any(v is not None for v in given.values()):
            for k, role in enumerate(positional[:self.ncol]):
                spec[role] = k
        return spec


def _pair(spec: dict, a: str, b: str, path: Path) -> bool:
    if (spec.get(a) is None) != (spec.get(b) is None):
        have, miss = (a, b) if spec.get(a) is not None else (b, a)
        raise fail(path, f"column {have} is given without {miss}; give both or neither")
    return spec.get(a) is not None


class TableSource(PackingSource):
    """CSV or whitespace tables of grains (x y r) and contacts (i j forces)."""

    name = "table"
    description = "CSV or whitespace tables of grains (x y r) and optionally contacts (i j fx fy)"
    Params = TableParams
    file_key = "grains"
    contacts_key = "contacts"
    #: a catch-all format: ``auto`` uses it only when no specific importer recognises a file
    generic = True

    @classmethod
    def can_open(cls, path: Path) -> bool:
        lines = [ln.strip() for ln in head_lines(path, 30)]
        lines = [ln for ln in lines if ln and not ln.startswith("#")]
        if not lines:
            return False
        delim = "," if "," in lines[0] else ";" if ";" in lines[0] else None
        rows = [split_fields(ln, delim) for ln in lines[:12]]
        width = len(rows[0])
        if width < 2 or any(len(r) != width for r in rows):
            return False
        body = rows[1:] if not all(map(is_number, rows[0])) else rows
        return bool(body) and all(all(map(is_number, r)) for r in body)

    def load(self, params: TableParams, context: Context) -> Packing:
        gpath = context.resolve(params.grains)
        g = Table(gpath, params.header, params.delimiter, params.comment, "grain")
        given = (params.grain_columns or GrainColumns()).model_dump()
        if g.header is None and not any(v is not None for v in given.values()):
            try:
                lay = grain_layout(g.data, str(gpath))
            except ValueError as exc:
                raise fail(gpath, str(exc)) from None
            given.update(x=lay.x, y=lay.y, r=lay.r, z=lay.z)
        spec = g.defaults(given, _GRAIN_NAMES, ("x", "y", "r"))
        for role in ("x", "y"):
            if spec[role] is None:
                raise fail(gpath, f"which column is {role}? map it in grain_columns "
                                  f"(header: {', '.join(g.header or [])})", g.header_line)
        xy = np.stack([g.column(spec["x"], "x"), g.column(spec["y"], "y")], axis=1)
        if spec["r"] is not None and given.get("d") is None:
            radii = g.column(spec["r"], "r")
        elif spec["d"] is not None:
            radii = 0.5 * g.column(spec["d"], "d")
        else:
            radii = None
        if spec["id"] is not None:
            ids = integer_column(g.column(spec["id"], "id"), "id", gpath, 0, g.linenos)
            order = unique_ids(ids, gpath, 0, "grain id", g.linenos)
            if np.any(ids < 0):
                k = int(np.argmax(ids < 0))
                raise fail(gpath, f"grain id {int(ids[k])} is negative; negative ids mark "
                                  "walls in contact tables", int(g.linenos[k]))
        else:
            ids = np.arange(len(xy), dtype=np.int64) + params.index_base
            order = np.arange(len(xy))
        ids, xy = ids[order], xy[order]
        out = g.column(spec["z"], "z")[order] if spec.get("z") is not None else None
        radii = radii[order] if radii is not None else None
        for name, v, n in (("box", params.box, 4), ("periodic", params.periodic, 2)):
            if v is not None and len(v) != n:
                raise fail(gpath, f"{name} must have {n} values, got {v}")
        walls = tuple(Wall(w.name or f"wall {k}", tuple(w.point), tuple(w.normal))
                      for k, w in enumerate(params.walls))
        for w in params.walls:
            if len(w.point) != 2 or len(w.normal) != 2:
                raise fail(gpath, f"wall {w.name!r}: point and normal must have 2 values each")
        prov = {"file": str(gpath), "source": self.name, "ids": ids,
                "index_base": params.index_base}
        fields: dict = {}
        if params.contacts is not None:
            cpath = context.resolve(params.contacts)
            fields = self._contacts(cpath, params, ids, xy)
            prov["contacts_file"] = str(cpath)
        elif params.contact_columns is not None:
            raise fail(gpath, "contact_columns given but no contacts file (contacts = ...)")
        return planar(Packing(centers=xy, radii=radii,
                              box=tuple(params.box) if params.box else None,
                              periodic=(bool(params.periodic[0]), bool(params.periodic[1])),
                              walls=walls, mu=params.mu, provenance=prov, **fields), out, params)

    @staticmethod
    def _contacts(cpath: Path, params: TableParams, ids: np.ndarray, xy: np.ndarray) -> dict:
        c = Table(cpath, params.header, params.delimiter, params.comment, "contact")
        given = (params.contact_columns or ContactColumns()).model_dump()
        spec = c.defaults(given, _CONTACT_NAMES, ("i", "j", "fx", "fy"))
        for role in ("i", "j"):
            if spec[role] is None:
                raise fail(cpath, f"which column is {role}? map it in contact_columns "
                                  f"(header: {', '.join(c.header or [])})", c.header_line)
        raw = [integer_column(c.column(spec[r], r), str(spec[r]), cpath, 0, c.linenos)
               for r in ("i", "j")]
        a, b = raw
        both_walls = (a < 0) & (b < 0)
        if both_walls.any():
            k = int(np.argmax(both_walls))
            raise fail(cpath, f"contact joins two walls ({int(a[k])}, {int(b[k])}); expected at "
                              "least one grain id", int(c.linenos[k]))
        swap = a < 0
        a, b = np.where(swap, b, a), np.where(swap, a, b)
        sign = np.where(swap, -1.0, 1.0)[:, None]
        ia = map_ids(a, ids, cpath, 0, "this contact", c.linenos)
        grain_b = b >= 0
        ib = b.copy()
        if grain_b.any():
            ib[grain_b] = map_ids(b[grain_b], ids, cpath, 0, "this contact",
                                  c.linenos[grain_b])
        ij = np.stack([ia, ib], axis=1)
        out: dict = {"contacts": ij}
        normals = None
        if _pair(spec, "nx", "ny", cpath):
            v = np.stack([c.column(spec["nx"], "nx"), c.column(spec["ny"], "ny")], axis=1) * sign
            nrm = np.hypot(v[:, 0], v[:, 1])
            if np.any(nrm == 0):
                k = int(np.argmax(nrm == 0))
                raise fail(cpath, "zero normal vector (nx, ny) in this contact",
                           int(c.linenos[k]))
            normals = v / nrm[:, None]
            out["normals"] = normals
        if _pair(spec, "cx", "cy", cpath):
            out["contact_points"] = np.stack([c.column(spec["cx"], "cx"),
                                              c.column(spec["cy"], "cy")], axis=1)
        if _pair(spec, "fx", "fy", cpath):
            out["forces"] = np.stack([c.column(spec["fx"], "fx"),
                                      c.column(spec["fy"], "fy")], axis=1) * sign
        elif spec.get("fn") is not None:
            n = normals
            if n is None:
                wall = ij[:, 1] < 0
                if wall.any():
                    k = int(np.argmax(wall))
                    raise fail(cpath, "a wall contact with fn needs its normal: map nx, ny in "
                                      "contact_columns", int(c.linenos[k]))
                d = xy[ij[:, 1]] - xy[ij[:, 0]]
                n = d / np.hypot(d[:, 0], d[:, 1])[:, None]
            fn = c.column(spec["fn"], "fn")[:, None]
            ft = c.column(spec["ft"], "ft")[:, None] if spec.get("ft") is not None else 0.0
            t = np.stack([-n[:, 1], n[:, 0]], axis=1)
            out["forces"] = -fn * n + ft * t
        keep = first_of_pairs(ij)
        return {k: v[keep] for k, v in out.items()}


@hookimpl
def stressgeo_packing_sources():
    return [TableSource]
