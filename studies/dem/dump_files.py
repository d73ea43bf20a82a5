"""Read and write the plain LAMMPS text dumps of the DEM ensemble with numpy alone.

The driver uses these to derive the response files (difference of two relaxed states) and
to summarise what it wrote; they are deliberately independent of the stressgeo importers so
that the facts in a packing's ``summary.json`` are a check on them, not a copy.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def read_dump(path: Path) -> tuple[list[str], dict[str, np.ndarray], list[tuple[float, float]]]:
    """(header lines, columns by name, box bounds) of a one-frame LAMMPS text dump."""
    lines = Path(path).read_text().splitlines()
    at = next(i for i, s in enumerate(lines) if s.startswith("ITEM: ATOMS")
              or s.startswith("ITEM: ENTRIES"))
    names = lines[at].split()[2:]
    b = next(i for i, s in enumerate(lines) if s.startswith("ITEM: BOX BOUNDS"))
    bounds = [tuple(float(v) for v in lines[b + 1 + d].split()[:2]) for d in range(3)]
    body = [s for s in lines[at + 1:] if s.strip()]
    data = np.loadtxt(body, ndmin=2) if body else np.zeros((0, len(names)))
    return lines[:at + 1], {n: data[:, k] for k, n in enumerate(names)}, bounds


def cell(header: list[str]) -> tuple[float, float, float]:
    """(L_x, L_y, xy) of a dump's box; a tilted (triclinic) box gives its bounding box and
    the tilt xy (LAMMPS manual, Howto triclinic: xhi_bound - xlo_bound = L_x + |xy|)."""
    b = next(i for i, s in enumerate(header) if s.startswith("ITEM: BOX BOUNDS"))
    rows = [[float(v) for v in header[b + 1 + d].split()] for d in range(2)]
    xy = rows[0][2] if "xy" in header[b].split() else 0.0
    return rows[0][1] - rows[0][0] - abs(xy), rows[1][1] - rows[1][0], xy


def write_dump(path: Path, header: list[str], columns: dict[str, np.ndarray],
               integer: tuple[str, ...]) -> None:
    """A one-frame dump with ``header`` (its count line replaced) and ``columns``."""
    header = list(header)
    names = list(columns)
    n = len(next(iter(columns.values())))
    k = next(i for i, s in enumerate(header) if s.startswith("ITEM: NUMBER OF"))
    header[k + 1] = str(n)
    header[-1] = " ".join(header[-1].split()[:2] + names)
    fmt = ["%d" if c in integer else "%.9g" for c in names]
    body = np.column_stack([columns[c] for c in names])
    tmp = Path(str(path) + ".tmp")
    with open(tmp, "w") as fh:
        fh.write("\n".join(header) + "\n")
        np.savetxt(fh, body, fmt=fmt)
    tmp.replace(path)


def pair_table(cols: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (id_small, id_large) and their forces (fnx fny ftx fty) on id_small."""
    i, j = cols["id1"].astype(np.int64), cols["id2"].astype(np.int64)
    f = np.stack([cols["fnx"], cols["fny"], cols["ftx"], cols["fty"]], 1)
    flip = i > j
    f[flip] *= -1
    ij = np.stack([np.minimum(i, j), np.maximum(i, j)], 1)
    _, first = np.unique(ij, axis=0, return_index=True)
    first = np.sort(first)
    return ij[first], f[first]


def response_contacts(base: Path, loaded: Path, out: Path, frame: Path | None = None) -> int:
    """Write the loaded minus the base pair forces over the union of their pairs, with the
    header of ``frame`` (default ``base``: the response lives on that configuration); returns
    the number of entries. A pair present in one state only has a zero force in the other."""
    hb, cb, _ = read_dump(base)
    hl, cl, _ = read_dump(loaded)
    hb = read_dump(frame)[0] if frame is not None else hb
    pb, fb = pair_table(cb)
    pl, fl = pair_table(cl)
    allp, inv = np.unique(np.concatenate([pb, pl]), axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    d = np.zeros((len(allp), 4))
    np.add.at(d, inv[len(pb):], fl)
    np.subtract.at(d, inv[:len(pb)], fb)
    keep = np.any(d != 0, axis=1)
    write_dump(out, hb, {"id1": allp[keep, 0], "id2": allp[keep, 1], "fnx": d[keep, 0],
                         "fny": d[keep, 1], "ftx": d[keep, 2], "fty": d[keep, 3]},
               integer=("id1", "id2"))
    return int(keep.sum())


def response_walls(base: Path, loaded: Path, out: Path, frame: Path | None = None,
                   atoms: Path | None = None, profiled: tuple[str, ...] = (),
                   state_atoms: tuple[Path, Path] | None = None) -> int:
    """Write the loaded minus the base wall forces per atom (``fix wall/gran contacts``
    columns): flag 1 where either state touches a wall, the contact point of the state that
    touches (the walls do not move between the two), force the difference; the header of
    ``frame`` (default ``base``). A fix that only one state has counts as untouched in the
    other. With ``atoms`` (the configuration the response is read with), a contact point lies
    straight below or above its atom's centre there (the walls are the planes y = const),
    except for the fixes in ``profiled`` (a surface with a profile): their contact points are
    moved with their atoms from the state that touches (``state_atoms``: the atom dumps of
    ``base`` and ``loaded``) to ``atoms``, so each keeps its offset from the centre."""
    hb, cb, _ = read_dump(base)
    hl, cl, _ = read_dump(loaded)
    hb = read_dump(frame)[0] if frame is not None else hb
    ids = np.union1d(cb["id"], cl["id"]).astype(np.int64)
    names = [c for c in cl if c != "id"] + [c for c in cb if c != "id" and c not in cl]
    out_cols: dict[str, np.ndarray] = {"id": ids}
    rows_b = np.searchsorted(ids, cb["id"].astype(np.int64))
    rows_l = np.searchsorted(ids, cl["id"].astype(np.int64))
    to = _positions(atoms, ids) if atoms is not None else None   # read once, for every fix
    if to is not None and set(profiled) & {c.split("[")[0] for c in names}:
        if state_atoms is None:
            raise ValueError("profiled wall fixes need the atom dumps of both states")
        moved = (to - _positions(state_atoms[0], ids), to - _positions(state_atoms[1], ids))
        lx = np.subtract(*read_dump(atoms)[2][0][::-1])
    for fix in sorted({c.split("[")[0] for c in names}, key=lambda f: names.index(f + "[1]")):
        col = {k: f"{fix}[{k}]" for k in range(1, 9)}
        vb = np.zeros((len(ids), 8))
        vl = np.zeros((len(ids), 8))
        if col[1] in cb:
            vb[rows_b] = np.stack([cb[col[k]] for k in range(1, 9)], 1)
        if col[1] in cl:
            vl[rows_l] = np.stack([cl[col[k]] for k in range(1, 9)], 1)
        touch_b, touch_l = vb[:, 0] != 0, vl[:, 0] != 0
        v = np.where(touch_l[:, None], vl, vb)          # flag, point and radius
        v[:, 0] = (touch_b | touch_l).astype(float)
        v[:, 1:4] = vl[:, 1:4] - vb[:, 1:4]
        if to is not None and fix in profiled:
            move = np.where(touch_l[:, None], moved[1], moved[0])
            move[:, 0] -= lx * np.round(move[:, 0] / lx)   # x is periodic
            v[:, 4:6] += np.where((touch_b | touch_l)[:, None], move, 0.0)
        elif to is not None:
            v[:, 4] = to[:, 0]
        for k in range(1, 9):
            out_cols[col[k]] = v[:, k - 1]
    write_dump(out, hb, out_cols, integer=("id",))
    return len(ids)


def _positions(atoms: Path, ids: np.ndarray) -> np.ndarray:
    """(x, y) of the atoms ``ids`` in an atom dump."""
    _, ca, _ = read_dump(atoms)
    at = np.searchsorted(ca["id"].astype(np.int64), ids)
    return np.stack([ca["x"][at], ca["y"][at]], 1)


def grain_facts(atoms: Path, contacts: Path, walls: Path | None = None,
                load: Path | None = None) -> dict:
    """Independent facts of one state from its raw files: grain count, area fraction, mean
    contact number z of the grains with contacts, force balance per grain and the sign of
    the normal forces (repulsive: along the branch vector from the neighbour)."""
    head, a, _ = read_dump(atoms)
    _, c, _ = read_dump(contacts)
    ids = a["id"].astype(np.int64)
    order = np.argsort(ids)
    pos = np.stack([a["x"], a["y"]], 1)[order]
    rad = a["radius"][order]
    ij, f = pair_table(c)
    gi, gj = np.searchsorted(ids[order], ij[:, 0]), np.searchsorted(ids[order], ij[:, 1])
    lx, ly, xy = cell(head)
    branch = pos[gi] - pos[gj]
    periodic_y = walls is None
    if periodic_y:       # the image across the top of a tilted cell is shifted by xy
        k = np.round(branch[:, 1] / ly)
        branch[:, 1] -= ly * k
        branch[:, 0] -= xy * k
    branch[:, 0] -= lx * np.round(branch[:, 0] / lx)       # x is periodic in every kind
    net = np.zeros((len(ids), 2))
    ftot = f[:, :2] + f[:, 2:]
    np.add.at(net, gi, ftot)
    np.subtract.at(net, gj, ftot)
    count = np.bincount(np.concatenate([gi, gj]), minlength=len(ids))
    mags = [np.hypot(ftot[:, 0], ftot[:, 1])]
    height = ly
    if walls is not None:
        _, w, _ = read_dump(walls)
        gw = np.searchsorted(ids[order], w["id"].astype(np.int64))
        for fix in sorted({c.split("[")[0] for c in w if c.endswith("[1]")}):
            on = w[f"{fix}[1]"] != 0
            fw = np.stack([w[f"{fix}[2]"], w[f"{fix}[3]"]], 1)[on]
            np.add.at(net, gw[on], fw)
            np.add.at(count, gw[on], 1)
            mags.append(np.hypot(fw[:, 0], fw[:, 1]))
        height = float(np.max(w["f_wtop[6]"][w["f_wtop[1]"] != 0]))
    if load is not None:
        _, ld, _ = read_dump(load)
        gl = np.searchsorted(ids[order], ld["id"].astype(np.int64))
        np.add.at(net, gl, np.stack([ld["fx"], ld["fy"]], 1))
    fmean = float(np.concatenate(mags).mean())
    bearing = count > 0
    res = np.hypot(net[:, 0], net[:, 1])[bearing] / fmean
    # repulsive: along the branch vector from the neighbour; a grazing contact at zero overlap
    # may carry a force of rounding size (1e-12) either way
    fn_along = np.einsum("ij,ij->i", f[:, :2], branch) / np.hypot(branch[:, 0], branch[:, 1])
    return {"grains": int(len(ids)), "pair_contacts": int(len(ij)),
            "area_fraction": float(np.pi * np.sum(rad**2) / (lx * height)),
            "rattlers": int((~bearing).sum()),
            "z": float(count[bearing].mean()),
            "mean_force": fmean,
            "balance_median": float(np.median(res)), "balance_max": float(res.max()),
            "tensile_normal_forces": int((fn_along < -1e-9 * fmean).sum()),
            **({"tilt_xy": xy, "shear_strain": xy / ly} if xy else {})}


def max_shift(a: Path, b: Path) -> float:
    """The largest displacement of a grain between two atom dumps (same ids, periodic x)."""
    _, ca, bounds = read_dump(a)
    _, cb, _ = read_dump(b)
    lx = bounds[0][1] - bounds[0][0]
    dx = ca["x"] - cb["x"]
    dx -= lx * np.round(dx / lx)
    return float(np.hypot(dx, ca["y"] - cb["y"]).max())
