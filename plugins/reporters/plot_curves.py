"""Line plots: point-load profiles with the fitted offsets and widths, the Saint-Venant decay,
errors by distance band, and a reusable log-log plot (for convergence and cost curves).

Numbers other parts of the workbench add to report.json are read by key and skipped when
absent, so a figure appears exactly when its numbers exist.
"""

from __future__ import annotations

import numpy as np


def _power_fit(z: np.ndarray, v: np.ndarray, exponent: float | None):
    """Prefactor C of v = C z^exponent in the least-squares sense of log v."""
    ok = np.isfinite(v) & (v > 0)
    if exponent is None or ok.sum() < 2:
        return None
    return float(np.exp(np.mean(np.log(v[ok]) - exponent * np.log(z[ok]))))


def probe_figure(result, width_in: float = 11.0):
    """σ_nn across the layer at each depth, and the offsets x_p(z) and widths w(z) with the
    power laws the verdict fitted."""
    resp = (result.classification.numbers.get("response")
            if result.classification is not None else None)
    if not resp or result.solution is None or result.case.model.probe is None:
        return None
    from matplotlib.figure import Figure

    from workbench.continuum import probe as probes

    p = result.case.model.probe
    g = probes.geometry(result.domain, p.side, p.width, p.force, p.position)
    rows = resp["depths"]
    z = np.array([r["z"] for r in rows])
    a = np.linspace(g.a0, g.a1, 401)
    pts = np.concatenate([g.point(a, np.full(len(a), zk)) for zk in z])
    prof = result.solution.stress(pts)[:, g.depth_axis].reshape(len(z), len(a))
    fig = Figure(figsize=(width_in, width_in * 0.42))
    fig.suptitle(f"{result.case.name}: response to a point load on the {g.side} side "
                 f"(force {p.force:g}, patch width {p.width:g})", fontsize=12)
    ax1, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.5, 1]})
    cmap = __import__("matplotlib").colormaps["viridis"]
    for k, (zk, s) in enumerate(zip(z, prof, strict=True)):
        ax1.plot(a - g.centre, s, color=cmap(k / max(len(z) - 1, 1)), lw=1.3,
                 label=f"z = {zk:.3g}")
    ax1.axhline(0.0, color="black", lw=0.6)
    ax1.set_xlabel("position along the loaded side, from the load")
    ax1.set_ylabel(r"$\sigma_{nn}$ (compression positive)")
    ax1.set_title("normal stress at depth z", fontsize=10)
    ax1.legend(fontsize=7, ncol=2)
    width = np.array([np.mean(r["widths"]) if r["widths"] else np.nan for r in rows])
    outer = np.array([max((abs(o) for o in r["offsets"]), default=np.nan) for r in rows])
    ax2.loglog(z, width, "o", color="#1b9e77", label="width w(z) (FWHM)")
    cw = _power_fit(z, width, resp.get("width_exponent"))
    if cw is not None:
        ax2.loglog(z, cw * z ** resp["width_exponent"], "-", color="#1b9e77",
                   label=f"fit w ∝ z^{resp['width_exponent']:.2f}")
    if np.isfinite(outer).any() and np.nanmax(outer) > 0:
        ax2.loglog(z, outer, "s", color="#d95f02", label=r"offset $x_p(z)$ of the outer peak")
        co = _power_fit(z, outer, resp.get("offset_exponent"))
        if co is not None:
            ax2.loglog(z, co * z ** resp["offset_exponent"], "-", color="#d95f02",
                       label=f"fit x_p ∝ z^{resp['offset_exponent']:.2f}")
    ax2.set_xlabel("depth z")
    ax2.set_ylabel("length")
    ax2.set_title(f"peaks (median {resp.get('peaks_median', float('nan')):g}): "
                  f"indicates {resp.get('indicates', '?')}", fontsize=10)
    ax2.grid(True, which="both", alpha=0.3)
    ax2.legend(fontsize=7)
    fig.tight_layout()
    return fig


def saint_venant_tests(report: dict) -> list[dict]:
    """The Saint-Venant decay tests the verdict ran (classification.behaviour.tests), each
    with its medium and numbers (depths, amplitude, and the exact amplitude when known)."""
    behaviour = (report.get("classification") or {}).get("behaviour") or {}
    tests = behaviour.get("tests") if isinstance(behaviour, dict) else None
    out = []
    for t in tests or []:
        n = t.get("numbers") if isinstance(t, dict) else None
        if t.get("test") == "saint_venant" and isinstance(n, dict) \
                and isinstance(n.get("depths"), list) and isinstance(n.get("amplitude"), list):
            out.append(t)
    return out


def saint_venant_figure(report: dict, name: str, width_in: float = 7.0):
    """Amplitude of a periodic, self-equilibrated load against depth, for each medium the
    test ran on, with the exact decay of the homogeneous medium when reported."""
    tests = saint_venant_tests(report)
    if not tests:
        return None
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, width_in * 0.62))
    ax = fig.add_subplot()
    for t in tests:
        n = t["numbers"]
        z = np.asarray(n["depths"], float)
        a = np.abs(np.array([np.nan if v is None else v for v in n["amplitude"]], float))
        ratio = n.get("decay_length_over_wavelength")
        label = f"{t.get('medium', '?')}" + (f": decay length {ratio:.3g} λ"
                                             if isinstance(ratio, int | float) else "")
        ax.semilogy(z, a, "o-", ms=4, label=label)
        exact = n.get("amplitude_exact")
        if isinstance(exact, list) and len(exact) == len(z):
            ax.semilogy(z, np.abs(np.array([np.nan if v is None else v for v in exact], float)),
                        "k--", lw=1, label="homogeneous medium, exact")
    wl = tests[0]["numbers"].get("wavelength")
    ax.set_xlabel("depth z" + (f" (load wavelength λ = {wl:.3g})"
                               if isinstance(wl, int | float) else ""))
    ax.set_ylabel("amplitude of the self-equilibrated stress")
    ax.set_title(f"{name}: Saint-Venant decay", fontsize=11)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _band_label(b: dict) -> str:
    lo, hi = b.get("from_widths"), b.get("to_widths")
    if hi is None or (isinstance(hi, float) and not np.isfinite(hi)):
        return f"≥ {lo:g}"
    return f"{lo:g}–{hi:g}"


def bands_figure(report: dict, name: str, width_in: float = 7.0):
    """Relative L2 error of the continuum stress (and of every baseline the comparison
    reports) against the coarse-grained grain stress, by distance band from the boundary."""
    comp = report.get("comparison")
    if not isinstance(comp, dict) or not comp.get("by_distance_from_boundary"):
        return None
    from matplotlib.figure import Figure

    curves = {"continuum (stress-geometry)": comp["by_distance_from_boundary"]}
    baselines = comp.get("baselines")
    if isinstance(baselines, dict):
        for key, b in baselines.items():
            bands = b.get("by_distance_from_boundary") if isinstance(b, dict) else None
            if bands:
                curves[key] = bands
    fig = Figure(figsize=(width_in, width_in * 0.62))
    ax = fig.add_subplot()
    labels = None
    width = 0.8 / len(curves)
    for k, (label, bands) in enumerate(curves.items()):
        labels = [_band_label(b) for b in bands]
        err = [b.get("sigma_l2_rel") if b.get("sigma_l2_rel") is not None else np.nan
               for b in bands]
        ax.bar(np.arange(len(bands)) + (k - (len(curves) - 1) / 2) * width, err, width,
               label=label)
    ax.set_xticks(np.arange(len(labels)), labels)
    ax.set_xlabel("distance from the boundary (kernel widths)")
    ax.set_ylabel(r"relative $L^2$ error of $\sigma$")
    ax.set_title(f"{name}: error against the coarse-grained grains, by band", fontsize=11)
    # headroom above the bars for the legend, which names every series and covers none
    tops = [p.get_height() for p in ax.patches if np.isfinite(p.get_height())]
    if tops:
        ax.set_ylim(0.0, 1.4 * max(tops))
    ax.legend(fontsize=8, loc="upper center", ncol=2, framealpha=0.9)
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    return fig
