"""A packing of grains: what every packing source produces (docs/theory.md §2).

Grains (centres, radii when known), contacts (pairs, contact points, normals, forces when
known), the container (box, periodic flags, walls), the friction coefficient and where the
data came from. Arrays are validated on construction, so a malformed import fails at once
with a message naming what is wrong.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from workbench.errors import PackingError
from workbench.geometry.periodic import PeriodicBox


@dataclass(frozen=True)
class Wall:
    """A straight wall: points r with (r - point)·normal = 0; normal points into the packing.

    A ``profiled`` wall is a rigid surface that is not one line (a curved or stepped platen):
    its contacts carry their own points and normals, and ``point``, ``normal`` give only its
    mean position and facing (for drawing and naming, never for a contact's geometry)."""

    name: str
    point: tuple[float, float]
    normal: tuple[float, float]
    profiled: bool = False


@dataclass(frozen=True)
class Packing:
    """Grains and their contacts.

    Contacts are pairs (i, j) of grain indices; j < 0 marks a contact of grain i with wall
    number -1 - j (walls list). ``forces[c]`` is the force on grain i from its partner at
    contact c (global x, y components); on grain j it is the opposite.
    """

    centers: np.ndarray                        # (N, 2)
    radii: np.ndarray | None = None            # (N,)
    contacts: np.ndarray | None = None         # (M, 2) int
    contact_points: np.ndarray | None = None   # (M, 2)
    normals: np.ndarray | None = None          # (M, 2) unit, from i towards j
    forces: np.ndarray | None = None           # (M, 2) on grain i
    box: tuple[float, float, float, float] | None = None  # xmin, ymin, xmax, ymax
    periodic: tuple[bool, bool] = (False, False)
    walls: tuple[Wall, ...] = ()
    mu: float | None = None
    provenance: dict = field(default_factory=dict)
    #: a sheared periodic cell: the image across the top is shifted by ``tilt`` along x
    #: (LAMMPS' triclinic tilt factor xy; the lattice (L_x, 0), (tilt, L_y))
    tilt: float = 0.0

    def __post_init__(self):
        src = self.provenance.get("file", "packing")

        def fail(msg):
            raise PackingError(f"{src}: {msg}")

        c = np.asarray(self.centers, dtype=float)
        if c.ndim != 2 or c.shape[1] != 2 or len(c) == 0:
            fail(f"grain centres must be an (N, 2) array with N ≥ 1, got shape {c.shape}")
        if not np.all(np.isfinite(c)):
            fail(f"grain {int(np.argwhere(~np.isfinite(c))[0, 0])} has a non-finite centre")
        object.__setattr__(self, "centers", c)
        n = len(c)
        if self.radii is not None:
            r = np.asarray(self.radii, dtype=float).reshape(-1)
            if r.shape != (n,):
                fail(f"{len(r)} radii for {n} grains")
            bad = ~(np.isfinite(r) & (r > 0))
            if bad.any():
                k = int(np.argmax(bad))
                fail(f"grain {k} has radius {r[k]!r}; radii must be positive")
            object.__setattr__(self, "radii", r)
        if self.contacts is not None:
            ij = np.asarray(self.contacts)
            if ij.size == 0:
                ij = ij.reshape(0, 2)
            if ij.ndim != 2 or ij.shape[1] != 2:
                fail(f"contacts must be an (M, 2) array of grain indices, got {ij.shape}")
            if not np.issubdtype(ij.dtype, np.integer):
                if not np.all(ij == np.round(ij)):
                    fail("contact grain indices must be integers")
            ij = ij.astype(np.int64)
            m = len(ij)
            if np.any(ij[:, 0] < 0) or np.any(ij >= n):
                k = int(np.argmax((ij[:, 0] < 0) | (ij >= n).any(axis=1)))
                fail(f"contact {k} names grains {tuple(ij[k])}, outside 0..{n - 1} "
                     "(only the second index may be negative, for a wall)")
            if np.any(ij[:, 1] < -len(self.walls)) and self.walls:
                fail("a contact names a wall that does not exist")
            if np.any(ij[:, 0] == ij[:, 1]):
                fail(f"contact {int(np.argmax(ij[:, 0] == ij[:, 1]))} joins a grain to itself")
            object.__setattr__(self, "contacts", ij)
            for name in ("contact_points", "normals", "forces"):
                v = getattr(self, name)
                if v is None:
                    continue
                v = np.asarray(v, dtype=float)
                if v.shape != (m, 2):
                    fail(f"{name} must be ({m}, 2) for {m} contacts, got {v.shape}")
                if not np.all(np.isfinite(v)):
                    fail(f"{name} has non-finite values")
                object.__setattr__(self, name, v)
        else:
            for name in ("contact_points", "normals", "forces"):
                if getattr(self, name) is not None:
                    fail(f"{name} given without contacts")
        if self.box is not None:
            b = tuple(float(v) for v in self.box)
            if len(b) != 4 or not (b[2] > b[0] and b[3] > b[1]):
                fail(f"box must be (xmin, ymin, xmax, ymax) with max > min, got {self.box}")
            object.__setattr__(self, "box", b)
        if any(self.periodic) and self.box is None:
            fail("a periodic packing needs a box")
        object.__setattr__(self, "tilt", float(self.tilt))
        if self.tilt and not (np.isfinite(self.tilt) and self.box is not None
                              and self.periodic[1]):
            fail(f"a tilted cell (tilt {self.tilt!r}) needs a box with a periodic y axis")
        if self.mu is not None and not (self.mu >= 0):
            fail(f"friction coefficient mu = {self.mu} must be ≥ 0")

    @property
    def n_grains(self) -> int:
        return len(self.centers)

    @property
    def periodic_box(self) -> PeriodicBox | None:
        """The box as a torus along its periodic axes, or None when no axis is periodic."""
        return PeriodicBox.from_box(self.box, self.periodic, self.tilt)

    @property
    def has_forces(self) -> bool:
        return self.forces is not None

    def summary(self) -> dict:
        """The report's ``packing`` section: where the grains came from (importer, file, the
        frame's timestep or time, the timesteps averaged over) and the importer's warnings."""
        p = self.provenance
        out = {"n_grains": self.n_grains,
               "contacts_listed": None if self.contacts is None else int(len(self.contacts)),
               "has_forces": self.has_forces, "walls": [w.name for w in self.walls]}
        for key in ("importer", "importers_tried", "source", "file", "contacts_file",
                    "walls_file", "frame", "timestep", "timesteps", "time", "plane",
                    "empty_frames_skipped", "format", "planarity", "slab", "clumps",
                    "lees_edwards", "walls_from", "contacts_from", "walls_parallel_to_plane"):
            if key in p:
                out[key] = p[key]
        if self.tilt:
            out["tilt"] = self.tilt
        out["warnings"] = list(p.get("warnings", []))
        return out

def contact_offset(branch: np.ndarray, ri: np.ndarray | None, rj: np.ndarray | None
                   ) -> np.ndarray:
    """Contact point minus the centre of grain i for contacts with branch vectors (K, 2).

    For disks of radii ri, rj the contact point is the middle of the overlap (or gap) along
    the line of centres, ``(|b| + ri - rj) / 2`` from grain i (MercuryDPM's convention:
    ``r_i - δ/2`` with δ the overlap); without radii, the middle of the branch vector.
    """
    d = np.hypot(branch[:, 0], branch[:, 1])
    s = 0.5 * d if ri is None else 0.5 * (d + ri - rj)
    return branch * (s / np.where(d > 0, d, 1.0))[:, None]
