"""The case verdict (docs/theory.md §6): the equation's type, the paper's prediction beside it.

1. Type, from the principal symbol |k|²(k·F·k), certified on the whole closed domain by
   :mod:`workbench.continuum.equation_type` (samples, then local minimisation of λmin/λmax):
   ``elliptic`` where F is definite everywhere, ``degenerate`` (parabolic on a set) or
   ``mixed`` (a region with a negative eigenvalue), with where and the area. The solver
   accepts only ``elliptic``, by the same certificate.
2. Prediction, the paper's dispersion criterion with and without the gradient term
   (prediction.py): reported with its numbers as the paper's heuristic, with the reason it
   does not decide (a frozen-coefficient argument; the operator is the composition Δ ∘ L_F
   of two elliptic factors wherever F is definite).
3. Behaviour measured on solves (point-load response, Saint-Venant decay) checks the solve
   (``solve_checks``); on the grain network it is the packing's own answer (``grains``).

**The verdict is the type**, with ``basis = "type"``; neither the prediction nor a measured
behaviour ever sets it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.continuum.equation_type import DEFINITE_TOLERANCE, certify, type_reason
from workbench.continuum.fabric import FabricField, FabricSample
from workbench.continuum.prediction import largest_generalised_eigenvalue, predict
from workbench.continuum.sampling import sample_grid, sample_points
from workbench.geometry.domain import Domain

__all__ = ["Classification", "classify", "definite_everywhere", "sample_points",
           "sample_grid", "with_behaviour", "largest_generalised_eigenvalue",
           "DEFINITE_TOLERANCE", "PREDICTION_WHY"]

#: why the paper's criterion does not decide the verdict (docs/theory.md §6)
PREDICTION_WHY = (
    "the paper's criterion freezes the coefficients of Δ(F:∇∇ψ) and keeps the (ΔF):∇∇ψ term "
    "while dropping terms of the same size; its wavelength 2π/k* (k*² ~ |ΔF|/|F|) is of the "
    "order of the length on which F varies, not short against it as freezing requires (see "
    "frozen_justified_fraction). The operator is the "
    "composition Δ ∘ L_F with L_F ψ = F:∇∇ψ: where F is definite both factors are elliptic "
    "with a maximum principle, and by Liouville's theorem no bounded propagating mode exists, "
    "whatever the gradients of F. The type decides; the prediction does not")


@dataclass(frozen=True)
class Classification:
    verdict: str
    numbers: dict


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
             sample: FabricSample | None = None, boundary: np.ndarray | None = None,
             boundary_sample: FabricSample | None = None) -> Classification:
    """The verdict (the certified type) and the prediction beside it (no behaviour yet: see
    with_behaviour). ``sample``: the fabric at sample_points(domain, samples), and
    ``boundary_sample`` at the ``boundary`` points, when the caller has evaluated them."""
    pts, _ = sample_points(domain, samples)
    fs = fabric.evaluate(pts) if sample is None else sample
    cert, arrays0 = certify(fabric, domain, tolerance=tolerance, samples=samples, sample=fs,
                            boundary=boundary, boundary_sample=boundary_sample)
    L = domain.diameter
    lcg = fabric.coarse_graining_scale if coarse_graining_scale is None else coarse_graining_scale
    prediction, arrays = predict(fabric, fs, pts, arrays0["type_code"] == 0, L, float(lcg),
                                 area_threshold)
    numbers: dict = {
        "type": cert.type,
        "area_threshold": area_threshold,
        "domain_scale_L": L,
        "coarse_graining_scale": float(lcg),
        "samples": len(pts),
        "principal_symbol": cert.as_dict(),
        "dispersion": prediction,
        "behaviour": None,
    }
    if maps:
        numbers["maps"] = _maps(domain, samples, {**arrays0, **arrays})
    return decide(numbers)


def definite_everywhere(classification: Classification) -> bool:
    """What the solver accepts: the certified type is elliptic (equation_type)."""
    return classification.numbers["principal_symbol"]["type"] == "elliptic"


def _prediction_reason(d: dict, threshold: float) -> str:
    w0 = d["without_gradient"]
    text = (f"the paper's prediction (dispersion criterion, a heuristic that does not decide): "
            f"real wavenumbers with wavelength between the coarse-graining scale and L on "
            f"{d['oscillatory_area_fraction']:.1%} of the domain with the gradient term, "
            f"{w0['oscillatory_area_fraction']:.1%} without it (threshold {threshold:.0%}; "
            f"k* max {d['k_star_max']:.3g}, {w0['k_star_max']:.3g} without)")
    if d["oscillatory_area_fraction"] > 0:
        text += (f"; frozen coefficients justified (2π/k* < ℓ_F) on "
                 f"{d['frozen_justified_fraction']:.1%}")
    return text


def decide(numbers: dict) -> Classification:
    """The verdict (the type), its reasons, and the prediction as the paper's heuristic."""
    ps, d = numbers["principal_symbol"], numbers["dispersion"]
    threshold = numbers["area_threshold"]
    kind = ps["type"]
    reasons = [type_reason(ps)]
    if ps.get("warning"):
        reasons.append(ps["warning"])
    reasons.append(_prediction_reason(d, threshold))
    grains = numbers.get("grains")
    answer = "the grain network's own response (the packing's answer, beside the equation's " \
             "type): "
    if isinstance(grains, dict) and grains.get("transmission"):   # the behaviour module's form
        reasons.append(answer + grains["transmission"]
                       + (f"; {grains['statement']}" if grains.get("statement") else ""))
    elif isinstance(grains, dict) and grains.get("tests"):
        reasons.append(answer + "; ".join(f"{t['test']}: {t['label']}" for t in grains["tests"]))
    w0 = d["without_gradient"]
    prediction = {"fires": d["fires"],
                  "oscillatory_area_fraction": d["oscillatory_area_fraction"],
                  "k_star_max": d["k_star_max"],
                  "without_gradient": {"fires": w0["fires"],
                                       "oscillatory_area_fraction":
                                           w0["oscillatory_area_fraction"],
                                       "k_star_max": w0["k_star_max"]},
                  "frozen_justified_fraction": d["frozen_justified_fraction"],
                  "decides": False, "why": PREDICTION_WHY}
    out = {**numbers, "type": kind, "verdict": kind, "basis": "type", "reasons": reasons,
           "prediction": prediction, "solve_checks": numbers.get("solve_checks"),
           "grains": numbers.get("grains")}
    return Classification(kind, out)


def with_behaviour(c: Classification, behaviour: dict) -> Classification:
    """The classification with measured behaviour added; the verdict stays the type.

    Continuum tests are checks of the solve (``solve_checks``), grain-network tests the
    packing's own answer (``grains``); the behaviour module may fill both in its own form."""
    numbers = {k: v for k, v in c.numbers.items() if k not in ("reasons", "prediction")}
    numbers["behaviour"] = behaviour
    tests = behaviour.get("tests", [])
    for t in tests:
        if t["test"] == "point_load" and t["medium"] == "continuum":
            numbers["response"] = t["numbers"]  # the name earlier reports used
    summary = {m: [{"test": t["test"], "indicates": t.get("indicates"), "label": t.get("label")}
                   for t in tests if t["medium"] == m] for m in ("continuum", "grains")}
    for key, medium in (("solve_checks", "continuum"), ("grains", "grains")):
        given = behaviour.get(key)
        if isinstance(given, dict):        # the behaviour module's own form
            numbers[key] = given
        elif summary[medium]:
            numbers[key] = {"tests": summary[medium], "indicates": behaviour.get(medium),
                            "decides": False}
    return decide(numbers)
