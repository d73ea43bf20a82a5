"""Block-bootstrap intervals for the grains-versus-continuum comparison (docs/comparison.md).

The comparison's numbers are sums over sample points of a kernel-averaged field, whose values
are correlated over a few kernel widths: an interval that treats the points as independent
is far too narrow. The block bootstrap (Künsch 1989) resamples whole spatial blocks instead:
the sample points are grouped into square blocks of side ``block_widths`` kernel widths, and
each replicate draws as many blocks as there are, with replacement, weighting every point by
the number of times its block was drawn. Every sum the comparison needs is linear in those
weights, so a replicate is one product of a (replicates × blocks) count matrix with the
blocks' partial sums: all models, bands and components are resampled together (paired), and
the whole bootstrap is a handful of matrix products. The draws come from a seeded generator,
so the intervals reproduce to the last digit.

Resampling whole blocks loses the covariance across block edges, so the replicates' spread
is too small by a fraction of about w/b (block side b, kernel width w); their deviations from
the sample's value are scaled by 1/√(1 - w/b) before the percentile interval is taken (95 %
by default; measured coverage in tests/grains/test_comparison_uncertainty.py). A skill
1 - err(theory)/err(baseline) is called ``beats`` or ``loses`` only when its interval excludes
zero, and ``not resolved`` otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.continuum.accuracy import FROBENIUS

__all__ = ["BLOCK_WIDTHS", "REPLICATES", "SEED", "LEVEL", "Bootstrap", "annotate", "block_labels",
           "fabric_correction",
           "resolved", "interval"]

#: side of a bootstrap block in kernel widths (a kernel-averaged field decorrelates over
#: about two widths)
BLOCK_WIDTHS = 4.0
#: bootstrap replicates, the generator's seed and the interval's level
REPLICATES = 1000
SEED = 0
LEVEL = 0.95
#: fewest blocks worth resampling: a smaller domain gets smaller blocks, down to MIN_WIDTHS
MIN_BLOCKS = 16
MIN_WIDTHS = 2.0
COMPONENTS = ("xx", "yy", "xy")


def block_labels(points: np.ndarray, side: float) -> np.ndarray:
    """Block index (0 … B-1, only occupied blocks) of each point on a square grid of ``side``."""
    p = np.asarray(points, float)
    cell = np.floor((p - p.min(axis=0)) / side).astype(np.int64)
    _, labels = np.unique(cell[:, 0] * (cell[:, 1].max() + 1) + cell[:, 1],
                          return_inverse=True)
    return labels.ravel()


def interval(values: np.ndarray, level: float = LEVEL, center: float | None = None,
             inflate: float = 1.0) -> list[float] | None:
    """Percentile interval of bootstrap replicates (NaN replicates dropped); with ``center``
    (the sample's own value) the replicates' deviations from it are first scaled by
    ``inflate`` (the edge correction, see Bootstrap.inflation)."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if center is not None and np.isfinite(center):
        v = center + inflate * (v - center)
    if len(v) < 2:
        return None
    a = 0.5 * (1 - level)
    lo, hi = np.quantile(v, [a, 1 - a])
    return [float(lo), float(hi)]


def resolved(ci: list[float] | None) -> str:
    """'beats' when a skill's interval lies above zero, 'loses' below, else 'not resolved'."""
    if ci is None:
        return "not resolved"
    if ci[0] > 0:
        return "beats"
    if ci[1] < 0:
        return "loses"
    return "not resolved"


@dataclass
class Bootstrap:
    """Block-bootstrap weights for a set of sample points.

    ``sums(values)`` returns (1 + replicates, k): row 0 the plain sums over the points, the
    other rows the replicates' weighted sums.
    """

    labels: np.ndarray
    counts: np.ndarray          # (replicates, blocks) times each block is drawn
    side: float
    seed: int
    width: float = 0.0          # the kernel width (for the edge correction)

    @classmethod
    def on(cls, points: np.ndarray, width: float, block_widths: float = BLOCK_WIDTHS,
           replicates: int = REPLICATES, seed: int = SEED) -> Bootstrap:
        side = block_widths * width
        labels = block_labels(points, side)
        nb = int(labels.max()) + 1
        draws = np.random.default_rng(seed).integers(0, nb, (replicates, nb))
        flat = (np.arange(replicates)[:, None] * nb + draws).ravel()
        counts = np.bincount(flat, minlength=replicates * nb).reshape(replicates, nb)
        return cls(labels=labels, counts=counts.astype(float), side=float(side), seed=seed,
                   width=float(width))

    @property
    def inflation(self) -> float:
        """Scale of the replicates' deviations from the sample's value: the edge correction
        1/√(1 - w/b) (resampling whole blocks drops the covariance of points on either side
        of a block edge, a fraction of the variance of about w/b for a field averaged by a
        kernel of width w: measured 0.92-1.06 w/b on kernel-smoothed noise for b = 2-8 w),
        times the small-sample factor t_{B-1}/z · √(B/(B-1)) of B blocks (the replicates'
        variance is the plug-in one of B values)."""
        from scipy.stats import norm, t

        nb = max(self.blocks, 3)
        small = t.ppf(0.975, nb - 1) / norm.ppf(0.975) * np.sqrt(nb / (nb - 1))
        return float(small / np.sqrt(max(1.0 - self.width / self.side, 0.25)))

    def ci(self, reps: np.ndarray, level: float = LEVEL) -> list[float] | None:
        """The interval of a statistic from its (1 + replicates,) values (row 0 the sample)."""
        return interval(reps[1:], level, float(reps[0]), self.inflation)

    @property
    def blocks(self) -> int:
        return self.counts.shape[1]

    def sums(self, values: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        v = np.asarray(values, float).reshape(len(self.labels), -1)
        lab = self.labels
        if mask is not None:
            v, lab = v[mask], lab[mask]
        part = np.stack([np.bincount(lab, v[:, k], self.blocks) for k in range(v.shape[1])], 1)
        return np.concatenate([part.sum(axis=0)[None], self.counts @ part])

    def errors(self, pred: np.ndarray, ref: np.ndarray, mask=None) -> np.ndarray:
        """Relative L2 errors (tensor, then per component over the tensor norm) of pred
        against ref, (1 + replicates, 4): columns sigma_l2_rel, xx, yy, xy."""
        d2 = ((pred - ref) * FROBENIUS) ** 2
        r2 = np.sum((ref * FROBENIUS) ** 2, axis=1)
        s = self.sums(np.column_stack([d2.sum(1), d2, r2]), mask)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.sqrt(s[:, :4] / s[:, 4:5])

    def regression(self, x: np.ndarray, y: np.ndarray, mask=None) -> tuple[np.ndarray, ...]:
        """Pearson correlation and least-squares slope of y on x, both (N, 3) stress fields
        pooled over components (Frobenius weights, each component centred on its own mean),
        for the sample and every replicate: (r, slope), each (1 + replicates,)."""
        xf, yf = x * FROBENIUS, y * FROBENIUS
        cols = np.column_stack([np.ones(len(xf)), xf, yf, (xf * xf).sum(1), (yf * yf).sum(1),
                                (xf * yf).sum(1)])
        s = self.sums(cols, mask)
        with np.errstate(divide="ignore", invalid="ignore"):   # a replicate missing the band
            n = s[:, :1]
            mx, my = s[:, 1:4] / n, s[:, 4:7] / n
            sxx = s[:, 7] / n[:, 0] - (mx * mx).sum(1)
            syy = s[:, 8] / n[:, 0] - (my * my).sum(1)
            sxy = s[:, 9] / n[:, 0] - (mx * my).sum(1)
            return sxy / np.sqrt(sxx * syy), sxy / sxx


_KEYS = ("sigma_l2_rel", *COMPONENTS)


def _ci_of(boot: Bootstrap, reps: np.ndarray, level: float) -> dict:
    """{key: interval} over the columns of (1 + replicates, 4) error or skill values."""
    return {k: boot.ci(reps[:, c], level) for c, k in enumerate(_KEYS)}


def _skill_reps(theory: np.ndarray, base: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return 1.0 - theory / base


def annotate(out: dict, points: np.ndarray, width: float, grains: np.ndarray,
             theory: np.ndarray, baselines: dict[str, np.ndarray], bands,
             block_widths: float = BLOCK_WIDTHS, replicates: int = REPLICATES,
             seed: int = SEED, level: float = LEVEL) -> dict:
    """Add block-bootstrap intervals to a compare_stress result ``out`` in place: ``ci95``
    beside every error (theory and baselines, total and by band), ``ci95`` and ``resolved``
    beside every skill, ``fabric_correction`` (the correlation and slope of the residual
    grains - mean fabric on the correction theory - mean fabric) and ``uncertainty`` (how the
    intervals were made). All arrays are (N, 3) kernel-averaged stresses at ``points``."""
    span = np.ptp(np.asarray(points, float), axis=0)
    fit = float(np.sqrt(span.prod() / MIN_BLOCKS)) / width
    block_widths = max(min(block_widths, fit), min(MIN_WIDTHS, block_widths))
    boot = Bootstrap.on(points, width, block_widths, replicates, seed)
    masks = [None] + [m for _, m in bands]
    e_t = [boot.errors(theory, grains, m) for m in masks]
    ci_key = f"ci{round(100 * level)}"

    def put(target: dict, reps: list[np.ndarray]):
        target[ci_key] = _ci_of(boot, reps[0], level)
        for row, r in zip(target["by_distance_from_boundary"], reps[1:], strict=True):
            row[ci_key] = _ci_of(boot, r, level)

    put(out, e_t)
    for name, field in baselines.items():
        e_b = [boot.errors(field, grains, m) for m in masks]
        put(out["baselines"][name], e_b)
        sk = out["baselines"][name]["skill"]
        reps = [_skill_reps(t, b) for t, b in zip(e_t, e_b, strict=True)]
        put(sk, reps)
        sk["resolved"] = resolved(sk[ci_key]["sigma_l2_rel"])
        if sk["resolved"] == "not resolved":
            lo, hi = sk[ci_key]["sigma_l2_rel"]
            sk["why"] = (f"its {100 * level:.0f} % interval [{lo:.3f}, {hi:.3f}] contains zero "
                         f"({boot.blocks} bootstrap blocks of {block_widths:.2g} kernel "
                         "widths); it covers the noise within this packing, not the spread "
                         "between packings, which an ensemble of packings measures")
        for row in sk["by_distance_from_boundary"]:
            row["resolved"] = resolved(row[ci_key]["sigma_l2_rel"])
    if "mean_fabric" in baselines:
        out["fabric_correction"] = fabric_correction(boot, grains, theory,
                                                     baselines["mean_fabric"], bands, level)
    out["uncertainty"] = {
        "method": "spatial block bootstrap, percentile intervals", "level": level,
        "block_widths": float(block_widths), "block_side": float(block_widths * width),
        "blocks": boot.blocks, "inflation": boot.inflation,
        "replicates": int(replicates), "seed": int(seed),
        "verdicts": "beats / loses only where the skill's interval excludes zero",
        **({"note": f"only {boot.blocks} blocks of {block_widths:.2g} kernel widths: the "
                    "intervals rest on few independent regions (coverage below 95 %)"}
           if boot.blocks < MIN_BLOCKS else {})}
    return out


def fabric_correction(boot: Bootstrap, grains: np.ndarray, theory: np.ndarray,
                      mean_fabric: np.ndarray, bands, level: float = LEVEL) -> dict:
    """How the graded fabric's correction to the mean-fabric solution (theory - mean fabric)
    relates to what the mean-fabric solution misses (grains - mean fabric): their Pearson
    correlation and the least-squares slope of the residual on the correction (the amplitude
    ratio: 1 when the correction has the right size, above 1 when it is too weak, negative
    when it points the wrong way), with bootstrap intervals, in total and by band."""
    x, y = theory - mean_fabric, grains - mean_fabric
    ci_key = f"ci{round(100 * level)}"

    def one(mask):
        r, b = boot.regression(x, y, mask)
        return {"correlation": float(r[0]), f"correlation_{ci_key}": boot.ci(r, level),
                "slope": float(b[0]), f"slope_{ci_key}": boot.ci(b, level)}

    scale = float(np.sqrt(np.mean(np.sum((y * FROBENIUS) ** 2, 1))))
    size = float(np.sqrt(np.mean(np.sum((x * FROBENIUS) ** 2, 1))))
    return {"definition": "correction = theory - mean fabric, residual = grains - mean "
                          "fabric (both kernel-averaged alike); slope of residual on correction",
            **one(None), "correction_rms": size, "residual_rms": scale,
            "by_distance_from_boundary": [{**{k: b[k] for k in ("from_widths", "to_widths")},
                                           **one(m)} for b, m in bands]}
