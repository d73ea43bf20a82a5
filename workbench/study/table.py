"""The results table of a sweep: one row per case, in the sweep's axis order.

Columns: the case folder, the axis values, status and error, then the key numbers read from
each case's report by dotted path (``KEY_COLUMNS``, plus the sweep's own ``columns``), the
solver's unknowns, the seconds the case took, and how it ran (attempts, reused, worker).
A column whose path no case's report holds is left out. Adding a column is one entry here
or one line in the sweep file. With ``[sweep] spread`` (an axis, typically the packing
seed), ``spread_frame`` gives the mean and standard deviation of every number over that
axis, one row per combination of the others (spread.csv).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from workbench.study.execute import STUDY_HINT
from workbench.study.sweep import Sweep

#: column name -> dotted path into report.json
KEY_COLUMNS: dict[str, str] = {
    "verdict": "verdict",
    "basis": "classification.basis",
    "type": "classification.type",
    "min_eigenvalue_ratio": "classification.principal_symbol.min_eigenvalue_ratio",
    "negative_area_fraction": "classification.principal_symbol.negative_area_fraction",
    "k_star_max": "classification.dispersion.k_star_max",
    "min_wavelength": "classification.dispersion.min_wavelength",
    "oscillatory_area_fraction": "classification.dispersion.oscillatory_area_fraction",
    "oscillatory_area_fraction_without_gradient":
        "classification.dispersion.without_gradient.oscillatory_area_fraction",
    "noise_area_fraction": "classification.dispersion.noise_area_fraction",
    "response": "classification.response.indicates",
    "response_peaks": "classification.response.peaks_median",
    "width_exponent": "classification.response.width_exponent",
    "offset_exponent": "classification.response.offset_exponent",
    "psi_l2_rel": "errors.psi_l2_rel",
    "sigma_l2_rel": "errors.sigma_l2_rel",
    "M": "validity.M",
    "sqrtM_over_L": "validity.sqrtM_over_L",
    "xi_f_over_bound": "validity.xi_f_over_bound",
    "xi_f6_over_M": "validity.xi_f6_over_M",
    "premises_hold": "validity.holds",
    "grains_sigma_l2_rel": "comparison.sigma_l2_rel",
    # the baselines of theory.md §9 against the same grains: their errors and the theory's
    # skill = 1 - err(theory)/err(baseline) (positive: the theory is closer to the grains)
    "uniform_sigma_l2_rel": "comparison.baselines.uniform.sigma_l2_rel",
    "isotropic_sigma_l2_rel": "comparison.baselines.isotropic.sigma_l2_rel",
    "mean_fabric_sigma_l2_rel": "comparison.baselines.mean_fabric.sigma_l2_rel",
    "skill_vs_uniform": "comparison.baselines.uniform.skill.sigma_l2_rel",
    "skill_vs_isotropic": "comparison.baselines.isotropic.skill.sigma_l2_rel",
    "skill_vs_mean_fabric": "comparison.baselines.mean_fabric.skill.sigma_l2_rel",
    # their block-bootstrap 95 % intervals (docs/comparison.md) and the verdicts they allow
    "grains_sigma_l2_rel_lo": "comparison.ci95.sigma_l2_rel.0",
    "grains_sigma_l2_rel_hi": "comparison.ci95.sigma_l2_rel.1",
    **{f"skill_vs_{b}_{end}": f"comparison.baselines.{b}.skill.ci95.sigma_l2_rel.{i}"
       for b in ("uniform", "isotropic", "mean_fabric") for i, end in ((0, "lo"), (1, "hi"))},
    "verdict_vs_isotropic": "comparison.baselines.isotropic.skill.resolved",
    # the fabric correction (theory - mean fabric) against the residual (grains - mean fabric)
    "correction_correlation": "comparison.fabric_correction.correlation",
    "correction_correlation_lo": "comparison.fabric_correction.correlation_ci95.0",
    "correction_correlation_hi": "comparison.fabric_correction.correlation_ci95.1",
    "correction_slope": "comparison.fabric_correction.slope",
    "correction_slope_lo": "comparison.fabric_correction.slope_ci95.0",
    "correction_slope_hi": "comparison.fabric_correction.slope_ci95.1",
    "dofs": "solver.dofs",
    "residual": "solver.residual",
    "reused_stages": "reused_stages",
}

RUN_COLUMNS = ["seconds", "attempts", "reused", "worker"]


def lookup(report: dict | None, path: str) -> Any:
    """The value at a dotted path of a report, or None where any part is missing."""
    node: Any = report
    for part in path.split("."):
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        else:
            return None
    if isinstance(node, list) and all(isinstance(v, str) for v in node):
        return ",".join(node)
    return node if not isinstance(node, dict | list) else json.dumps(node)


def columns_of(sweep: Sweep) -> dict[str, str]:
    return {**KEY_COLUMNS, **sweep.columns}


def rows(sweep: Sweep, records: dict[str, dict]) -> list[dict]:
    """One row per case of the sweep; a case without a record is an error, not a gap."""
    cols = columns_of(sweep)
    out = []
    for job in sweep.cases:
        rec = records.get(job.id)
        if rec is None:
            raise RuntimeError(f"no outcome recorded for sweep case {job.id}")
        row = {"case": job.id, **job.axes, "status": rec["status"], "error": rec["error"]}
        report = rec.get("report")
        row.update({name: lookup(report, path) for name, path in cols.items()})
        row.update({k: rec.get(k) for k in RUN_COLUMNS})
        out.append(row)
    return out


def results_frame(sweep: Sweep, records: dict[str, dict]):
    """The table as a pandas DataFrame (columns no report holds dropped)."""
    try:
        import pandas as pd
    except ImportError:
        raise ImportError(f"a sweep's results table needs pandas: {STUDY_HINT}") from None
    df = pd.DataFrame(rows(sweep, records))
    report_cols = [c for c in columns_of(sweep) if c in df and c not in sweep.axes]
    empty = [c for c in report_cols if df[c].isna().all() and c not in sweep.columns]
    df = df.drop(columns=empty)
    df["reused"] = df["reused"].fillna(False).astype(bool)
    return df


def spread_frame(sweep: Sweep, df):
    """Mean, standard deviation (n - 1) and standard error of the mean (s.d./√n) over the
    sweep's ``spread`` axis of every numeric report column, over the cases that ran ok; one
    row per combination of the other axes, with ``cases`` and ``ok`` counts. None without a
    spread axis."""
    import pandas as pd

    over = sweep.spread
    if over is None:
        return None
    others = [a for a in sweep.axes if a != over]
    numbers = [c for c in columns_of(sweep) if c in df and c not in sweep.axes
               and pd.api.types.is_numeric_dtype(df[c])
               and not pd.api.types.is_bool_dtype(df[c])]
    groups = df.groupby(others, sort=False, dropna=False) if others else [((), df)]
    out = []
    for key, part in groups:
        row = dict(zip(others, key if isinstance(key, tuple) else (key,), strict=True))
        ok = part[part["status"] == "ok"]
        row.update(cases=len(part), ok=len(ok))
        for c in numbers:
            row[f"{c}_mean"], row[f"{c}_std"] = ok[c].mean(), ok[c].std()
            row[f"{c}_sem"] = row[f"{c}_std"] / np.sqrt(ok[c].notna().sum())
        out.append(row)
    return pd.DataFrame(out)


def write_table(df, out_dir: Path, name: str = "results") -> list[Path]:
    """<name>.csv, and <name>.parquet when pyarrow is installed."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / f"{name}.csv"]
    df.to_csv(paths[0], index=False)
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return paths
    paths.append(out_dir / f"{name}.parquet")
    df.to_parquet(paths[1], index=False)
    return paths
