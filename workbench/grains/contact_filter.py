"""Which listed contact entries are real contacts (docs/theory.md §2), one rule for every source.

DEM engines list more than contacts: LAMMPS' ``compute pair/local`` loops over the neighbour
list, so a local dump holds every pair within the skin distance, touching or not (zero force,
positive gap). A listed entry is kept when

* the packing has forces: its force is above the noise floor, ``|F| > NOISE_FLOOR`` (1e-12) times
  the median of the non-zero ``|F|`` (round-off of a rigid constraint or of a pair at touching
  distance is not a contact; a real contact's force is never 12 orders below the median); a
  kept entry whose grains are apart by more than the gap tolerance is counted under
  ``gap_with_force`` (kept, and reported as a warning: the force says contact, the geometry
  says none: a sticky neck, or a wrong radius);
* the packing has no forces but radii: the gap ``d - (r_i + r_j)`` is at most
  ``gap_tolerance (r_i + r_j)`` (wall entries: the grain's distance to the wall at most
  ``r (1 + gap_tolerance)``);
* neither: it is kept unchecked (counted under ``unchecked``).

Dropped entries are counted per reason (``zero_force``, ``gap``) so the report can say what
was removed. The default gap tolerance, 1e-3 of the radius sum, is ten times the rounding of
coordinates that dumps print with six significant digits (LAMMPS' default ``%g``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from workbench.geometry.periodic import PeriodicBox, minimum_image
from workbench.grains.packing import Packing

#: relative gap tolerance for listed entries (fraction of the radius sum)
GAP_TOLERANCE = 1e-3
#: forces at most this fraction of the median non-zero |F| are noise, not contacts
NOISE_FLOOR = 1e-12


@dataclass(frozen=True)
class EntryFilter:
    """Outcome of the real-contact rule on a packing's listed contact entries."""

    listed: int
    kept: int
    dropped: dict[str, int] = field(default_factory=dict)
    gap_with_force: int = 0
    unchecked: int = 0
    rule: str = ""

    def summary(self) -> dict:
        out = {"listed": self.listed, "kept": self.kept, "dropped": dict(self.dropped),
               "rule": self.rule}
        if self.gap_with_force:
            out["gap_with_force"] = self.gap_with_force
        if self.unchecked:
            out["unchecked"] = self.unchecked
        return out

    @property
    def warnings(self) -> list[str]:
        out = []
        if self.gap_with_force:
            out.append(f"{self.gap_with_force} contact entries carry a force although their "
                       "grains are apart by more than the gap tolerance; they are kept (a "
                       "cohesive contact's neck, or a wrong radius?)")
        if self.dropped.get("gap"):
            out.append(f"{self.dropped['gap']} of {self.listed} contact entries without a force "
                       "were dropped for a gap above the tolerance; a list measured from images "
                       "may need a larger [fabric] gap_tolerance")
        return out


def entry_gaps(packing: Packing, box: PeriodicBox | None) -> np.ndarray | None:
    """Gap of every listed entry relative to its radius sum (wall: to the radius); None
    without radii. A wall entry whose wall is not described gets gap 0 (it cannot be checked);
    at a profiled wall the gap is the distance from the centre to the listed contact point."""
    if packing.radii is None:
        return None
    ij, c, r = packing.contacts, packing.centers, packing.radii
    gaps = np.zeros(len(ij))
    grain = ij[:, 1] >= 0
    i, j = ij[grain, 0], ij[grain, 1]
    d = minimum_image(c[j] - c[i], box)
    rs = r[i] + r[j]
    gaps[grain] = (np.hypot(d[:, 0], d[:, 1]) - rs) / rs
    for k, w in enumerate(packing.walls):
        sel = ij[:, 1] == -1 - k
        if not sel.any():
            continue
        if w.profiled:      # the contact point is on the surface: its distance is the gap
            if packing.contact_points is not None:
                g = ij[sel, 0]
                dv = c[g] - packing.contact_points[sel]
                gaps[sel] = (np.hypot(dv[:, 0], dv[:, 1]) - r[g]) / r[g]
            continue
        wn = np.asarray(w.normal, float)
        wn = wn / np.hypot(*wn)
        g = ij[sel, 0]
        h = (c[g] - np.asarray(w.point, float)) @ wn
        gaps[sel] = (h - r[g]) / r[g]
    return gaps


def real_contacts(packing: Packing, box: PeriodicBox | None, *,
                  gap_tolerance: float = GAP_TOLERANCE,
                  noise_floor: float = NOISE_FLOOR) -> tuple[np.ndarray, EntryFilter]:
    """Mask of the listed entries that are real contacts, and what was dropped and why."""
    ij = packing.contacts
    m = len(ij)
    gaps = entry_gaps(packing, box)
    dropped: dict[str, int] = {}
    gap_with_force = unchecked = 0
    if packing.forces is not None:
        f = np.hypot(packing.forces[:, 0], packing.forces[:, 1])
        median = float(np.median(f[f > 0])) if np.any(f > 0) else 0.0
        keep = f > noise_floor * median
        dropped["zero_force"] = int((~keep).sum())
        rule = (f"|F| > {noise_floor:g} × median |F| = {noise_floor * median:.3g} (noise "
                "floor)" + (f"; gap ≤ {gap_tolerance:g} (r_i + r_j) checked"
                            if gaps is not None else ""))
        if gaps is not None:
            gap_with_force = int((keep & (gaps > gap_tolerance)).sum())
    elif gaps is not None:
        keep = gaps <= gap_tolerance
        dropped["gap"] = int((~keep).sum())
        rule = f"no forces: gap ≤ {gap_tolerance:g} (r_i + r_j)"
    else:
        keep = np.ones(m, bool)
        unchecked = m
        rule = "no forces and no radii: entries kept unchecked"
    info = EntryFilter(listed=m, kept=int(keep.sum()), dropped=dropped,
                       gap_with_force=gap_with_force, unchecked=unchecked, rule=rule)
    return keep, info


def keep_entries(packing: Packing, keep: np.ndarray) -> Packing:
    """The packing with only the kept contact entries."""
    if keep.all():
        return packing
    sub = {name: (None if getattr(packing, name) is None else getattr(packing, name)[keep])
           for name in ("contacts", "contact_points", "normals", "forces")}
    return replace(packing, **sub)


def dropped_entries(packing: Packing, entries: EntryFilter) -> dict:
    """The report's ``network.dropped_entries``: the real-contact rule's counts per reason,
    with what the importer itself dropped (``provenance["dropped_entries"]``, e.g. an entry
    listed twice) and the timesteps of the frames the entries came from."""
    out = entries.summary()
    for reason, count in packing.provenance.get("dropped_entries", {}).items():
        out["dropped"][reason] = out["dropped"].get(reason, 0) + int(count)
    out["listed"] += sum(int(v) for v in packing.provenance.get("dropped_entries", {}).values())
    out["dropped_total"] = int(sum(out["dropped"].values()))
    if entries.warnings:
        out["warnings"] = entries.warnings
    return out
