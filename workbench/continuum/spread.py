"""How a point load spreads with depth, from moments of the profile (docs/theory.md §6).

The peak tracks of response.py read the shape of σ_nn(a; z); the moments read where the load
goes. At each depth: the load ∫σ da, its centroid and its RMS lateral spread about it. Under
a patch of width b on a homogeneous half-plane, variances add (the profile is the patch
convolved with a self-similar point-load response), so spread² = b²/12 + (c z)²: the RMS
spread grows like z exactly, however anisotropic F is, even where a strongly anisotropic
fabric keeps the peak itself as narrow as the patch (its near field, z ≪ b sqrt(λmax/λmin)).
Rays are told apart by what their offsets explain: two peaks diverging from the patch carry
the spread themselves; a single collimated beam carries none of it.

Labels, from the numbers only: a depth counts when its main peak spans at least
MIN_PEAK_SAMPLES samples; fewer than MIN_DEPTHS such depths give no label.
"""

from __future__ import annotations

import numpy as np

from workbench.continuum import response

#: depths (resolved ones) a label needs
MIN_DEPTHS = 6
#: samples across a peak's half width for its depth to count as resolved
MIN_PEAK_SAMPLES = 4
#: a track's width fit decides only when its RMS relative residual is at most this
MAX_RESIDUAL = 0.15
#: rays explain the spread when their offsets carry at least this share of the variance
RAY_SHARE = 0.5


def moments(a: np.ndarray, profiles: np.ndarray) -> dict:
    """Per depth: the load ∫σ da, centroid and RMS spread about it (trapezoid rule)."""
    w = np.asarray(profiles, float)
    load = np.trapezoid(w, a, axis=1)
    safe = np.where(load != 0, load, np.nan)
    centroid = np.trapezoid(w * a, a, axis=1) / safe
    var = np.trapezoid(w * (a[None, :] - centroid[:, None]) ** 2, a, axis=1) / safe
    return {"load": load, "centroid": centroid, "rms": np.sqrt(np.where(var > 0, var, np.nan))}


def _listed(v: np.ndarray) -> list:
    return [float(x) if np.isfinite(x) else None for x in np.asarray(v, float)]


def resolved_depths(rows: list[dict], da: float) -> np.ndarray:
    """Depths whose widest peak is resolved by the profile's sampling."""
    return np.array([bool(r["widths"]) and max(r["widths"]) >= MIN_PEAK_SAMPLES * da
                     for r in rows])


def explained_share(rows: list[dict], centroid: np.ndarray, load: np.ndarray,
                    var: np.ndarray) -> float:
    """Mean over depths of the variance the peaks' offsets explain (each peak carrying
    about height × FWHM of the load), over the RMS spread's variance."""
    shares = []
    for r, c, f, v in zip(rows, centroid, load, var, strict=True):
        if not r["peaks"] or not (np.isfinite(c) and f > 0 and v > 0):
            continue
        x = np.array(r["offsets"])
        wt = np.array(r["heights"]) * np.array(r["widths"]) / f
        shares.append(float(np.sum(wt * (x - c) ** 2) / v))
    return float(np.mean(shares)) if shares else 0.0


def near_field_depth(patch: float, anisotropy: float) -> float:
    """Depth above which a fabric with λmin/λmax = anisotropy keeps a patch's peak as narrow
    as the patch: its narrowest modes spread by sqrt(λmin/λmax) z."""
    return float(patch / np.sqrt(max(anisotropy, 1e-300)))


def classify(rows: list[dict], tracks: list[dict], z: np.ndarray, a: np.ndarray,
             profiles: np.ndarray, centre: float, patch: float,
             anisotropy: float = 1.0) -> dict:
    """The spread numbers and the label: ``indicates`` elliptic (elastic-like), hyperbolic
    (ray-like) or None (not enough resolved depths), with the pattern that decided. A
    track's width tells rays from beams only below near_field_depth (with the fabric's
    λmin/λmax, the mean one for a varying fabric)."""
    da = float(a[1] - a[0])
    mom = moments(a - centre, profiles)
    rms, cen = mom["rms"], mom["centroid"]
    ok = resolved_depths(rows, da) & np.isfinite(rms)
    near = near_field_depth(patch, anisotropy)
    out = {**{k: _listed(v) for k, v in mom.items()}, "resolved_depths": int(ok.sum()),
           "depths_needed": MIN_DEPTHS, "near_field_depth": near}
    fit = response.fit_width(z[ok], rms[ok]) if ok.sum() >= 3 else None
    out["rms_fit"] = fit
    if ok.sum() < MIN_DEPTHS:
        return {**out, "indicates": None,
                "pattern": f"{int(ok.sum())} resolved depths of the {MIN_DEPTHS} a label "
                           "needs: no label"}
    kept = [r for r, k in zip(rows, ok, strict=True) if k]
    share = explained_share(kept, cen[ok], mom["load"][ok], rms[ok] ** 2)
    out["ray_explained_share"] = share

    def established(t, kinds, beta_max):
        f = t.get("width_fit")
        return (t["kind"] in kinds and len(t["depths"]) >= MIN_DEPTHS and f is not None
                and max(t["depths"]) >= near and f["residual"] <= MAX_RESIDUAL
                and f["beta"] <= beta_max and t.get("height_share", 0) >= response.MIN_SHARE)

    rays = [t for t in tracks if established(t, ("ray",), response.RAY_BETA)]
    central = [t for t in tracks if established(t, ("central",), response.CENTRAL_BETA)]
    beta = None if fit is None else fit["beta"]
    grows = fit is not None and fit["growth"] >= response.MIN_GROWTH
    if rays and not grows:
        return {**out, "indicates": "hyperbolic",
                "pattern": "ray-like: a ray from the patch that does not spread, nor does "
                           "the load (RMS spread constant)"}
    if rays and share >= RAY_SHARE:
        return {**out, "indicates": "hyperbolic",
                "pattern": (f"ray-like: rays narrower than their offset carry "
                            f"{share:.0%} of the spread")}
    if central and not grows:
        return {**out, "indicates": "hyperbolic",
                "pattern": "ray-like: a vertical ray under the patch, the RMS spread does "
                           "not grow"}
    if grows and beta >= 1 - response.ELASTIC_BETA:
        return {**out, "indicates": "elliptic",
                "pattern": f"elastic-like: RMS spread ∝ z^{beta:.2f} over "
                           f"{int(ok.sum())} resolved depths"}
    words = "constant" if not grows else f"∝ z^{beta:.2f}"
    return {**out, "indicates": "elliptic",
            "pattern": f"no ray; RMS spread {words} over {int(ok.sum())} resolved depths"}
