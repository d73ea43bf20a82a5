"""Is a packing read from a 3D file two-dimensional? The one check every importer calls.

The theory is planar (docs/theory.md §2): a packing is a set of disks in a plane. DEM engines
write three coordinates even for 2D runs, so every importer hands the out-of-plane coordinate
of each grain centre to :func:`to_plane`, which measures

* the **spread of the centres** across the plane, against the mean radius: the smallest of the
  spreads of the centres, of the grains' bottoms (centre minus radius: a monolayer resting on a
  floor) and of their tops (a monolayer under a lid);
* the **tilt of the contact normals** out of the plane (from the centres of the listed
  contacts: a planar packing's normals lie in the plane).

A packing is planar when that spread is at most ``PLANAR_TOLERANCE`` (a tenth) of the mean
radius. A packing that is not is never flattened silently: it is refused with one line naming
the spread and the tilt, or, with an explicit slab ``[z0, z1]``, read as the grains whose
centres lie in the slab, the contacts among them and their wall contacts; what was left out is
counted in the report (``packing.slab``) and in a warning.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from workbench.errors import PackingError
from workbench.geometry.periodic import minimum_image
from workbench.grains.packing import Packing

#: largest spread of the centres (or of the bottoms or tops) across the plane, in mean radii,
#: of a packing read as planar
PLANAR_TOLERANCE = 0.1


@dataclass(frozen=True)
class OutOfPlane:
    """How far a packing leaves its plane."""

    axis: str
    low: float                 # smallest and largest out-of-plane centre coordinate
    high: float
    spread: float              # the smallest of the centre, bottom and top spreads
    scale: float               # the mean radius (half the median neighbour distance without)
    tilt_max: float | None     # largest angle of a contact normal out of the plane, degrees
    tilt_rms: float | None

    @property
    def planar(self) -> bool:
        return self.spread <= PLANAR_TOLERANCE * self.scale

    def describe(self) -> str:
        s = (f"grain centres spread over {self.axis} = {self.low:.6g} .. {self.high:.6g} "
             f"({self.spread / self.scale:.3g} mean radii across the plane, where a 2D "
             f"packing's centres, bottoms or tops lie within {PLANAR_TOLERANCE:g})")
        if self.tilt_max is not None:
            s += (f" and contact normals leave the plane by up to {self.tilt_max:.0f}° "
                  f"(rms {self.tilt_rms:.0f}°)")
        return s

    def summary(self) -> dict:
        return {"axis": self.axis, "range": [self.low, self.high],
                "spread_in_mean_radii": self.spread / self.scale,
                "tolerance_in_mean_radii": PLANAR_TOLERANCE, "planar": self.planar,
                "normal_tilt_max_deg": self.tilt_max, "normal_tilt_rms_deg": self.tilt_rms}


def measure(packing: Packing, out: np.ndarray, axis: str = "z") -> OutOfPlane:
    """The out-of-plane spread of ``packing`` whose centres have the third coordinate ``out``."""
    out = np.asarray(out, float).reshape(-1)
    r = packing.radii
    if r is not None:
        scale = float(r.mean())
        spread = float(min(np.ptp(out), np.ptp(out - r), np.ptp(out + r)))
    else:
        scale = _half_neighbour_distance(packing.centers, out)
        spread = float(np.ptp(out))
    tilt_max = tilt_rms = None
    ij = packing.contacts
    if ij is not None:
        g = ij[ij[:, 1] >= 0]
        if len(g):
            d = minimum_image(packing.centers[g[:, 1]] - packing.centers[g[:, 0]],
                              packing.periodic_box)
            dz = out[g[:, 1]] - out[g[:, 0]]
            ang = np.degrees(np.arctan2(np.abs(dz), np.hypot(d[:, 0], d[:, 1])))
            tilt_max, tilt_rms = float(ang.max()), float(np.sqrt(np.mean(ang ** 2)))
    return OutOfPlane(axis, float(out.min()), float(out.max()), spread, max(scale, 1e-300),
                      tilt_max, tilt_rms)


def _half_neighbour_distance(xy: np.ndarray, out: np.ndarray) -> float:
    from scipy.spatial import cKDTree

    if len(xy) < 2:
        return 1.0
    pts = np.column_stack([xy, out])
    d, _ = cKDTree(pts).query(pts, k=2)
    return 0.5 * float(np.median(d[:, 1])) or 1.0


def to_plane(packing: Packing, out: np.ndarray | None, *, axis: str = "z",
             slab: list[float] | tuple[float, float] | None = None) -> Packing:
    """The planar packing: ``packing`` itself when its centres' out-of-plane coordinates
    ``out`` lie in one plane, its slab ``[z0, z1]`` when one is given, else PackingError.

    ``out`` is None when the file gives no out-of-plane coordinate (then nothing can be
    checked, which the report says)."""
    src = packing.provenance.get("file", "packing")
    prov = packing.provenance
    if out is None:
        if slab is not None:
            raise PackingError(f"{src}: slab = {list(slab)} is given, but the file has no "
                               f"{axis} coordinate to cut a slab from")
        prov["planarity"] = {"axis": axis, "checked": False,
                             "why": f"the file gives no {axis} coordinate"}
        return packing
    out = np.asarray(out, float).reshape(-1)
    if out.shape != (packing.n_grains,):
        raise PackingError(f"internal: {len(out)} out-of-plane coordinates for "
                           f"{packing.n_grains} grains")
    m = measure(packing, out, axis)
    if slab is None:
        if not m.planar:
            raise PackingError(
                f"{src}: a 3D packing, not read as 2D: {m.describe()}; give [packing] slab = "
                f"[{axis}0, {axis}1] to read the grains whose centres lie in that slab (the "
                f"contacts among them and their wall contacts), or export a 2D run")
        prov["planarity"] = {**m.summary(), "checked": True}
        return packing
    return _slab(packing, out, m, _checked_slab(slab, src, axis))


def _checked_slab(slab, src: str, axis: str) -> tuple[float, float]:
    vals = list(slab)
    if len(vals) != 2 or not all(np.isfinite(vals)) or not vals[0] < vals[1]:
        raise PackingError(f"{src}: slab must be [{axis}0, {axis}1] with {axis}0 < {axis}1, "
                           f"got {vals}")
    return float(vals[0]), float(vals[1])


def _slab(packing: Packing, out: np.ndarray, m: OutOfPlane, slab: tuple[float, float]
          ) -> Packing:
    src = packing.provenance.get("file", "packing")
    z0, z1 = slab
    inside = (out >= z0) & (out <= z1)
    k = int(inside.sum())
    if k == 0:
        raise PackingError(f"{src}: no grain centre lies in slab = [{z0:g}, {z1:g}]; the "
                           f"centres span {m.axis} = {m.low:.6g} .. {m.high:.6g}")
    new = -np.ones(packing.n_grains, np.int64)
    new[inside] = np.arange(k)
    fields: dict = {}
    n_cut = kept_c = 0
    if packing.contacts is not None:
        ij = packing.contacts
        wall = ij[:, 1] < 0
        keep = inside[ij[:, 0]] & (wall | inside[np.where(wall, 0, ij[:, 1])])
        n_cut = int((~keep).sum())
        kept_c = int(keep.sum())
        sub = ij[keep].copy()
        sub[:, 0] = new[sub[:, 0]]
        g = sub[:, 1] >= 0
        sub[g, 1] = new[sub[g, 1]]
        fields["contacts"] = sub
        for name in ("contact_points", "normals", "forces"):
            v = getattr(packing, name)
            fields[name] = None if v is None else v[keep]
    prov = dict(packing.provenance)
    for key, v in packing.provenance.items():
        if isinstance(v, np.ndarray) and v.shape[:1] == (packing.n_grains,):
            prov[key] = v[inside]
    info = {**m.summary(), "checked": True, "slab": [z0, z1], "grains": k,
            "grains_outside": int(packing.n_grains - k), "contacts_kept": kept_c,
            "contacts_left_out": n_cut}
    prov["planarity"] = info
    prov["slab"] = {key: info[key] for key in ("slab", "grains", "grains_outside",
                                               "contacts_kept", "contacts_left_out")}
    prov["warnings"] = list(prov.get("warnings", [])) + [
        f"read as the slab {m.axis} = [{z0:g}, {z1:g}] of a 3D packing ({m.describe()}): "
        f"{k} of {packing.n_grains} grains have their centre in it, {kept_c} contacts among "
        f"them and with walls are kept; {packing.n_grains - k} grains outside and {n_cut} "
        "contacts that reach them are left out (their forces act on the slab but are not in "
        "its network)"]
    return replace(packing, centers=packing.centers[inside],
                   radii=None if packing.radii is None else packing.radii[inside],
                   provenance=prov, **fields)
