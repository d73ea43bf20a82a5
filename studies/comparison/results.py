"""The grains-versus-continuum results of docs/results.md: run the cases, tabulate, plot.

    python studies/comparison/results.py [--out DIR] [--cases NAME,NAME] [--sweep]
        [--sweep-table CSV] [--ensemble CSV:BY:OVER] [--from-reports]

runs each shipped discrete case (``cases/<name>.toml``, stage cache off) and, with
``--sweep``, the seed ensemble ``cases/sweeps/grains-vs-continuum.sweep.toml``; writes
``results.json`` (every number the results page states, with its 95 % interval), prints the
markdown tables of docs/results.md and draws ``docs/figures/results-skill.png`` (each skill
with its interval). ``tests/grains/test_results_numbers.py`` (slow) re-runs the cases and checks
each stated number against the committed ``studies/comparison/results.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
CASES = ("discrete-dem", "discrete-dense", "discrete-uniaxial", "discrete-dense-point-load",
         "discrete-point-load", "discrete-windows-synthetic")
BASES = ("uniform", "isotropic", "mean_fabric")
SWEEP = ROOT / "cases" / "sweeps" / "grains-vs-continuum.sweep.toml"


def summary(report: dict) -> dict:
    """The numbers of one case's report.json that the results page states."""
    c = report["comparison"]
    out = {"M": c.get("M"), "theory": c["sigma_l2_rel"],
           "theory_ci95": c["ci95"]["sigma_l2_rel"],
           "blocks": c["uncertainty"]["blocks"],
           "block_widths": c["uncertainty"]["block_widths"],
           "z": (report.get("network") or {}).get("z_mean"),
           "grains": (report.get("network") or {}).get("N"),
           "force_bearing": (report.get("network") or {}).get("N_RG"),
           "contacts": (report.get("network") or {}).get("N_C"),
           "premises_hold": (report.get("validity") or {}).get("holds")}
    for b in BASES:
        base = c["baselines"][b]
        sk = base["skill"]
        out[b] = base["sigma_l2_rel"]
        out[f"skill_{b}"] = sk["sigma_l2_rel"]
        out[f"skill_{b}_ci95"] = sk["ci95"]["sigma_l2_rel"]
        out[f"verdict_{b}"] = sk["resolved"]
        out[f"skill_{b}_by_band"] = [
            {"from_widths": r["from_widths"], "to_widths": r["to_widths"],
             "skill": r["sigma_l2_rel"], "ci95": r["ci95"]["sigma_l2_rel"],
             "verdict": r["resolved"]} for r in sk["by_distance_from_boundary"]]
    fc = c["fabric_correction"]
    out.update(correlation=fc["correlation"], correlation_ci95=fc["correlation_ci95"],
               slope=fc["slope"], slope_ci95=fc["slope_ci95"])
    return out


def run_case(name: str, out: Path) -> dict:
    from workbench import load_case
    from workbench import run_case as run

    case = load_case(ROOT / "cases" / f"{name}.toml")
    res = run(case, write=False, cache=False)
    if not res.ok:
        raise SystemExit(f"{name}: {res.error}")
    rep = json.loads(json.dumps(res.report(), default=str))
    (out / f"{name}.json").write_text(json.dumps(rep, indent=1))
    return summary(rep)


def run_sweep(out: Path, table: Path | None = None) -> list[dict]:
    """The seed ensemble: per M the mean and standard error over seeds of each number, and
    per case its own intervals (``table``: a results.csv the sweep already wrote)."""
    if table is not None:
        import pandas as pd

        df = pd.read_csv(table)
    else:
        from workbench.study import run_sweep as sweep

        df = sweep(SWEEP, out=out / "sweep", force=True)
    return ensemble(df, "fabric.M", "packing.seed")


ENSEMBLE_COLUMNS = ("grains_sigma_l2_rel", "uniform_sigma_l2_rel", "isotropic_sigma_l2_rel",
                    "mean_fabric_sigma_l2_rel", "skill_vs_uniform", "skill_vs_isotropic",
                    "skill_vs_mean_fabric", "correction_correlation", "correction_slope",
                    "sqrtM_over_L", "xi_f_over_bound")


def ensemble(df, by: str, over: str) -> list[dict]:
    """Per value of the axis ``by`` (M, or a DEM ensemble's kind): the mean and standard
    error over the axis ``over`` (the seeds) of each number, and each packing's skill against
    isotropic elasticity with its own interval. Works on any sweep's results table."""
    rows = []
    for key, part in df.groupby(by, sort=False):
        ok = part[part["status"] == "ok"]
        row = {by.rsplit(".", 1)[-1]: key if isinstance(key, str) else float(key),
               "seeds": [str(s) for s in ok[over]]}
        for col in ENSEMBLE_COLUMNS:
            if col not in ok:
                continue
            v = ok[col].to_numpy(float)
            row[col] = [float(v.mean()), float(v.std(ddof=1) / np.sqrt(len(v)))]
        row["per_seed_skill_vs_isotropic"] = [
            [float(a), float(lo), float(hi)] for a, lo, hi in
            ok[["skill_vs_isotropic", "skill_vs_isotropic_lo", "skill_vs_isotropic_hi"]]
            .to_numpy(float)]
        rows.append(row)
    return rows


def _ci(v, ci, digits=2):
    if v is None:
        return "—"
    s = f"{v:+.{digits}f}" if digits == 2 else f"{v:.{digits}f}"
    if ci is None:
        return s
    return f"{s} [{ci[0]:.{digits}f}, {ci[1]:.{digits}f}]"


def markdown(cases: dict[str, dict], sweep: list[dict] | None) -> str:
    lines = ["| case | M | blocks | theory | uniform | isotropic | mean fabric | skill vs "
             "uniform | skill vs isotropic | skill vs mean fabric | r(correction, residual) "
             "| slope |", "|" + "---|" * 12]
    for name, s in cases.items():
        lines.append(
            f"| `{name}` | {s['M']:.0f} | {s['blocks']} | {_ci(s['theory'], s['theory_ci95'], 3)} "
            f"| {s['uniform']:.3f} | {s['isotropic']:.3f} | {s['mean_fabric']:.3f} | "
            + " | ".join(f"{_ci(s[f'skill_{b}'], s[f'skill_{b}_ci95'])} ({s[f'verdict_{b}']})"
                         for b in BASES)
            + f" | {_ci(s['correlation'], s['correlation_ci95'])} | "
              f"{_ci(s['slope'], s['slope_ci95'])} |")
    if sweep:
        lines += ["", "| M | seeds | √M/L | ξ_f/bound | theory | uniform | isotropic | mean "
                  "fabric | skill vs uniform | skill vs isotropic | skill vs mean fabric | r | "
                  "slope |", "|" + "---|" * 13]
        def ms_of(r, k, d=3):
            m, se = r[k]
            return f"{m:.{d}f} ± {se:.{d}f}"

        for r in sweep:
            def ms(k, d=3, r=r):
                return ms_of(r, k, d)
            lines.append(
                f"| {r['M']:.0f} | {len(r['seeds'])} | {r['sqrtM_over_L'][0]:.2f} | "
                f"{r['xi_f_over_bound'][0]:.2f} | {ms('grains_sigma_l2_rel')} | "
                f"{ms('uniform_sigma_l2_rel')} | {ms('isotropic_sigma_l2_rel')} | "
                f"{ms('mean_fabric_sigma_l2_rel')} | {ms('skill_vs_uniform', 2)} | "
                f"{ms('skill_vs_isotropic', 2)} | {ms('skill_vs_mean_fabric', 2)} | "
                f"{ms('correction_correlation', 2)} | {ms('correction_slope', 2)} |")
    return "\n".join(lines)


def figure(cases: dict[str, dict], path: Path) -> None:
    """Each case's skill against the three baselines with its 95 % interval."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 3.8), dpi=110)
    names = list(cases)
    for k, b in enumerate(BASES):
        x = np.arange(len(names)) + (k - 1) * 0.22
        v = np.array([cases[n][f"skill_{b}"] for n in names])
        ci = np.array([cases[n][f"skill_{b}_ci95"] for n in names])
        ax.errorbar(x, v, yerr=[v - ci[:, 0], ci[:, 1] - v], fmt="o", ms=4, capsize=3,
                    label=b.replace("_", " "))
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xticks(np.arange(len(names)), names, rotation=20, ha="right", fontsize=8)
    ax.set_ylabel("skill = 1 − err(theory)/err(baseline)")
    ax.set_ylim(max(ax.get_ylim()[0], -2.0), min(ax.get_ylim()[1], 1.0))
    ax.legend(fontsize=8)
    ax.set_title("theory against grains: skill with 95 % block-bootstrap interval", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "results")
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--sweep", action="store_true")
    ap.add_argument("--sweep-table", type=Path,
                    help="with --sweep: tabulate this results.csv instead of running it")
    ap.add_argument("--ensemble", action="append", default=[], metavar="CSV:BY:OVER",
                    help="also tabulate a sweep's results.csv (a DEM ensemble, say) by axis BY "
                         "over axis OVER, e.g. out/sweeps/dem-periodic/results.csv:kind:seed")
    ap.add_argument("--from-reports", action="store_true",
                    help="tabulate the reports already in --out instead of running")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    names = [n for n in args.cases.split(",") if n]
    if args.from_reports:
        def read(n):
            f = args.out / f"{n}.json"
            return json.loads((f if f.is_file() else args.out / n / "report.json").read_text())
        cases = {n: summary(read(n)) for n in names}
    else:
        cases = {n: run_case(n, args.out) for n in names}
    sweep = run_sweep(args.out, args.sweep_table) if args.sweep else None
    extra = {}
    for spec in args.ensemble:
        import pandas as pd

        path, by, over = spec.rsplit(":", 2)
        extra[Path(path).parent.name] = ensemble(pd.read_csv(path), by, over)
    numbers = {"cases": cases, **({"sweep": sweep} if sweep else {}),
               **({"ensembles": extra} if extra else {})}
    (HERE / "results.json").write_text(json.dumps(numbers, indent=1) + "\n")
    figure(cases, ROOT / "docs" / "figures" / "results-skill.png")
    print(markdown(cases, sweep))
    for name, rows in extra.items():
        print(f"\n{name}: kind, seeds, skill vs isotropic (mean ± s.e.), r, slope")
        for r in rows:
            key = next(iter(r))
            print(f"| {r[key]} | {len(r['seeds'])} | "
                  + " | ".join(f"{r[c][0]:+.2f} ± {r[c][1]:.2f}" for c in
                               ("skill_vs_isotropic", "correction_correlation",
                                "correction_slope") if c in r) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
