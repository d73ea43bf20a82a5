"""Colour scales for the png figures, chosen from the values (pure numpy; no plotting import).

A field that changes sign gets a diverging map centred on zero (each side stretched to its own
extreme, so a little tension beside a lot of compression still shows, and both sides ticked);
a one-signed field gets a sequential map over its own range. A field whose range is below
:data:`CONSTANT_FRACTION` of its size (or of the reference size the caller gives: the stress
scale of the whole figure, one wavelength across the domain for k* L/2π) is round-off, not
signal: it is stated as one value with the number, never painted as stripes. A few extreme
values (a point load's patch) would wash the rest of the picture out, so the range is clipped
at a high percentile, and a map whose caller caps it (the mobilised friction) says where:
the colour bar gets an arrow and the clipped values are counted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: a field whose range is below this fraction of its size is drawn as one value
CONSTANT_FRACTION = 1e-3
#: a range is clipped at this percentile when the extreme is this many times beyond it
CLIP_PERCENTILE = 99.0
CLIP_FACTOR = 3.0
#: the smaller side of a signed field must reach this fraction of the larger for a diverging map
SIGN_FRACTION = 0.01

#: default colour maps per quantity group: (sequential, diverging)
DEFAULT_CMAPS: dict[str, tuple[str, str]] = {
    "stress": ("YlOrRd", "RdBu_r"),     # compression positive: warm = compressive
    "shear": ("PuRd", "RdBu_r"),
    "psi": ("viridis", "PuOr_r"),
    "fabric": ("cividis", "PuOr_r"),
    "ratio": ("magma", "PuOr_r"),
    "wavenumber": ("Blues", "RdBu_r"),
    "difference": ("Greys", "RdBu_r"),
    "coulomb": ("Greens_r", "PiYG"),
    "mobilised": ("OrRd", "OrRd"),     # Mohr–Coulomb: red where friction is exceeded
    "loops": ("viridis", "viridis"),
}


@dataclass(frozen=True)
class Scale:
    """How to colour one field: the map, the range and whether it is centred on zero."""

    cmap: str
    vmin: float
    vmax: float
    centred: bool = False
    constant: float | None = None     # the value, when the field is the same everywhere
    extend: str = "neither"           # colour-bar arrows for clipped ends
    empty: bool = False               # no finite value at all
    spread: float = 0.0               # the range of a field stated as constant
    spread_limit: float = CONSTANT_FRACTION
    above: float = 0.0                # fraction of the values above vmax (clipped)
    below: float = 0.0                # fraction of the values below vmin
    top: float | None = None          # the largest value, when it is clipped

    @property
    def clipped(self) -> bool:
        return self.extend != "neither"


def _robust_range(v: np.ndarray) -> tuple[float, float, str]:
    lo, hi = float(v.min()), float(v.max())
    extend_lo = extend_hi = False
    if v.size >= 50:
        plo, phi = np.percentile(v, [100 - CLIP_PERCENTILE, CLIP_PERCENTILE])
        top = max(abs(plo), abs(phi), 1e-300)
        # clip a tail only when it runs far beyond the bulk on its own side of zero
        if phi > 0 and hi > CLIP_FACTOR * phi and hi - phi > 1e-3 * top:
            hi, extend_hi = float(phi), True
        if plo < 0 and lo < CLIP_FACTOR * plo and plo - lo > 1e-3 * top:
            lo, extend_lo = float(plo), True
    extend = {(False, False): "neither", (True, False): "min", (False, True): "max",
              (True, True): "both"}[(extend_lo, extend_hi)]
    return lo, hi, extend


def choose_scale(values: np.ndarray, group: str = "stress",
                 cmaps: dict[str, str] | None = None, signed: bool = True,
                 reference: float = 0.0, cap: float | None = None) -> Scale:
    """The scale for ``values`` (NaN ignored). ``group`` picks the default maps
    (:data:`DEFAULT_CMAPS`); ``cmaps`` overrides them by group (``"<group>"`` for the
    sequential map, ``"diverging"`` for every diverging one). ``signed=False`` never centres
    (a magnitude, a ratio). ``reference`` is the size the field's range is judged against
    (with its own largest magnitude, the larger counts); ``cap`` clips the range from above
    at a value the quantity is read against (marked as clipped)."""
    seq, div = DEFAULT_CMAPS.get(group, ("viridis", "RdBu_r"))
    cmaps = cmaps or {}
    seq, div = cmaps.get(group, seq), cmaps.get("diverging", div)
    v = np.asarray(values, dtype=float)
    v = v[~np.isnan(v)]
    finite = v[np.isfinite(v)]
    if finite.size == 0:
        return Scale(seq, 0.0, 1.0, empty=True)
    lo, hi = float(finite.min()), float(finite.max())
    ref = abs(float(reference))
    size = max(abs(lo), abs(hi), ref)
    if finite.size == v.size and (hi - lo <= CONSTANT_FRACTION * size or size == 0.0):
        if max(abs(lo), abs(hi)) <= CONSTANT_FRACTION * ref:    # round-off about zero
            return Scale(seq, -1.0, 1.0, constant=0.0, spread=max(abs(lo), abs(hi)),
                         spread_limit=CONSTANT_FRACTION * ref)
        c = float(finite.mean())
        return Scale(seq, c - 1.0, c + 1.0, constant=c, spread=hi - lo,
                     spread_limit=CONSTANT_FRACTION * size)
    if cap is not None and float(v.max()) > cap:
        return Scale(seq, min(lo, float(cap) * (1 - 1e-9)), float(cap), extend="max",
                     above=float((v > cap).mean()), top=float(v.max()))
    lo, hi, extend = _robust_range(finite)
    above = float((finite > hi).mean()) if extend in ("max", "both") else 0.0
    below = float((finite < lo).mean()) if extend in ("min", "both") else 0.0
    top = float(finite.max()) if above else None
    # a sign change counts when the minority side reaches SIGN_FRACTION of the other side;
    # less (round-off, a sliver at a corner) is shown on a sequential map that includes it
    if signed and lo < 0.0 < hi and min(-lo, hi) >= SIGN_FRACTION * max(-lo, hi):
        return Scale(div, lo, hi, centred=True, extend=extend, above=above, below=below,
                     top=top)
    return Scale(seq, lo, hi, extend=extend, above=above, below=below, top=top)


def scale_ticks(scale: Scale, per_side: int = 2) -> list[float]:
    """Colour-bar ticks: for a centred scale ``per_side`` + 1 on each side of zero (both
    slopes of a two-slope bar are ticked, however short one is); else 5 across the range."""
    if scale.constant is not None or scale.empty:
        return []
    if scale.centred:
        span = scale.vmax - scale.vmin
        # a side under a quarter of the bar gets its extreme only (labels would collide)
        n_neg = per_side if -scale.vmin >= 0.25 * span else 1
        n_pos = per_side if scale.vmax >= 0.25 * span else 1
        neg = list(np.linspace(scale.vmin, 0.0, n_neg + 1))
        pos = list(np.linspace(0.0, scale.vmax, n_pos + 1))[1:]
        ticks = neg + pos
        if min(-scale.vmin, scale.vmax) < 0.15 * span:
            # the short side's extreme is its tick; a 0 beside it would print over it
            ticks = [t for t in ticks if t != 0.0]
        return [float(t) for t in ticks]
    span = scale.vmax - scale.vmin
    # an end that is zero to round-off (4.5e-13 on a bar to 0.5) is labelled 0
    return [0.0 if abs(t) < 1e-9 * span else float(t)
            for t in np.linspace(scale.vmin, scale.vmax, 5)]


def diverging_colours(scale: Scale, n: int = 256) -> np.ndarray:
    """RGBA colours at n values evenly spaced over [vmin, vmax] of a centred scale: zero
    gets the map's middle colour and each side spans its half of the map to its own extreme
    (a two-slope map as a table that is linear in the value)."""
    import matplotlib as mpl

    v = np.linspace(scale.vmin, scale.vmax, n)
    t = np.where(v < 0, 0.5 - 0.5 * v / scale.vmin, 0.5 + 0.5 * v / scale.vmax)
    return mpl.colormaps[scale.cmap](t)


def constant_text(label: str, scale: Scale) -> str:
    """What a map of a constant field says instead of colours: the value, and how little it
    varies (its range, and the size it is below)."""
    if scale.empty:
        return "no value"
    text = f"{label} = {format_value(scale.constant)} everywhere"
    if scale.spread > 0:
        what = "|values| up to" if scale.constant == 0.0 else "range"
        size = scale.spread_limit / CONSTANT_FRACTION
        text += (f"\n({what} {format_value(scale.spread)}: below {CONSTANT_FRACTION:g} × "
                 f"{format_value(size)})")
    return text


def describe_clip(scale: Scale) -> str:
    """Words for the clipped ends of a scale ('' when nothing is clipped)."""
    out = []
    if scale.extend in ("max", "both"):
        out.append(f"{scale.above:.1%} above {format_value(scale.vmax)}"
                   + (f" (max {format_value(scale.top)})" if scale.top is not None
                      and np.isfinite(scale.top) else " (some infinite)"
                      if scale.top is not None else ""))
    if scale.extend in ("min", "both"):
        out.append(f"{scale.below:.1%} below {format_value(scale.vmin)}")
    return "clipped: " + ", ".join(out) if out else ""


def format_value(x: float) -> str:
    """A number as a person writes it: 4 significant digits, no exponent for ordinary sizes."""
    if x == 0 or not np.isfinite(x):
        return f"{x:g}"
    if 1e-3 <= abs(x) < 1e5:
        return f"{x:.4g}"
    return f"{x:.3e}"
