"""Packing source ``lammps-data``: a LAMMPS data file (``read_data`` / ``write_data`` format)
of atom style ``sphere``.

Layout (LAMMPS manual, read_data; what ``write_data`` writes, checked against LAMMPS
22 Jul 2025)::

    LAMMPS data file via write_data, ...       first line: a title, always skipped
                                              header: "N atoms", "xlo xhi", "ylo yhi", ...
    1000 atoms
    1 atom types
    0 100 xlo xhi
    0 50 ylo yhi
    -0.5 0.5 zlo zhi

    Atoms # sphere                            section keyword, optional style comment

    297 1 0.78 1 0.38 0.39 0 0 0 0             atom-ID atom-type diameter density x y z
                                              [ix iy iz]
    Velocities                                other sections are skipped
    ...

Text after ``#`` is a comment. Radii are half the diameters; grains are ordered by atom id.
The box is the x–y bounds; periodic flags are not in a data file (``periodic`` gives them),
and along a periodic axis every centre is wrapped into the box. A tilted (triclinic) box, the
header line ``xy xz yz``, is a cell sheared by xy (the lattice (L_x, 0), (xy, L_y); y must be
periodic); a non-zero xz or yz is refused. Atom styles other than ``sphere`` (named in the
Atoms comment) are refused. ``radii_by_id`` serves ``lammps-dump``'s ``data_file`` option.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from workbench import Context, PackingSource, hookimpl
from workbench.geometry.periodic import PeriodicBox
from workbench.grains.packing import Packing

from ._planar import SlabParams, planar
from ._text import (
    fail,
    head_lines,
    integer_column,
    is_integer,
    is_number,
    parse_block,
    read_lines,
    unique_ids,
)

_SPHERE = ("atom-ID", "atom-type", "diameter", "density", "x", "y", "z")
_IMAGES = ("ix", "iy", "iz")
#: header keywords LAMMPS knows (the last words of a header line)
_HEADER_WORDS = re.compile(
    r"^(atoms|bonds|angles|dihedrals|impropers|atom types|bond types|angle types|"
    r"dihedral types|improper types|extra bond per atom|extra angle per atom|"
    r"extra dihedral per atom|extra improper per atom|extra special per atom|ellipsoids|"
    r"lines|triangles|bodies|xlo xhi|ylo yhi|zlo zhi|xy xz yz|avec|bvec|cvec|abc origin)$")
_SECTION = re.compile(r"^[A-Z][A-Za-z]*( [A-Za-z]+)*$")


def _strip(line: str) -> str:
    k = line.find("#")
    return (line if k < 0 else line[:k]).strip()


def read_data_file(path: Path) -> dict:
    """Ids (sorted), centres, radii and the box of a LAMMPS data file of atom style sphere."""
    lines = read_lines(path)
    if not lines:
        raise fail(path, "empty file, expected a LAMMPS data file (title line, header, "
                         "'Atoms' section)", 1)
    header: dict[str, list[str]] = {}
    k = 1
    n = len(lines)
    while k < n:
        s = _strip(lines[k])
        if not s:
            k += 1
            continue
        if _SECTION.match(s) and not s[0].isdigit():
            break
        toks = s.split()
        m = next((j for j in range(len(toks)) if not is_number(toks[j])), len(toks))
        words = " ".join(toks[m:])
        if m == 0 or not _HEADER_WORDS.match(words):
            raise fail(path, "expected a header line such as '1000 atoms' or '0 100 xlo xhi' "
                             f"before the first section, found {s[:60]!r}", k + 1)
        header[words] = toks[:m] + [str(k + 1)]
        k += 1
    if "atoms" not in header:
        raise fail(path, "the header has no 'N atoms' line", min(k, n) if n else 1)
    count_tok = header["atoms"][0]
    if not is_integer(count_tok) or int(count_tok) < 1:
        raise fail(path, f"'atoms' must be a positive integer, found {count_tok!r}",
                   int(header["atoms"][-1]))
    natoms = int(count_tok)
    tilt = 0.0
    if "xy xz yz" in header:
        vals = header["xy xz yz"]
        if len(vals) != 4:
            raise fail(path, "expected three numbers before 'xy xz yz'", int(vals[-1]))
        tilt, xz, yz = (float(v) for v in vals[:3])
        if xz != 0.0 or yz != 0.0:
            raise fail(path, f"the tilt factors xz = {xz:g}, yz = {yz:g}: only a 2D cell "
                             "sheared in the xy plane is read (tilt xy; expected xz = yz = 0)",
                       int(vals[-1]))
    box = []
    for key in ("xlo xhi", "ylo yhi"):
        if key not in header:
            raise fail(path, f"the header has no '{key}' line", k)
        vals = header[key]
        if len(vals) != 3:
            raise fail(path, f"expected two numbers before '{key}'", int(vals[-1]))
        box.append((float(vals[0]), float(vals[1])))
    # sections: find Atoms
    atoms_at = None
    while k < n:
        s = lines[k].strip()
        if s and _SECTION.match(_strip(lines[k]) or "-"):
            name = _strip(lines[k])
            if name == "Atoms":
                atoms_at = k
                break
        k += 1
    if atoms_at is None:
        raise fail(path, "no 'Atoms' section, expected 'Atoms # sphere' followed by atom lines",
                   n)
    comment = lines[atoms_at].partition("#")[2].strip()
    if comment and comment.split()[0] not in ("sphere", "granular"):
        raise fail(path, f"atom style {comment.split()[0]!r}: only atom style sphere (columns "
                         f"{' '.join(_SPHERE)}) is read", atoms_at + 1)
    rows, linenos = [], []
    k = atoms_at + 1
    while k < n and not _strip(lines[k]):
        k += 1
    while k < n and len(rows) < natoms:
        s = _strip(lines[k])
        if s:
            if _SECTION.match(s) and not s[0].isdigit():
                break
            rows.append(s)
            linenos.append(k + 1)
        k += 1
    if len(rows) < natoms:
        where = linenos[-1] if linenos else atoms_at + 1
        raise fail(path, f"the 'Atoms' section has {len(rows)} atom lines, but the header "
                         f"declares {natoms} atoms", where)
    width = len(rows[0].split())
    names = _SPHERE + (_IMAGES if width == 10 else ())
    if width not in (7, 10):
        raise fail(path, f"expected {len(_SPHERE)} columns ({' '.join(_SPHERE)}) or 10 (with "
                         f"image flags ix iy iz) in this atom line of style sphere, found "
                         f"{width}", linenos[0])
    data = parse_block(rows, linenos[0], names, path, "atom", linenos=linenos)
    rows_off = np.asarray(linenos) - linenos[0]
    ids = integer_column(data[:, 0], "atom-ID", path, linenos[0], rows_off)
    order = unique_ids(ids, path, linenos[0], "atom id", rows_off)
    diam = data[:, 2]
    bad = ~(diam > 0)
    if bad.any():
        j = int(np.argmax(bad))
        raise fail(path, f"atom {int(ids[j])} has diameter {float(diam[j])!r}; a grain needs a "
                         "positive diameter", linenos[j])
    return {"ids": ids[order], "centers": data[order][:, 4:6], "radii": 0.5 * diam[order],
            "z": data[order][:, 6],
            "types": data[order][:, 1].astype(np.int64),
            "box": (box[0][0], box[1][0], box[0][1], box[1][1]), "tilt": tilt,
            "title": lines[0].strip(), "tilt_line": int(header.get("xy xz yz", [0])[-1])}


def radii_by_id(path: Path, ids: np.ndarray, dump: Path) -> np.ndarray:
    """Radii of the atoms ``ids`` (of a dump) from a data file; names a missing id."""
    data = read_data_file(path)
    pos = np.searchsorted(data["ids"], ids)
    pos = np.minimum(pos, len(data["ids"]) - 1)
    missing = data["ids"][pos] != ids
    if missing.any():
        raise fail(path, f"atom id {int(ids[np.argmax(missing)])} of {dump} is not in this "
                         f"data file (it has {len(data['ids'])} atoms, ids "
                         f"{int(data['ids'][0])}..{int(data['ids'][-1])})")
    return data["radii"][pos]


class LammpsDataParams(SlabParams):
    data: str
    #: a data file has no boundary flags: which of x, y are periodic
    periodic: list[bool] = [False, False]
    mu: float | None = None


class LammpsDataSource(PackingSource):
    """A LAMMPS data file (atom style sphere): grains only; contacts come from geometry."""

    name = "lammps-data"
    description = ("LAMMPS data file (read_data/write_data, atom style sphere), contacts "
                   "from geometry")
    Params = LammpsDataParams
    file_key = "data"
    contacts_key = None
    generic = False

    @classmethod
    def can_open(cls, path: Path) -> bool:
        lines = [ln for ln in head_lines(path, 40)[1:] if _strip(ln)]
        words = [" ".join(t for t in _strip(ln).split() if not is_number(t)) for ln in lines[:12]]
        return "atoms" in words and ("xlo xhi" in words or "atom types" in words)

    def load(self, params: LammpsDataParams, context: Context) -> Packing:
        path = context.resolve(params.data)
        if len(params.periodic) != 2:
            raise fail(path, f"periodic must be two flags [x, y], got {params.periodic}")
        d = read_data_file(path)
        periodic = (bool(params.periodic[0]), bool(params.periodic[1]))
        if d["tilt"] and not periodic[1]:
            raise fail(path, f"the box is tilted (xy = {d['tilt']:g}), a sheared periodic "
                             "cell: give periodic = [true, true] (a tilt needs a periodic y "
                             "axis)", d["tilt_line"])
        prov = {"file": str(path), "source": self.name, "ids": d["ids"], "title": d["title"]}
        centers = d["centers"]
        cell = PeriodicBox.from_box(d["box"], periodic, d["tilt"])
        if cell is not None:
            centers = cell.wrap(centers)
        return planar(Packing(centers=centers, radii=d["radii"], box=d["box"],
                              periodic=periodic, mu=params.mu, provenance=prov,
                              tilt=d["tilt"]), d["z"], params)


@hookimpl
def stressgeo_packing_sources():
    return [LammpsDataSource]
