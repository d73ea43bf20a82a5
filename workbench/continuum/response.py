"""Reading a point-load response: peaks, tracks across depths, widths (docs/theory.md §6).

The normal stress σ_nn(a; z) across a layer at several depths z below a loaded patch. At each
depth the peaks (prominence above a fraction of the profile's maximum) give offsets from the
patch centre and full widths at half maximum. Peaks are linked from depth to depth (nearest
offsets, one-to-one) into tracks, so that a ray (offset moving with depth, pointing back at
the patch) is told from a channel locked to the fabric (offset fixed off the patch).

Widths are fitted with the patch's own width allowed for, w² = w0² + (c z)^{2β}: for each β
on a grid, a non-negative linear least-squares fit in (w0², c^{2β}) with relative weights,
keeping the β of least residual. (An elastic half-plane under a patch of width b has
FWHM ≈ b near the surface and 1.29 z deep down; a plain log-log fit reads that as β ≈ 0.7.)

The thresholds below are the ones the labels of spread.py read: a ray's width must grow
slower than its offset (β ≤ RAY_BETA, so w/x_p → 0), a vertical one not at all (β ≤
CENTRAL_BETA), elastic-like spreading is β within ELASTIC_BETA of 1.
"""

from __future__ import annotations

import numpy as np

#: a track "moves" when its offset drifts by more than this fraction of its mean width over
#: the depths measured
MOVE_FRACTION = 0.25
#: rays narrower than their offset grows: β at most this
RAY_BETA = 0.75
#: a central (vertical) ray: β at most this
CENTRAL_BETA = 0.25
#: elastic-like widths: |β - 1| at most this
ELASTIC_BETA = 0.15
#: largest |dx_p/dz| a track can have between its first two depths
MAX_SLOPE = 2.0
#: a track decides only if its peaks reach this share of the profile maximum on average
MIN_SHARE = 0.3
#: a width "grows" when its growing part reaches this share of the deepest width
MIN_GROWTH = 0.2
#: the β grid of the width fit
BETAS = np.linspace(0.0, 2.0, 401)


def fit_width(z: np.ndarray, w: np.ndarray) -> dict | None:
    """w² = w0² + (c z)^{2β} fitted to widths w at depths z (finite, positive ones; at least
    three). Returns beta, w0, c, growth (the share of the deepest width that grows with z) and
    the RMS relative residual; beta = 0 when the growth is below MIN_GROWTH."""
    z, w = np.asarray(z, float), np.asarray(w, float)
    ok = np.isfinite(w) & (w > 0) & np.isfinite(z) & (z > 0)
    z, w = z[ok], w[ok]
    if len(z) < 3:
        return None
    from scipy.optimize import nnls

    zs = z / z.max()
    best = None
    for b in BETAS:
        A = np.column_stack([np.ones_like(zs), zs ** (2 * b)]) / w[:, None] ** 2
        x, r = nnls(A, np.ones_like(zs))
        if best is None or r < best[0] * (1 - 1e-9) - 1e-15:
            best = (r, float(b), x)
    r, b, (w02, B) = best
    growth = float(np.sqrt(B) / w.max())
    if B <= 0 or b == 0.0 or growth < MIN_GROWTH:
        b = 0.0  # the width does not measurably grow over these depths
    c = float(B ** (1 / (2 * b)) / z.max()) if b > 0 else 0.0
    return {"beta": b, "w0": float(np.sqrt(w02)), "c": c, "growth": growth,
            "residual": float(r / np.sqrt(len(z)))}


def find_peaks_rows(a: np.ndarray, profiles: np.ndarray, z: np.ndarray, centre: float,
                    prominence: float) -> list[dict]:
    """Per depth: peak offsets from the centre, FWHM widths, heights; profile max and min."""
    from scipy.signal import find_peaks, peak_widths

    da = a[1] - a[0]
    rows = []
    for zk, s in zip(z, profiles, strict=True):
        peaks, _ = find_peaks(s, prominence=prominence * max(s.max(), 1e-300))
        widths = peak_widths(s, peaks, rel_height=0.5)[0] * da if len(peaks) else np.array([])
        rows.append({"z": float(zk), "peaks": int(len(peaks)),
                     "offsets": [float(a[p] - centre) for p in peaks],
                     "widths": [float(v) for v in widths],
                     "heights": [float(s[p]) for p in peaks],
                     "max": float(s.max()), "min": float(s.min())})
    return rows


def link_tracks(rows: list[dict]) -> list[list[tuple[int, int]]]:
    """Tracks as lists of (depth index, peak index): peaks of consecutive depths linked
    one-to-one by least distance to where each track is headed (its last offset moved on by
    its last slope), when that distance is below the larger width plus the depth step times
    MAX_SLOPE (first step) or half the depth step (later steps)."""
    from scipy.optimize import linear_sum_assignment

    tracks: list[list[tuple[int, int]]] = []
    open_: dict[int, int] = {}  # peak index at the previous depth -> track
    for k, row in enumerate(rows):
        new: dict[int, int] = {}
        if k and open_ and row["peaks"]:
            prev = rows[k - 1]
            dz = row["z"] - prev["z"]
            ends = sorted(open_)
            head, slack = [], []
            for pi in ends:
                t = tracks[open_[pi]]
                x1 = prev["offsets"][pi]
                if len(t) >= 2:
                    k0, j0 = t[-2]
                    slope = (x1 - rows[k0]["offsets"][j0]) / (prev["z"] - rows[k0]["z"])
                    head.append(x1 + slope * dz)
                    slack.append(0.5 * dz)
                else:
                    head.append(x1)
                    slack.append(MAX_SLOPE * dz)
            pw = np.array([prev["widths"][pi] for pi in ends])
            no, nw = np.array(row["offsets"]), np.array(row["widths"])
            cost = np.abs(np.array(head)[:, None] - no[None, :])
            gate = np.maximum(pw[:, None], nw[None, :]) + np.array(slack)[:, None]
            big = cost.max() + gate.max() + 1.0
            i, j = linear_sum_assignment(np.where(cost <= gate, cost, big))
            for r, nj in zip(i, j, strict=True):
                if cost[r, nj] <= gate[r, nj]:
                    t = open_[ends[r]]
                    tracks[t].append((k, int(nj)))
                    new[int(nj)] = t
        for j in range(row["peaks"]):
            if j not in new:
                tracks.append([(k, j)])
                new[j] = len(tracks) - 1
        open_ = new
    return tracks


def describe_track(rows: list[dict], track: list[tuple[int, int]], patch: float,
                   da: float) -> dict:
    """Offsets, widths and what the track is: ray, drifting, channel or central."""
    z = np.array([rows[k]["z"] for k, _ in track])
    x = np.array([rows[k]["offsets"][j] for k, j in track])
    w = np.array([rows[k]["widths"][j] for k, j in track])
    h = np.array([rows[k]["heights"][j] for k, j in track])
    out = {"depths": z.tolist(), "offsets": x.tolist(), "widths": w.tolist(),
           "heights": h.tolist()}
    if len(z) < 3:
        return {**out, "kind": "short", "slope": None, "intercept": None, "drift": None,
                "width_fit": None}
    slope, x0 = np.polyfit(z, x, 1)
    drift = float(abs(slope) * (z.max() - z.min()))
    moves = drift > max(MOVE_FRACTION * float(w.mean()), 2 * da)
    if moves:
        # a ray comes from the patch: its line x0 + s z passes within the patch (or within a
        # half of its shallowest offset)
        points_back = abs(x0) <= max(0.5 * patch, 0.5 * abs(slope) * z.min(), 2 * da)
        kind = "ray" if points_back else "drifting"
    else:
        kind = "central" if abs(x.mean()) <= max(0.5 * patch, 0.5 * w.mean(), 2 * da) \
            else "channel"
    fit = fit_width(z, w)
    if fit is not None:
        # whether the width grows can be told only below the patch's own width
        fit["informative"] = bool(z.max() >= patch)
    share = float(np.mean(h / np.array([rows[k]["max"] for k, _ in track])))
    return {**out, "kind": kind, "slope": float(slope), "intercept": float(x0),
            "drift": drift, "height_share": share, "width_fit": fit}


def _width_words(beta: float | None, growth: float) -> str:
    if beta is None:
        return "width not measurable"
    if growth < MIN_GROWTH:
        return "width constant"
    return f"width ∝ z^{beta:.2f}"


def track_label(t: dict) -> str:
    """One line about a track, from its numbers."""
    fit = t["width_fit"] or {}
    words = _width_words(fit.get("beta"), fit.get("growth", 0.0))
    kind = t["kind"]
    if kind == "ray":
        where = f"ray x_p ≈ {t['slope']:+.2f} z"
    elif kind == "drifting":
        where = f"peak drifting {t['slope']:+.2f} per unit depth, not from the patch"
    elif kind == "central":
        where = "central peak under the patch (x_p fixed)"
    elif kind == "channel":
        where = f"channel fixed at x_p ≈ {np.mean(t['offsets']):+.3g}"
    else:
        where = f"peak seen at {len(t['depths'])} depth(s) only"
    return f"{where}, {words}"
