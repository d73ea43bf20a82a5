"""The behaviour tests (docs/theory.md §6): checks of the continuum solve, and the grains' own
answer.

- On the continuum, a point load and a Saint-Venant load are *checks of the solve*: the
  measured response against an exact reference with the same side conditions (homogeneous
  F: exact.py), or against a finer solve (p+1 or h/2) when F varies, with the a-priori
  resolution bound of resolution.py. A disagreement means an unresolved solve, never a
  hyperbolic medium: an unresolved solve gets no behaviour label and the advice what `h`,
  `order` or `refine_h` would resolve it. Reported as ``solve_checks``.
- On the grain network (the force solve of §9, coarse-grained with the fabric's kernel), the
  same loads are the *packing's transmission*: elastic-like, ray-like or no decay, beside the
  equation's type. Reported as ``grains``.

Nothing here solves: the caller hands in ``solve(boundary, params)`` (the continuum stress
for the case's backend with these parameters, or the case's own when params is None) and
``grains(tractions)`` (the coarse-grained grain stress and a summary of the force solve).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from workbench.continuum import exact, resolution, response, spread
from workbench.continuum import probe as probes
from workbench.continuum import saint_venant as sv
from workbench.continuum.fabric import FabricField
from workbench.errors import CaseError
from workbench.geometry.domain import Domain

StressAt = Callable[[np.ndarray], np.ndarray]
#: a fabric is homogeneous (exact references apply) when it varies by at most this, relative
HOMOGENEOUS = 1e-12
#: grain profiles: points per kernel width
KERNEL_POINTS = 8


@dataclass
class Media:
    """What the tests can run on: the continuum solve with its parameters, the grains."""

    #: (boundary data, solver parameters or None for the case's) -> a Solution
    solve: Callable[[object, object], object] | None = None
    params: object = None
    grains: Callable[[dict], tuple[StressAt, dict]] | None = None
    kernel_width: float | None = None


def _fabric_numbers(fabric: FabricField, domain: Domain, samples: int = 24) -> dict:
    """Mean F, whether it is homogeneous, and the smallest λmin/λmax over the domain."""
    x0, y0, x1, y1 = domain.bbox
    X, Y = np.meshgrid(np.linspace(x0, x1, samples + 2)[1:-1],
                       np.linspace(y0, y1, samples + 2)[1:-1])
    pts = np.column_stack([X.ravel(), Y.ravel()])
    F = fabric.evaluate(pts[domain.contains(pts)]).F
    mean = F.mean(axis=0)
    spread = float(np.abs(F - mean).max() / np.abs(mean).max())
    return {"mean": mean, "homogeneous": spread <= HOMOGENEOUS, "variation": spread,
            "anisotropy": resolution.anisotropy(F),
            "mean_anisotropy": resolution.anisotropy(mean), "samples": F}


def _narrow(F: np.ndarray, g) -> tuple[float, float]:
    """The smallest and largest Im m_F = √det F/F_zz over fabric samples in a side's frame
    (the fabric factor's modes e^{iq(a + m_F z)}: < 1 a beam narrower than the isotropic
    one, > 1 a layer thinner than λ/2π under a periodic load)."""
    Faa, Fzz = F[:, g.along, g.along], F[:, g.depth_axis, g.depth_axis]
    det = Faa * Fzz - F[:, 0, 1] ** 2
    im = np.sqrt(np.maximum(det, 0)) / Fzz
    return float(im.min()), float(im.max())


def _profile_numbers(a, z, P, g) -> dict:
    rows = response.find_peaks_rows(a, P, z, g.centre, 0.1)
    m = spread.moments(a - g.centre, P)
    return {"peak": [float(v) for v in P.max(axis=1)],
            "fwhm": [max(r["widths"]) if r["widths"] else None for r in rows],
            "rms": [float(v) if np.isfinite(v) else None for v in m["rms"]]}


def _max_rel(m: list, e: list) -> float | None:
    pairs = [(x, y) for x, y in zip(m, e, strict=True) if x is not None and y]
    return max((abs(x / y - 1) for x, y in pairs), default=None)


class Behaviour:
    """The case's behaviour tests on a domain and fabric, by the media given."""

    def __init__(self, domain: Domain, fabric: FabricField, media: Media, *,
                 file: str | None = None):
        self.domain, self.fabric, self.media, self.file = domain, fabric, media, file
        self.F = _fabric_numbers(fabric, domain)

    def default_media(self, spec) -> list[str]:
        if getattr(spec, "on", None):
            return list(spec.on)
        return [m for m, ok in (("continuum", self.media.solve is not None),
                                ("grains", self.media.grains is not None)) if ok]

    # -- continuum: checks of the solve ---------------------------------------------------
    def _resolved(self, check: dict, difference: float | None, bound: dict) -> dict:
        ok_bound = bound.get("ok") is not False
        ok_check = difference is not None and difference <= resolution.TOLERANCE
        check.update(relative_difference=difference, tolerance=resolution.TOLERANCE,
                     apriori=bound, resolved=bool(ok_bound and ok_check))
        check["unresolved"] = not check["resolved"]
        if check["unresolved"]:
            finer = resolution.finer(self.media.params)
            check["advice"] = bound.get("advice") or (
                f"refine to {resolution.describe(finer)} and compare" if finer is not None
                else "refine the solve")
            why = [] if ok_bound else [f"a-priori bound: {bound['points_per_feature']:.3g} "
                                       f"mesh sizes per feature of {bound['feature_scale']:.3g}"
                                       f", {bound['points_needed']:g} needed"]
            if not ok_check:
                why.append("no reference to check against" if difference is None else
                           f"differs from its reference by {difference:.1%} "
                           f"(tolerance {resolution.TOLERANCE:.0%})")
            check["why"] = "; ".join(why)
        else:
            check["advice"] = None
        return check

    def _reference_solve(self, boundary, bound: dict):
        """The finer solve for a varying fabric (None when the bound fails already: the
        advice says what to refine, a second under-resolved solve would not)."""
        finer = resolution.finer(self.media.params)
        if finer is None or bound.get("ok") is False:
            return None, None
        return self.media.solve(boundary, finer).stress, resolution.describe(finer)

    def point_load_check(self, g, depths, samples: int, stress: StressAt | None = None,
                         boundary=None) -> dict:
        t0 = time.perf_counter()
        boundary = boundary or probes.boundary_data(self.domain, g)
        residual = None
        if stress is None:
            sol = self.media.solve(boundary, None)
            stress, residual = sol.stress, float(sol.residual)
        a, z, P = probes.profiles(stress, g, depths, samples)
        FL = exact.local_fabric(self.F["mean"], g.along, g.depth_axis, g.inward)
        # where the (mean) fabric's narrow beam is read: a = centre - Re m_F z
        drift = exact.slopes(FL)[1].real
        narrow = min(1.0, _narrow(self.F["samples"], g)[0])
        bound = resolution.apriori(narrow, z, self.media.params,
                                   g.point(g.centre - drift * z, z))
        check = {"test": "point_load", "medium": "continuum", "side": g.side,
                 "depths": z.tolist(), "measured": _profile_numbers(a, z, P, g),
                 "residual": residual}
        centred = abs(g.centre - 0.5 * (g.a0 + g.a1)) <= 1e-9 * (g.a1 - g.a0)
        ref, window, key = None, np.ones(len(a), bool), "finer"
        if self.F["homogeneous"] and centred:
            window, reach = self._side_window(a, g, FL)
            check["side_decay_length"] = reach
            try:
                ref = exact.layer_patch_normal_profiles(
                    FL, g.a1 - g.a0, g.thickness, g.width, g.force, a, g.centre, z) \
                    if window.any() else None
            except ValueError as exc:    # more harmonics than the sum allows
                check["why_not_exact"] = str(exc)
            if ref is not None:
                key = "exact"
                check["reference"] = ("exact: the homogeneous layer of this thickness under a "
                                      "row of patches one layer width apart, over the middle "
                                      "half of the side (free side edges differ nearer)")
                check["compared_over"] = [float(a[window].min()), float(a[window].max())]
            elif not window.any():
                check["why_not_exact"] = (
                    f"a free side edge's influence reaches {reach:.3g} along the side, past "
                    "its middle half: the periodic layer is no reference there")
        if ref is None:
            window[:] = True
            finer, what = self._reference_solve(boundary, bound)
            ref = None if finer is None else probes.profiles(finer, g, depths, samples)[2]
            check["reference"] = None if what is None else f"finer solve ({what})"
        difference = None
        if ref is not None:
            aw, Pw, Rw = a[window], P[:, window], ref[:, window]
            check["measured"] = _profile_numbers(aw, z, Pw, g)
            check[key] = _profile_numbers(aw, z, Rw, g)
            difference = resolution.relative_difference(Pw, Rw)
            check["rms_difference"] = _max_rel(check["measured"]["rms"], check[key]["rms"])
            check["peak_difference"] = _max_rel(check["measured"]["peak"], check[key]["peak"])
        self._resolved(check, difference, bound)
        numbers = probes.analyse_profiles(a, z, P, g, anisotropy=self.F["mean_anisotropy"])
        return _labelled(check, numbers, t0)

    def saint_venant_check(self, g) -> dict:
        t0 = time.perf_counter()
        boundary = sv.boundary_data(self.domain, g)
        sol = self.media.solve(boundary, None)
        stress = sol.stress
        mid = g.point(np.array([g.mid]), np.zeros(1))[0]
        thin = min(1.0, 1.0 / _narrow(self.F["samples"], g)[1])
        bound = resolution.apriori(thin, g.wavelength / (2 * np.pi),
                                   self.media.params, mid)
        FL = exact.local_fabric(self.F["mean"], g.along, g.depth_axis, g.inward)
        reach = self._side_reach(g, FL)
        use_exact = self.F["homogeneous"] and reach <= 0.25 * (g.a1 - g.a0)
        reference, what = (None, None) if use_exact else self._reference_solve(boundary, bound)
        numbers = sv.analyse(stress, g, self.F["mean"], None, reference=reference)
        check = {"test": "saint_venant", "medium": "continuum", "side": g.side,
                 "reference": numbers["reference"] if use_exact
                 else (None if what is None else f"finer solve ({what})"),
                 "side_decay_length": reach, "residual": float(sol.residual),
                 "measured": numbers["decay_length_over_wavelength"],
                 "exact": numbers["exact_decay_length_over_wavelength"],
                 "half_plane": numbers["half_plane_decay_length_over_wavelength"]}
        ratio = numbers["ratio_to_exact"]
        has_ref = use_exact or reference is not None
        difference = None if ratio is None or not has_ref else \
            max(abs(ratio - 1), numbers["amplitude_difference"] or 0.0)
        self._resolved(check, difference, bound)
        return _labelled(check, numbers, t0)

    @staticmethod
    def _side_reach(g, FL) -> float:
        """How far along the side a free side edge's disturbance reaches: its decay length
        (H/π)/min(1, √det F/F_aa) (the modes e^{ip(z + ν a)}, Im ν = √det F/F_aa)."""
        Faa, Faz, Fzz = FL
        return float(g.thickness / np.pi / min(1.0, np.sqrt(Faa * Fzz - Faz ** 2) / Faa))

    def _side_window(self, a, g, FL) -> tuple[np.ndarray, float]:
        """The middle half of the side, if a free side edge's disturbance stays out of it."""
        reach = self._side_reach(g, FL)
        length = g.a1 - g.a0
        inside = np.abs(a - g.centre) <= 0.25 * length
        return (inside if reach <= 0.25 * length else np.zeros(len(a), bool)), reach

    # -- grains: the packing's own answer -------------------------------------------------
    def _grain_samples(self, g, points: int) -> int:
        width = self.media.kernel_width
        return int(min(points, max(51, np.ceil(KERNEL_POINTS * (g.a1 - g.a0) / width) + 1)))

    def point_load_grains(self, g, depths, points: int, stress=None, extra=None) -> dict:
        t0 = time.perf_counter()
        if stress is None:
            stress, extra = self.media.grains(probes.tractions(self.domain, g))
        numbers = probes.analyse(stress, g, depths, samples=self._grain_samples(g, points),
                                 anisotropy=self.F["mean_anisotropy"])
        label = {"elliptic": "elastic-like", "hyperbolic": "ray-like"}.get(numbers["indicates"])
        return {"test": "point_load", "medium": "grains", "transmission": label,
                "indicates": numbers["indicates"], "label": numbers["label"],
                "seconds": round(time.perf_counter() - t0, 3), **(extra or {}),
                "numbers": numbers}

    def saint_venant_grains(self, g) -> dict:
        t0 = time.perf_counter()
        stress, extra = self.media.grains(sv.tractions(g))
        # below the surface band where the coarse-graining kernel truncates (two widths)
        numbers = sv.analyse(stress, g, self.F["mean"], None,
                             min_depth=2 * self.media.kernel_width)
        ratio = numbers["ratio_to_exact"]
        label = None if numbers["indicates"] is None else \
            "no decay" if numbers["indicates"] == "hyperbolic" else "elastic-like"
        return {"test": "saint_venant", "medium": "grains", "transmission": label,
                "indicates": numbers["indicates"], "label": numbers["label"],
                "ratio_to_continuum": ratio,
                "seconds": round(time.perf_counter() - t0, 3), **extra, "numbers": numbers}

    # -- the case's tests -----------------------------------------------------------------
    def saint_venant_geometry(self, spec):
        kernel = self.media.kernel_width if self.media.grains is not None else None
        params = self.media.params if self.media.solve is not None else None
        return saint_venant_geometry(self.domain, spec, params, kernel, self.file)

    def run(self, specs: dict, probe=None) -> dict | None:
        """Every test of ``specs`` ({"point_load": spec, "saint_venant": spec}) on its media,
        and the case's own [probe] (``probe``: geometry, depths, samples, continuum stress
        and boundary or None, grain stress or None)."""
        checks: list[dict] = []
        grains: list[dict] = []
        if probe is not None:
            g, depths, samples, (stress, boundary), grain_stress = probe
            if stress is not None:
                checks.append({**self.point_load_check(g, depths, samples, stress, boundary),
                               "source": "[probe]"})
            if grain_stress is not None:
                grains.append({**self.point_load_grains(g, depths, samples, grain_stress, {}),
                               "source": "[probe] with [discrete]"})
        for name, spec in specs.items():
            media = self.default_media(spec)
            if name == "point_load":
                g = probes.geometry(self.domain, spec.side, spec.width, spec.force, spec.position)
                depths = spec.depths or probes.default_depths(g)
                if "continuum" in media:
                    checks.append(self.point_load_check(g, depths, spec.profile_points))
                if "grains" in media:
                    grains.append(self.point_load_grains(g, depths, spec.profile_points))
            else:
                g = self.saint_venant_geometry(spec)
                if "continuum" in media:
                    checks.append(self.saint_venant_check(g))
                if "grains" in media:
                    grains.append(self.saint_venant_grains(g))
        if not checks and not grains:
            return None
        return {"tests": checks + grains, "solve_checks": solve_checks(checks),
                "grains": grain_answer(grains, checks)}


def saint_venant_geometry(domain: Domain, spec, params=None, kernel_width: float | None = None,
                          file: str | None = None):
    """The Saint-Venant test's geometry, or a CaseError naming [verdict.saint_venant] periods
    when the solve (params) or the grains' kernel cannot represent its wavelength."""
    g = sv.geometry(domain, spec.side, spec.periods, spec.pressure)
    mesh = None
    if params is not None:
        hl = resolution.local_size(params, g.point(np.array([g.mid]), np.zeros(1))[0])
        mesh = None if hl is None else hl / (getattr(params, "order", None) or 1)
    problem = sv.unresolvable(g, mesh, kernel_width)
    if problem:
        raise CaseError(problem, file=file, key="verdict.saint_venant.periods")
    return g


def solve_checks(checks: list[dict]) -> dict | None:
    """By test: measured, reference, relative difference, resolved flag and advice."""
    if not checks:
        return None
    keys = ("reference", "measured", "exact", "finer", "half_plane", "relative_difference",
            "rms_difference", "peak_difference", "tolerance", "residual", "resolved", "unresolved",
            "advice", "why", "apriori", "indicates", "label", "source")
    out: dict = {}
    for c in checks:
        entry = {k: c[k] for k in keys if k in c}
        name = c["test"] if c["test"] not in out else f"{c['test']} ({c.get('source', '')})"
        out[name] = entry
    out["resolved"] = all(c["resolved"] for c in checks)
    return out


def _labelled(check: dict, numbers: dict, t0: float) -> dict:
    """The check with its label: none for an unresolved solve (only a resolved,
    reference-checked solve is read as behaviour), and its seconds."""
    if check["unresolved"]:
        numbers["indicates"] = None
        numbers["label"] = f"unresolved solve: no behaviour label ({check['why']})"
    check.update(indicates=numbers["indicates"], label=numbers["label"],
                 seconds=round(time.perf_counter() - t0, 3), numbers=numbers)
    return check


def grain_answer(grains: list[dict], checks: list[dict]) -> dict | None:
    """The packing's transmission (elastic-like, ray-like, no decay) with its numbers, and
    where it departs from the continuum theory's elastic-like answer, a statement saying so."""
    if not grains:
        return None
    by: dict[str, dict] = {}
    for t in grains:   # a [verdict.*] test over the case's own [probe]
        if t["test"] not in by or t.get("source") is None:
            by[t["test"]] = t
    labels = [t["transmission"] for t in by.values() if t["transmission"]]
    label = "no decay" if "no decay" in labels else "ray-like" if "ray-like" in labels else \
        "elastic-like" if labels else None
    out: dict = {"transmission": label}
    notes = []
    for name, t in by.items():
        n = t["numbers"]
        entry = {"transmission": t["transmission"], "label": t["label"]}
        if name == "saint_venant":
            entry.update(decay_length_over_wavelength=n["decay_length_over_wavelength"],
                         continuum_exact=n["exact_decay_length_over_wavelength"],
                         ratio_to_continuum=n["ratio_to_exact"])
            if t["transmission"] == "no decay":
                r = n["ratio_to_exact"]
                notes.append("the grains' periodic-load stress decays over ℓ/λ = "
                             f"{n['decay_length_over_wavelength'] or float('inf'):.3g}, "
                             + (f"{r:.2f}× " if r else "far beyond ")
                             + "the continuum's exact "
                             f"{n['exact_decay_length_over_wavelength']:.3g}")
        else:
            s = n["spread"]
            entry.update(rms=s["rms"], rms_fit=s["rms_fit"],
                         resolved_depths=s["resolved_depths"], pattern=n["pattern"])
            if t["transmission"] == "ray-like":
                notes.append(f"the grains' point load: {n['pattern']}")
        entry["force_solve"] = t.get("force_solve")
        out[name] = entry
    if notes:
        out["obeys_continuum"] = False
        out["statement"] = ("the packing does not obey the continuum theory here (an elliptic "
                            "equation transmits elastic-like): " + "; ".join(notes))
    else:
        out["obeys_continuum"] = None if label is None else True
        out["statement"] = None
    return out
