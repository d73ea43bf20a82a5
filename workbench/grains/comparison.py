"""Continuum stress against the coarse-grained discrete stress, fairly (theory.md §9).

The grain stress at r is a kernel average ∫ K(r - r') σ_grains(r') over the material of Ω
(the segments whose midpoint lies in Ω), which ends at the domain boundary: within a kernel
width of the edge part of the kernel falls outside and the average drops (mean σ_yy 0.84 for
an applied 1). So both sides get the same treatment: the continuum field is averaged with the
same kernel truncated to Ω, and both are
renormalised by the kernel mass inside Ω, m(r) = ∫_Ω K(r - r') d²r'. The truncated average
of the continuum is a quadrature over a uniform grid of cell centres inside Ω (spacing w/4).

Baselines. The continuum prediction earns credit only where it beats trivial ones; each
baseline (a stress field, e.g. the uniform mean stress, isotropic elasticity F = δ under the
same loads, the homogeneous mean fabric) is treated exactly like the theory, and reported
with ``skill = 1 - err(theory) / err(baseline)`` overall, by distance band and per component
(positive: the theory is closer to the grains than the baseline).

Errors are relative L2 of σ as a tensor (Frobenius weights), per component normalised by the
same tensor norm (so a near-zero component does not blow up), over equal-weight samples.

Uncertainty (workbench.grains.uncertainty): every error and skill, in total and by band,
carries a spatial block-bootstrap 95 % interval (``ci95``), every skill a ``resolved``
verdict (beats / loses only where the interval excludes zero), and with the mean-fabric
baseline ``fabric_correction`` gives the correlation and slope of the residual grains - mean
fabric on the correction theory - mean fabric.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.sparse as sps
from scipy.spatial import cKDTree

from workbench.continuum.accuracy import FROBENIUS, relative_l2
from workbench.continuum.verdict import sample_points
from workbench.geometry.domain import Domain
from workbench.grains.cg_stress import cg_stress
from workbench.grains.coarse_grain import Kernel

__all__ = ["BANDS", "DomainKernel", "compare_stress", "stress_errors", "skill",
           "band_masks", "window_study"]

#: distance bands from the boundary, in kernel widths
BANDS = (0.0, 1.0, 2.0, 4.0, np.inf)
COMPONENTS = ("xx", "yy", "xy")
#: bound on the quadrature grid of the truncated kernel
MAX_QUADRATURE = 250_000

StressFn = Callable[[np.ndarray], np.ndarray]


class DomainKernel:
    """The kernel truncated to Ω, from sample points to a quadrature grid inside Ω.

    ``mass`` (N,) is m(r) = ∫_Ω K(r - r') d²r' at the sample points; ``average(f)`` is
    ∫_Ω K(r - r') f(r') d²r' / m(r) of a field f (points -> (Q, k)).
    """

    def __init__(self, kernel: Kernel, domain: Domain, points: np.ndarray):
        x0, y0, x1, y1 = domain.bbox
        h = max(kernel.width / 4.0, np.sqrt((x1 - x0) * (y1 - y0) / MAX_QUADRATURE))
        nx, ny = max(int(np.ceil((x1 - x0) / h)), 2), max(int(np.ceil((y1 - y0) / h)), 2)
        xs = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
        ys = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
        X, Y = np.meshgrid(xs, ys, indexing="ij")
        q = np.stack([X.ravel(), Y.ravel()], 1)
        self.quadrature = q[domain.contains(q)]
        cell = (x1 - x0) * (y1 - y0) / (nx * ny)
        pts = np.asarray(points, float)
        m = cKDTree(pts).sparse_distance_matrix(cKDTree(self.quadrature), kernel.support,
                                                output_type="ndarray")
        i, j = m["i"].astype(np.int64), m["j"].astype(np.int64)
        W, _, _ = kernel.terms(pts[i] - self.quadrature[j])
        self.matrix = sps.csr_matrix((W * cell, (i, j)), shape=(len(pts), len(self.quadrature)))
        self.mass = np.asarray(self.matrix.sum(axis=1)).ravel()

    def average(self, field: StressFn) -> np.ndarray:
        """Truncated, renormalised kernel average of ``field`` at the sample points."""
        vals = np.asarray(field(self.quadrature), float)
        return (self.matrix @ vals) / self.mass[:, None]


def band_masks(domain: Domain, points: np.ndarray, width: float) -> list[tuple[dict, np.ndarray]]:
    """(band description, mask) for the distance bands of BANDS (kernel widths)."""
    _, _, dist = domain.locate(points)
    out = []
    for lo, hi in zip(BANDS[:-1], BANDS[1:], strict=True):
        sel = (dist >= lo * width) & (dist < hi * width)
        if sel.any():
            out.append(({"from_widths": lo, "to_widths": None if np.isinf(hi) else hi,
                         "points": int(sel.sum())}, sel))
    return out


def _errors_on(pred: np.ndarray, ref: np.ndarray) -> dict:
    diff = pred - ref
    tensor = float(np.sqrt(np.sum((ref * FROBENIUS) ** 2)))
    if tensor == 0:
        return {"sigma_l2_rel": None, **{c: None for c in COMPONENTS}}
    out = {"sigma_l2_rel": relative_l2(diff * FROBENIUS, ref * FROBENIUS, np.ones(len(ref)))}
    for k, name in enumerate(COMPONENTS):
        out[name] = float(np.sqrt(np.sum((diff[:, k] * FROBENIUS[k]) ** 2)) / tensor)
    return out


def stress_errors(pred: np.ndarray, ref: np.ndarray, bands) -> dict:
    """Relative L2 of pred against ref (N, 3) overall, per component and by band."""
    out = _errors_on(pred, ref)
    out["by_distance_from_boundary"] = [{**b, **_errors_on(pred[m], ref[m])} for b, m in bands]
    return out


def _skill(e_theory, e_base):
    if e_theory is None or e_base is None or e_base == 0:
        return None
    return float(1.0 - e_theory / e_base)


def skill(theory: dict, baseline: dict) -> dict:
    """skill = 1 - err(theory)/err(baseline): overall, per component, by band (theory.md §9)."""
    keys = ("sigma_l2_rel", *COMPONENTS)
    out = {k: _skill(theory[k], baseline[k]) for k in keys}
    out["by_distance_from_boundary"] = [
        {"from_widths": t["from_widths"], "to_widths": t["to_widths"],
         **{k: _skill(t[k], b[k]) for k in keys}}
        for t, b in zip(theory["by_distance_from_boundary"],
                        baseline["by_distance_from_boundary"], strict=True)]
    return out


def compare_stress(forces, kernel: Kernel, continuum_stress: StressFn, domain: Domain,
                   samples: int = 40, baselines: dict[str, StressFn] | None = None,
                   grain_stress: np.ndarray | None = None,
                   bootstrap: dict | None = None) -> dict:
    """The report["comparison"] numbers for a force solution and a continuum stress field
    (a callable points -> (N, 3) xx, yy, xy), with the baselines' errors and skills, each
    with its block-bootstrap interval (``bootstrap``: keyword arguments of
    uncertainty.annotate, block_widths, replicates, seed)."""
    from workbench.grains.uncertainty import annotate

    pts, _ = sample_points(domain, samples)
    dk = DomainKernel(kernel, domain, pts)
    s_raw = cg_stress(forces, kernel, pts, domain) if grain_stress is None else grain_stress
    s_cg = s_raw / dk.mass[:, None]
    bands = band_masks(domain, pts, kernel.width)
    s_c = dk.average(continuum_stress)
    theory = stress_errors(s_c, s_cg, bands)
    out = {
        "treatment": "both sides averaged with the same kernel truncated to the domain and "
                     "renormalised by its mass inside (docs/theory.md §9)",
        "points": int(len(pts)), "kernel": kernel.name, "kernel_width": float(kernel.width),
        "kernel_effective_area": float(kernel.effective_area),
        **theory,
        "kernel_mass_by_band": [{"from_widths": b["from_widths"], "to_widths": b["to_widths"],
                                 "mean": float(dk.mass[m].mean()),
                                 "min": float(dk.mass[m].min())} for b, m in bands],
        "mean_continuum": s_c.mean(axis=0).tolist(),
        "mean_discrete": s_cg.mean(axis=0).tolist(),
    }
    # what the comparison gives without the fair treatment (pointwise continuum against the
    # truncated, unrenormalised grain average), for reference
    raw = stress_errors(np.asarray(continuum_stress(pts), float), s_raw, bands)
    out["untreated"] = {"sigma_l2_rel": raw["sigma_l2_rel"],
                        "by_distance_from_boundary": [
                            {k: b[k] for k in ("from_widths", "to_widths", "sigma_l2_rel")}
                            for b in raw["by_distance_from_boundary"]]}
    out["baselines"] = {}
    fields = {}
    for name, fn in (baselines or {}).items():
        fields[name] = dk.average(fn)
        e = stress_errors(fields[name], s_cg, bands)
        out["baselines"][name] = {**e, "skill": skill(theory, e)}
    return annotate(out, pts, kernel.width, s_cg, s_c, fields, bands, **(bootstrap or {}))


def window_study(solutions: dict, kernel: Kernel, continuum_stress: StressFn, domain: Domain,
                 samples: int = 40) -> dict:
    """The grains loaded through load windows of several sizes (same resultant force and
    moment per window; theory.md §9): per window the theory's error by band, and how far the
    grain stress itself moves between windows, band by band, relative to the grain stress
    norm (the grain network's Saint-Venant behaviour: a self-equilibrated change of boundary
    detail that does not fade towards the interior reaches the centre)."""
    pts, _ = sample_points(domain, samples)
    dk = DomainKernel(kernel, domain, pts)
    bands = band_masks(domain, pts, kernel.width)
    s_c = dk.average(continuum_stress)
    sig = {w: cg_stress(sol, kernel, pts, domain) / dk.mass[:, None]
           for w, sol in solutions.items()}
    ws = sorted(sig)
    ref = sig[ws[0]]
    scale = float(np.sqrt(np.mean(np.sum((ref * FROBENIUS) ** 2, axis=1))))
    rows = []
    for w in ws:
        e = stress_errors(s_c, sig[w], bands)
        d = sig[w] - ref
        rows.append({"window": int(w), "sigma_l2_rel": e["sigma_l2_rel"],
                     "by_distance_from_boundary": [
                         {**b, "sigma_l2_rel": eb["sigma_l2_rel"],
                          "change_from_smallest_window": float(
                              np.sqrt(np.mean(np.sum((d[m] * FROBENIUS) ** 2, axis=1))) / scale)}
                         for (b, m), eb in zip(bands, e["by_distance_from_boundary"],
                                               strict=True)]})
    # Saint-Venant: the largest change between windows, per band, relative to the stress
    spread = []
    for b, m in bands:
        stack = np.stack([sig[w][m] for w in ws])
        dev = stack - stack.mean(axis=0)
        spread.append({**b, "rms_spread": float(np.sqrt(np.mean(np.sum(
            (dev * FROBENIUS) ** 2, axis=2)))) / scale})
    edge, inner = spread[0]["rms_spread"], spread[-1]["rms_spread"]
    return {"windows": [int(w) for w in ws], "by_window": rows,
            "spread_by_distance_from_boundary": spread,
            "interior_over_edge_spread": float(inner / edge) if edge > 0 else None}


def baseline_fields(solution_stress: StressFn, fabric, domain: Domain,
                    solve: Callable[[object], object], samples: int = 40) -> dict[str, StressFn]:
    """The three baselines of theory.md §9 as stress fields: ``uniform``, the mean stress over
    Ω (fixed by the loads alone: ∫_Ω σ = ∮ r ⊗ t ds for any equilibrated field);
    ``isotropic``, the solve with F = δ (isotropic elasticity) under the same loads; and
    ``mean_fabric``, the solve with the homogeneous mean of the case's fabric. ``solve`` maps
    a fabric field to a solution with a ``stress`` callable."""
    from workbench.continuum.fabric import ConstantFabric

    pts, _ = sample_points(domain, samples)
    mean = np.asarray(solution_stress(pts), float).mean(axis=0)
    Fmean = fabric.evaluate(pts).F.mean(axis=0)
    iso = solve(ConstantFabric(np.eye(2)))
    aniso = solve(ConstantFabric(Fmean))
    return {"uniform": lambda p: np.broadcast_to(mean, (len(p), 3)).copy(),
            "isotropic": iso.stress, "mean_fabric": aniso.stress,
            "_mean_fabric_value": Fmean}


def compare_with_baselines(forces, kernel: Kernel, solution_stress: StressFn, fabric,
                           domain: Domain, solve: Callable[[object], object],
                           samples: int = 40, bootstrap: dict | None = None) -> dict:
    """compare_stress with the three baselines of theory.md §9 (see baseline_fields)."""
    base = baseline_fields(solution_stress, fabric, domain, solve, samples)
    Fm = base.pop("_mean_fabric_value")
    out = compare_stress(forces, kernel, solution_stress, domain, samples, baselines=base,
                         bootstrap=bootstrap)
    out["baselines"]["mean_fabric"]["fabric"] = [float(Fm[0, 0]), float(Fm[0, 1]),
                                                 float(Fm[1, 1])]
    out["baselines"]["uniform"]["stress"] = list(map(float, base["uniform"](np.zeros((1, 2)))[0]))
    return out
