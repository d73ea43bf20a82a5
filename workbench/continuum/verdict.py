"""Elliptic or hyperbolic: the case verdict of docs/theory.md §6, with its three ingredients apart.

1. Type, from the principal symbol |k|²(k·F·k) over the whole domain: ``elliptic`` where F
   is definite everywhere (λmin/λmax > the tolerance at every sample point), ``degenerate``
   when some region has λmin/λmax within the tolerance of 0, ``mixed`` when some region has a
   negative eigenvalue; the area fractions are reported however small. The solver accepts
   only ``elliptic`` (the clamped problem is ill-posed otherwise).
2. Prediction, the paper's dispersion criterion with the gradient term (prediction.py):
   reported with its numbers; never evidence of transmission by itself.
3. Behaviour, measured on solves (point-load response, Saint-Venant decay; behaviour.py).

The verdict is ``elliptic`` or ``hyperbolic`` with ``basis``: ``behaviour`` when any was
measured (hyperbolic if any measured test shows hyperbolic transmission), else ``type`` when
the type is not elliptic (verdict hyperbolic) or when the prediction does not fire (verdict
elliptic), else ``prediction`` (verdict hyperbolic, predicted only). Where prediction and
behaviour disagree, ``disagreement`` says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.continuum.fabric import FabricField, FabricSample, eigenvalues
from workbench.continuum.prediction import largest_generalised_eigenvalue, predict
from workbench.geometry.domain import Domain

__all__ = ["Classification", "classify", "definite_everywhere", "boundary_definiteness",
           "sample_points",
           "sample_grid", "with_behaviour", "largest_generalised_eigenvalue",
           "DEFINITE_TOLERANCE"]

#: default tolerance on λmin/λmax below which F counts as degenerate
DEFINITE_TOLERANCE = 1e-9


def sample_grid(domain: Domain, samples: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cell centres xs (nx,), ys (ny,) of a uniform grid over the bounding box and the mask
    (nx·ny,) of those inside Ω (ij order, x slowest)."""
    x0, y0, x1, y1 = domain.bbox
    hmax = max(x1 - x0, y1 - y0) / samples
    nx, ny = max(int(round((x1 - x0) / hmax)), 2), max(int(round((y1 - y0) / hmax)), 2)
    xs = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
    ys = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    pts = np.stack([X.ravel(), Y.ravel()], axis=1)
    return xs, ys, domain.contains(pts)


def sample_points(domain: Domain, samples: int) -> tuple[np.ndarray, tuple[int, int]]:
    """Cell centres of a uniform grid over the bounding box, kept where inside Ω (equal
    weights, so counts are area fractions)."""
    xs, ys, inside = sample_grid(domain, samples)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    pts = np.stack([X.ravel(), Y.ravel()], axis=1)
    return pts[inside], (len(xs), len(ys))


@dataclass(frozen=True)
class Classification:
    verdict: str
    numbers: dict

    def as_dict(self) -> dict:
        return {"verdict": self.verdict, **self.numbers}


def _type(F: np.ndarray, tol: float) -> tuple[str, dict, np.ndarray]:
    lmin, lmax = eigenvalues(F)
    scale = np.maximum(np.abs(lmax), np.abs(lmin))
    ratio = np.where(scale > 0, lmin / np.where(scale > 0, scale, 1), 0.0)
    negative = ratio < -tol
    degenerate = np.abs(ratio) <= tol
    n = len(F)
    kind = "mixed" if negative.any() else "degenerate" if degenerate.any() else "elliptic"
    numbers = {
        "type": kind,
        "tolerance": tol,
        "min_eigenvalue_ratio": float(ratio.min()),
        "min_eigenvalue": float(lmin.min()),
        "max_eigenvalue": float(lmax.max()),
        "negative_area_fraction": float(negative.sum() / n),
        "degenerate_area_fraction": float(degenerate.sum() / n),
    }
    code = np.where(negative, 2, np.where(degenerate, 1, 0))
    return kind, numbers, np.stack([ratio, code])


#: maps are written only up to this many grid cells (report.json stays small)
MAP_CELLS = 40_000


def _maps(domain: Domain, samples: int, arrays: dict[str, np.ndarray]) -> dict:
    """Per-sample arrays on the sample grid (null outside Ω), for pictures."""
    xs, ys, inside = sample_grid(domain, samples)
    if inside.size > MAP_CELLS:
        return {"omitted": f"{inside.size} sample cells > {MAP_CELLS}; lower [verdict] samples"}
    out = {"x": xs.tolist(), "y": ys.tolist(), "shape": [len(xs), len(ys)],
           "order": "ij (x slowest)", "inside": inside.tolist()}
    for name, v in arrays.items():
        full = np.full(inside.size, np.nan)
        full[inside] = v
        finite = np.isfinite(full)
        values = (np.where(finite, full, 0).astype(int) if name.endswith(("region", "type_code"))
                  else full).tolist()
        for i in np.flatnonzero(~finite):   # outside Ω (and non-finite values): null
            values[i] = None
        out[name] = values
    return out


def classify(fabric: FabricField, domain: Domain, *, area_threshold: float = 0.05,
             coarse_graining_scale: float | None = None, samples: int = 80,
             tolerance: float = DEFINITE_TOLERANCE, maps: bool = True,
             sample: FabricSample | None = None) -> Classification:
    """Type and prediction (no behaviour yet: see with_behaviour). ``sample``: the fabric
    at sample_points(domain, samples), when the caller has evaluated it already."""
    pts, _ = sample_points(domain, samples)
    fs = fabric.evaluate(pts) if sample is None else sample
    kind, type_numbers, (ratio, code) = _type(fs.F, tolerance)
    L = domain.diameter
    lcg = fabric.coarse_graining_scale if coarse_graining_scale is None else coarse_graining_scale
    prediction, arrays = predict(fabric, fs, pts, code == 0, L, float(lcg), area_threshold)
    numbers: dict = {
        "type": kind,
        "area_threshold": area_threshold,
        "domain_scale_L": L,
        "coarse_graining_scale": float(lcg),
        "samples": len(pts),
        "principal_symbol": type_numbers,
        "dispersion": prediction,
        "behaviour": None,
    }
    if maps:
        numbers["maps"] = _maps(domain, samples, {"min_eigenvalue_ratio": ratio,
                                                  "type_code": code, **arrays})
    return decide(numbers)


def boundary_definiteness(F: np.ndarray, points: np.ndarray,
                          tol: float = DEFINITE_TOLERANCE) -> dict | None:
    """Where F (at points of the boundary, which the cell centres of the verdict's grid do
    not reach) is not definite by the type test: its type there, the point of the smallest
    λmin/λmax and that ratio; None where it is definite at every point."""
    kind, numbers, (ratio, _) = _type(F, tol)
    if kind == "elliptic":
        return None
    x, y = points[int(np.argmin(ratio))]
    return {"type": kind, "point": [float(x), float(y)],
            "min_eigenvalue_ratio": numbers["min_eigenvalue_ratio"]}


def definite_everywhere(classification: Classification) -> bool:
    """The type is elliptic, and F is definite on the boundary too when it was sampled there
    (``principal_symbol.boundary``): what the solver accepts."""
    return classification.numbers["type"] == "elliptic" and \
        not classification.numbers["principal_symbol"].get("boundary")


def _type_reason(ps: dict) -> str:
    if ps["type"] == "mixed":
        return (f"type mixed: F has a negative eigenvalue on {ps['negative_area_fraction']:.1%}"
                f" of the domain (min λmin/λmax {ps['min_eigenvalue_ratio']:.3g}); the "
                "principal symbol is indefinite there and the clamped problem is ill-posed")
    if ps["type"] == "degenerate":
        return (f"type degenerate: λmin/λmax within {ps['tolerance']:.0e} of 0 on "
                f"{ps['degenerate_area_fraction']:.1%} of the domain (parabolic there)")
    return (f"type elliptic: F definite everywhere (min λmin/λmax "
            f"{ps['min_eigenvalue_ratio']:.3g} > {ps['tolerance']:.0e})")


def _prediction_reason(d: dict, threshold: float) -> str:
    w0 = d["without_gradient"]
    text = (f"prediction (dispersion criterion with the gradient term): real wavenumbers with "
            f"wavelength between the coarse-graining scale and L on "
            f"{d['oscillatory_area_fraction']:.1%} of the domain (threshold {threshold:.0%}; "
            f"k* max {d['k_star_max']:.3g}; without the gradient term "
            f"{w0['oscillatory_area_fraction']:.1%})")
    if d["oscillatory_area_fraction"] > 0:
        text += (f"; frozen coefficients justified (2π/k* < ℓ_F) on "
                 f"{d['frozen_justified_fraction']:.1%}")
    return text


def decide(numbers: dict) -> Classification:
    """The verdict, its basis, reasons and disagreement, from type, prediction, behaviour."""
    ps, d, beh = numbers["principal_symbol"], numbers["dispersion"], numbers["behaviour"]
    threshold = numbers["area_threshold"]
    reasons = [_type_reason(ps), _prediction_reason(d, threshold)]
    measured = [t for t in (beh or {}).get("tests", []) if t.get("indicates") is not None]
    disagreement = None
    if measured:
        hyper = [t for t in measured if t["indicates"] == "hyperbolic"]
        verdict, basis = ("hyperbolic" if hyper else "elliptic"), "behaviour"
        reasons += [f"behaviour ({t['medium']}, {t['test']}): {t['label']}" for t in measured]
        media = {m: ("hyperbolic" if any(t["medium"] == m for t in hyper) else "elliptic")
                 for m in {t["medium"] for t in measured}}
        notes = []
        if d["fires"] and not hyper:
            notes.append("the prediction fires (real wavenumbers on "
                         f"{d['oscillatory_area_fraction']:.1%} of the domain) but every "
                         "measured behaviour is elliptic: the prediction is not borne out")
        elif hyper and not d["fires"]:
            notes.append("the prediction does not fire but a measured behaviour is "
                         "hyperbolic-like: " + "; ".join(f"{t['medium']} {t['test']}"
                                                         for t in hyper))
        if len(set(media.values())) > 1:
            notes.append("continuum and grain network disagree: "
                         + ", ".join(f"{m} {v}" for m, v in sorted(media.items())))
        disagreement = "; ".join(notes) or None
    elif ps["type"] != "elliptic":
        verdict, basis = "hyperbolic", "type"
    elif d["fires"]:
        verdict, basis = "hyperbolic", "prediction"
        reasons.append("predicted only: no behaviour was measured, so this is not evidence of "
                       "hyperbolic transmission (ask for [verdict.point_load] or "
                       "[verdict.saint_venant])")
    else:
        verdict, basis = "elliptic", "type"
    out = {**numbers, "basis": basis, "reasons": reasons, "disagreement": disagreement,
           "prediction": {"fires": d["fires"],
                          "oscillatory_area_fraction": d["oscillatory_area_fraction"],
                          "k_star_max": d["k_star_max"]}}
    return Classification(verdict, out)


def with_behaviour(c: Classification, behaviour: dict) -> Classification:
    """The classification with the behaviour tests beside it, the verdict not decided again:
    on the continuum they check the solve (``solve_checks``), on the grains they are the
    packing's own answer (``grains``), docs/theory.md §6."""
    numbers = {**c.numbers, "behaviour": {"tests": behaviour.get("tests", [])},
               "solve_checks": behaviour.get("solve_checks"), "grains": behaviour.get("grains")}
    for t in behaviour.get("tests", []):
        if t["test"] == "point_load" and t["medium"] == "continuum":
            numbers["response"] = t["numbers"]  # the name earlier reports used
    return Classification(c.verdict, numbers)
