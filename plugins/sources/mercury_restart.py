"""Packing source ``mercury-restart``: a MercuryDPM ``.restart`` file, with its walls, periodic
and Lees–Edwards boundaries and interactions.

Every layout MercuryDPM has written is read (:mod:`._restart_format`): today's ``MercuryDPM
<version> name ...`` header (``DPMBase::write``), ``restart_version 1``, and the old
``restart_version 2``/``3`` layout of numeric particle rows. Grains are the ``Particles``
(grain k is the k-th particle line; its id the particle's ``id``); walls are the
``InfiniteWall`` definitions at their exact positions (the outward normal of MercuryDPM, the
rotation of (1, 0, 0) by the orientation quaternion, becomes the inward normal of the Packing);
walls parallel to the plane (the faces of a 2D run's slab) are not walls of the 2D packing.
``PeriodicBoundary`` and ``LeesEdwardsBoundary`` make their axes periodic. Contacts and the
forces on P come from the ``Interactions`` (``particleIds P I`` / ``particleWallIds P W``),
the contact points from ``contactPoint`` when written; a file that lists no interactions
(``Interactions 0``, or none at all) gets its contacts from geometry, which the report says.

Lees–Edwards: the image across the top of the cell is shifted by ``shift`` along x, so the
cell is the torus of the lattice (L_x, 0), (δ, L_y) with δ the shift modulo L_x (taken in
[-L_x/2, L_x/2)): the packing's ``tilt``, the same sheared cell as a tilted LAMMPS box, read
exactly whatever the shear (branch vectors and gaps are minimum images through both lattice
vectors); the report says the shift, δ and γ = δ / L_y.

The out-of-plane coordinate goes through the one planarity check (:mod:`._planar`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np

from workbench import Context, PackingSource, hookimpl
from workbench.geometry.periodic import PeriodicBox
from workbench.grains.packing import Packing, Wall

from ._planar import SlabParams, planar
from ._restart_format import Restart, layout_of, read_restart
from ._text import fail, first_of_pairs, head_lines


class MercuryRestartParams(SlabParams):
    restart: str
    plane: Literal["xy", "xz"] = "xy"
    #: periodic x, y; default: the restart's own periodic and Lees-Edwards boundaries
    periodic: list[bool] | None = None
    mu: float | None = None


def restart_walls(r: Restart, c: int, path: Path) -> tuple[list[Wall], dict[int, int], list]:
    """The restart's plane walls in the plane of axes (0, c): Walls, MercuryDPM wall index →
    Wall index, and the names of walls parallel to the plane (left out)."""
    walls, index, parallel = [], {}, []
    for k, w in enumerate(r.walls):
        n_in = np.array([w.normal[0], w.normal[c]])
        out = w.normal[3 - c]
        if np.hypot(*n_in) < 1e-9:
            parallel.append(w.name)
            continue
        if abs(out) > 1e-9:
            raise fail(path, f"wall {w.name} is tilted out of the {'xyz'[0]}{'xyz'[c]} plane "
                             f"(normal {w.normal.round(6).tolist()}); only walls normal to "
                             "the plane are read")
        n_in = n_in / np.hypot(*n_in)
        index[k] = len(walls)
        walls.append(Wall(w.name, (float(w.point[0]), float(w.point[c])),
                          (float(-n_in[0]), float(-n_in[1]))))
    return walls, index, parallel


def lees_edwards_tilt(r: Restart) -> float:
    """δ: the offset across the top of the Lees-Edwards cell modulo its width, in
    [-L_x/2, L_x/2) (0 without one)."""
    le = r.lees_edwards
    if le is None:
        return 0.0
    lx = le["right"] - le["left"]
    return float(np.mod(le["shift"] + 0.5 * lx, lx) - 0.5 * lx)


class MercuryRestartSource(PackingSource):
    name = "mercury-restart"
    description = ("MercuryDPM .restart file (particles, walls, periodic and Lees-Edwards "
                   "boundaries, interactions)")
    Params = MercuryRestartParams
    file_key = "restart"
    contacts_key = None
    generic = False

    @classmethod
    def can_open(cls, path: Path) -> bool:
        lines = [ln for ln in head_lines(path, 5) if ln.strip()]
        return bool(lines) and layout_of(lines[0]) is not None

    def load(self, params: MercuryRestartParams, context: Context) -> Packing:
        path = context.resolve(params.restart)
        if params.periodic is not None and len(params.periodic) != 2:
            raise fail(path, f"periodic must be two flags [x, y], got {params.periodic}")
        r = read_restart(path)
        c = 2 if params.plane == "xz" else 1
        if r.other_walls:
            raise fail(path, "only plane walls (InfiniteWall) are read; this restart also has "
                             f"{', '.join(r.other_walls[:3])}")
        walls, wall_index, parallel = restart_walls(r, c, path)
        b = r.box
        ax = "xyz"[c]
        box = [b["xMin"], b[f"{ax}Min"], b["xMax"], b[f"{ax}Max"]]
        for d, axis in ((0, 0), (1, c)):
            if axis in r.periodic:
                box[d], box[d + 2] = r.periodic[axis]
        periodic = (tuple(bool(v) for v in params.periodic) if params.periodic is not None
                    else (0 in r.periodic, c in r.periodic))
        tilt = lees_edwards_tilt(r) if c == 1 and periodic[1] else 0.0
        centers = r.positions[:, [0, c]].copy()
        prov = {"file": str(path), "source": self.name, "time": r.time, "plane": params.plane,
                "format": f"MercuryDPM restart ({r.layout}, version {r.version})",
                "ids": r.particle_ids, "warnings": []}
        if parallel:
            prov["walls_parallel_to_plane"] = parallel
        fields = self._interactions(r, c, wall_index, path, prov)
        if r.lees_edwards is not None:
            ly = r.lees_edwards["up"] - r.lees_edwards["down"]
            prov["lees_edwards"] = {"shift": r.lees_edwards["shift"], "tilt": tilt,
                                    "shear": tilt / ly if ly > 0 else 0.0}
        okbox = box[2] > box[0] and box[3] > box[1]
        if any(periodic) and not okbox:
            raise fail(path, "periodic boundaries need a box with max > min")
        if tilt and okbox:     # grains into the cell's rectangle (a fundamental domain)
            centers = PeriodicBox.from_box(box, periodic, tilt).wrap(centers)
        packing = Packing(centers=centers, radii=r.radii, box=tuple(box) if okbox else None,
                          periodic=periodic, walls=tuple(walls), mu=params.mu,
                          provenance=prov, tilt=tilt if okbox else 0.0, **fields)
        return planar(packing, r.positions[:, 3 - c], params, "xyz"[3 - c])

    @staticmethod
    def _interactions(r: Restart, c: int, wall_index: dict[int, int], path: Path,
                      prov: dict) -> dict:
        if r.kinds is None or len(r.kinds) == 0:
            prov["contacts_from"] = "geometry: the restart lists no interactions"
            return {}
        order = np.argsort(r.particle_ids)
        known = r.particle_ids[order]

        def index(ids: np.ndarray, lines: np.ndarray) -> np.ndarray:
            pos = np.minimum(np.searchsorted(known, ids), len(known) - 1)
            bad = known[pos] != ids
            if bad.any():
                k = int(np.argmax(bad))
                raise fail(path, f"interaction names particle {int(ids[k])}, which is not in "
                                 "the Particles section", int(lines[k]))
            return order[pos]

        lines = r.interaction_lines
        pw = r.kinds == 1
        wid = {w.wall_id: k for k, w in enumerate(r.walls)}
        p = index(r.pids, lines)
        partner = np.where(pw, 0, r.partners)
        j = np.where(pw, 0, index(np.where(pw, known[0], partner), lines))
        wall_k = np.zeros(len(pw), np.int64)
        for k in np.flatnonzero(pw):
            rw = wid.get(int(r.partners[k]))
            if rw is None:
                raise fail(path, f"interaction names wall {int(r.partners[k])}, which is not "
                                 "in the Walls section", int(lines[k]))
            wall_k[k] = wall_index.get(rw, -1)
        off = pw & (wall_k < 0)          # contacts with walls parallel to the plane
        if off.any():
            prov["dropped_entries"] = {"wall_parallel_to_plane": int(off.sum())}
        keep = ~(pw & (wall_k < 0))
        ij = np.stack([p, np.where(pw, -1 - wall_k, j)], 1)[keep]
        forces = r.forces[keep][:, [0, c]]
        pts = r.points[keep][:, [0, c]]
        first = first_of_pairs(ij)
        out = {"contacts": ij[first], "forces": forces[first]}
        if len(pts) and np.all(np.isfinite(pts)):
            out["contact_points"] = pts[first].copy()
        dup = len(ij) - len(first)
        if dup:
            prov.setdefault("dropped_entries", {})["duplicate"] = dup
        return out


@hookimpl
def stressgeo_packing_sources():
    return [MercuryRestartSource]
