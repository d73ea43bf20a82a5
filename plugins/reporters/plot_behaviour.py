"""The point-load evidence of the verdict's behaviour tests, as a chart of the numbers the
test decided on (report.json's classification.behaviour.tests): for each medium it ran on
(continuum, grains) the stress peaks under the load by depth, and their widths with the
fitted w² = w0² + (c z)^{2β} (docs/theory.md §6). Drawn from the report alone, so the figure
is exactly what the verdict read."""

from __future__ import annotations

import textwrap

import numpy as np

COLOURS = {"continuum": "#1b9e77", "grains": "#d95f02"}


def point_load_tests(report: dict) -> list[dict]:
    """The point-load tests in the report that carry their per-depth rows."""
    cls = report.get("classification") or {}
    beh = cls.get("behaviour") if isinstance(cls, dict) else None
    tests = beh.get("tests") if isinstance(beh, dict) else None
    out = []
    for t in tests or []:
        n = t.get("numbers") if isinstance(t, dict) else None
        if t.get("test") == "point_load" and isinstance(n, dict) \
                and isinstance(n.get("depths"), list) and n["depths"]:
            out.append(t)
    return out


def _fit_curve(fit: dict, z: np.ndarray) -> np.ndarray | None:
    if not isinstance(fit, dict) or not all(isinstance(fit.get(k), int | float)
                                            for k in ("beta", "w0", "c")):
        return None
    b, w0, c = fit["beta"], fit["w0"], fit["c"]
    growth = (c * z) ** (2 * b) if b > 0 else np.zeros_like(z)
    return np.sqrt(w0 ** 2 + growth)


def point_load_figure(report: dict, name: str, width_in: float = 11.0):
    """Peaks by depth and widths against depth, one row per medium; None without tests."""
    tests = point_load_tests(report)
    if not tests:
        return None
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, 0.42 * width_in * len(tests) + 0.6))
    axes = fig.subplots(len(tests), 2, squeeze=False, gridspec_kw={"width_ratios": [1.3, 1]})
    fig.suptitle(f"{name}: point-load response, the numbers the verdict read", fontsize=12)
    drawn = []
    for (ax1, ax2), t in zip(axes, tests, strict=True):
        n = t["numbers"]
        medium = t.get("medium", "?")
        colour = COLOURS.get(medium, "#444444")
        rows = n["depths"]
        z = np.array([r["z"] for r in rows], float)
        xs = [x for r in rows for x in r.get("offsets", [])]
        zs = [r["z"] for r in rows for _ in r.get("offsets", [])]
        hs = np.array([h for r in rows for h in r.get("heights", [])] or [1.0], float)
        size = 12 + 60 * np.abs(hs) / max(np.abs(hs).max(), 1e-300) if len(hs) == len(xs) \
            else 20
        ax1.scatter(xs, zs, s=size, color=colour, label=f"peaks of σ_nn ({len(xs)})")
        for k, tr in enumerate(n.get("tracks") or []):
            if isinstance(tr, dict) and isinstance(tr.get("offsets"), list) \
                    and len(tr["offsets"]) == len(tr.get("depths") or []) > 1:
                ax1.plot(tr["offsets"], tr["depths"], "-", color=colour, lw=0.8, alpha=0.7,
                         label="tracks across depths" if k == 0 else None)
        ax1.axvline(0.0, color="black", lw=0.6)
        width = n.get("width")
        if isinstance(width, int | float):
            ax1.axvspan(-width / 2, width / 2, color="#bbbbbb", alpha=0.4,
                        label=f"load patch (width {width:g})")
        ax1.invert_yaxis()
        ax1.set_xlabel("offset from the load along the loaded side")
        ax1.set_ylabel("depth z")
        ax1.set_title(textwrap.fill(f"{medium}: {t.get('label', '')}", 90), fontsize=8)
        ax1.legend(fontsize=7, loc="lower right")
        w = np.array([np.mean(r["widths"]) if r.get("widths") else np.nan for r in rows])
        ok = np.isfinite(w) & (w > 0) & (z > 0)
        ax2.plot(z[ok], w[ok], "o", color=colour, label="mean peak width (FWHM)")
        fit = n.get("width_fit")
        curve = _fit_curve(fit, z[ok])
        if curve is not None and ok.any():
            ax2.plot(z[ok], curve, "-", color=colour,
                       label=f"fit w² = w0² + (c z)^(2β), β = {fit['beta']:.2f}")
        ax2.set_xlabel("depth z")
        ax2.set_ylabel("width")
        ax2.set_title(f"{medium}: indicates {t.get('indicates') or 'nothing'}", fontsize=9)
        ax2.grid(True, alpha=0.3)
        if ax2.lines:
            ax2.legend(fontsize=7)
        drawn.append({"medium": medium, "peaks": len(xs), "widths": w[ok].tolist()})
    fig.tight_layout()
    fig.stressgeo_drawn = drawn
    return fig
