"""Resolution control of the behaviour tests' solves (docs/theory.md §6).

A strongly anisotropic fabric makes the solution vary on a scale sqrt(λmin/λmax) times the
load's own length (the depth z at which a point load's profile is read: the patch's edges
are smoothed over sqrt(λmin/λmax) z there; λ/2π for a periodic load): the fabric factor's
modes e^{iq(a + m_F z)} have Im m_F = √det F / F_zz ≥ sqrt(λmin/λmax).
The a-priori bound asks for a mesh size, per polynomial order, below that
feature scale; the a-posteriori check re-solves at p+1 (finite elements) or h/2 and compares.
Neither reads the solver's residual, which is at rounding whether the mesh resolves the
solution or not.

The solver parameters are read by name: ``h`` (mesh size or grid spacing), ``order`` (the
polynomial order, absent for second-order finite differences), ``refine`` and ``refine_h``
(a smaller size near points, growing by ``refine_grade`` per unit distance back to h).
"""

from __future__ import annotations

import math

import numpy as np

#: grid points per feature a second-order finite-difference solve needs (measured: the
#: isotropic point load at h = patch/4 and the periodic load at h = λ/25 are within 2 %)
FD_POINTS = 3.0
#: element sizes over the order per feature a finite-element solve of order p needs (measured:
#: the 100:1 point load at 3.4 is 8.5 % off its p+1 solve, at 7.8 within 1.2 %)
FE_POINTS = 6.0
#: a solve and its check (exact, or the finer solve) agree within this, relative
TOLERANCE = 0.05
#: highest order the a-posteriori check raises to before it halves h instead
MAX_ORDER = 8


def anisotropy(F: np.ndarray) -> float:
    """λmin/λmax of a 2 × 2 fabric (the smallest over a set of them, (N, 2, 2))."""
    ev = np.linalg.eigvalsh(np.asarray(F, float).reshape(-1, 2, 2))
    return float(np.min(ev[:, 0] / ev[:, 1]))


def local_size(params, point) -> float | None:
    """The mesh size the parameters ask for at a point (None when they name no ``h``)."""
    h = getattr(params, "h", None)
    if h is None:
        return None
    refine = getattr(params, "refine", None) or []
    if not refine:
        return float(h)
    rh = getattr(params, "refine_h", None) or h / 4
    grade = getattr(params, "refine_grade", 0.5)
    d = min(math.dist(point, p) for p in refine)
    return float(min(h, rh + grade * d))


def apriori(factor: float, lengths, params, points) -> dict:
    """The a-priori bound: features factor × length (one per point where the response is
    read; factor ≥ sqrt(λmin/λmax), the fabric's own in the side's frame) against the
    effective mesh size there, h/p (finite elements) or h (finite differences); the worst
    point decides."""
    lengths = np.atleast_1d(np.asarray(lengths, float))
    points = np.atleast_2d(np.asarray(points, float))
    features = factor * lengths
    sizes = [local_size(params, p) for p in points]
    order = getattr(params, "order", None)
    if sizes[0] is None:
        return {"feature_scale": float(features.min()), "factor": factor, "ok": None,
                "why": "the backend's parameters name no mesh size h"}
    need = FE_POINTS if order else FD_POINTS
    h_eff = np.array(sizes) / (order or 1)
    per = features / h_eff
    k = int(np.argmin(per))
    out = {"feature_scale": float(features[k]), "factor": factor,
           "at": [float(v) for v in points[k]], "h_local": float(sizes[k]), "order": order,
           "points_per_feature": float(per[k]), "points_needed": need,
           "ok": bool(per[k] >= need)}
    if not out["ok"]:
        out["advice"] = advice(params, need / per[k], points[k])
    return out


def advice(params, factor: float, point=None) -> str:
    """What would resolve a solve whose effective mesh size is ``factor`` too large."""
    order = getattr(params, "order", None)
    h = getattr(params, "h", None)
    if h is None:
        return "refine the solve (its parameters name no mesh size h)"
    target = local_size(params, point) / factor if point is not None else h / factor
    if not order:
        return f"h = {target:.3g} (now {h:g})"
    p_needed = math.ceil(order * factor)
    hint = [f"order = {p_needed}"] if p_needed <= MAX_ORDER else []
    refined = f"refine_h = {target:.3g}"
    if point is not None:
        refined += f" with refine = [[{point[0]:.6g}, {point[1]:.6g}]]"
    hint.append(refined)
    return " or ".join(hint) + f" (now h = {h:g}, order = {order})"


def finer(params):
    """The parameters of the a-posteriori check's solve: p+1, or h/2 (and refine_h/2) when
    the order is at its highest or absent; None if there is no h to halve."""
    order = getattr(params, "order", None)
    if order and order < MAX_ORDER:
        return params.model_copy(update={"order": order + 1})
    h = getattr(params, "h", None)
    if h is None:
        return None
    update = {"h": h / 2}
    if getattr(params, "refine_h", None):
        update["refine_h"] = params.refine_h / 2
    return params.model_copy(update=update)


def describe(params) -> str:
    order = getattr(params, "order", None)
    text = f"h = {getattr(params, 'h', None)}"
    if order:
        text += f", order = {order}"
    if getattr(params, "refine", None):
        text += f", refine_h = {getattr(params, 'refine_h', None)}"
    return text


def relative_difference(measured: np.ndarray, reference: np.ndarray) -> float:
    """max |measured - reference| over max |reference| (per row of profiles, the largest)."""
    m, r = np.atleast_2d(measured), np.atleast_2d(reference)
    scale = np.abs(r).max(axis=1)
    return float(np.max(np.abs(m - r).max(axis=1) / np.where(scale > 0, scale, 1.0)))
