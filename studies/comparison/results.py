"""The grains-versus-continuum results of docs/results.md: run the cases, tabulate, plot.

    python studies/comparison/results.py [--out DIR] [--cases NAME,NAME] [--sweep]
        [--sweep-table CSV] [--ensemble CSV:BY:OVER ...] [--from-reports]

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
#: the stored DEM packings of studies/dem (seed 1 of each kind, each load), the shipped LAMMPS
#: packing, the dense LP packings and the synthetic network
CASES = ("dem-periodic-iso", "dem-periodic-biaxial", "dem-periodic-shear", "dem-walled-iso",
         "dem-walled-iso-point", "dem-walled-iso-patch", "dem-walled-iso-traction",
         "dem-walled-iso-wave", "dem-walled-iso-platen", "dem-walled-shear", "discrete-dem",
         "discrete-dense", "discrete-uniaxial", "discrete-dense-point-load",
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
    """Per value of the axes ``by`` (M, or a DEM ensemble's kind, or ``kind+state``): the
    mean, standard error and 95 % interval of the mean (Student's t over the seeds) over the
    axis ``over`` (the seeds) of each number, the verdict of the mean skills, and each
    packing's skill against isotropic elasticity with its own interval. Works on any sweep's
    results table."""
    from scipy.stats import t as student

    axes = by.split("+")
    rows = []
    for key, part in df.groupby(axes if len(axes) > 1 else axes[0], sort=False):
        ok = part[part["status"] == "ok"]
        keys = key if isinstance(key, tuple) else (key,)
        row = {a.rsplit(".", 1)[-1]: k if isinstance(k, str) else float(k)
               for a, k in zip(axes, keys, strict=True)}
        bad = part[part["status"] != "ok"]
        row.update(axes=[a.rsplit(".", 1)[-1] for a in axes], seeds=[str(s) for s in ok[over]],
                   failed=int(len(bad)), failed_seeds=[str(s) for s in bad[over]])
        half = float(student.ppf(0.975, len(ok) - 1)) if len(ok) > 1 else float("inf")
        for col in ENSEMBLE_COLUMNS:
            if col not in ok:
                continue
            v = ok[col].to_numpy(float)
            m, se = float(v.mean()), float(v.std(ddof=1) / np.sqrt(len(v)))
            row[col] = [m, se]
            row[f"{col}_ci95"] = [m - half * se, m + half * se]
            if col.startswith("skill_"):
                lo, hi = row[f"{col}_ci95"]
                row[f"{col}_verdict"] = "beats" if lo > 0 else "loses" if hi < 0 else \
                    "not resolved"
        per = ok[["skill_vs_isotropic", "skill_vs_isotropic_lo", "skill_vs_isotropic_hi"]]
        row["per_seed_skill_vs_isotropic"] = [[float(a), float(lo), float(hi)]
                                              for a, lo, hi in per.to_numpy(float)]
        row["seeds_beating_isotropic"] = int((per["skill_vs_isotropic_lo"] > 0).sum())
        row["seeds_losing_to_isotropic"] = int((per["skill_vs_isotropic_hi"] < 0).sum())
        rows.append(row)
    return rows


def ensemble_markdown(rows: list[dict]) -> str:
    """The ensemble table: per group the errors (mean ± s.e. over the seeds), each mean skill
    with its 95 % interval and verdict, how many packings resolve their own skill against
    isotropic elasticity either way, and the fabric correction's r and slope."""
    axes = rows[0]["axes"]
    head = (axes + ["seeds", "theory", "uniform", "isotropic", "mean fabric",
                    "skill vs uniform", "skill vs isotropic", "skill vs mean fabric",
                    "packings beating / losing to isotropic", "r", "slope"])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def ms(r, k, d=3):
        m, se = r[k]
        return f"{m:.{d}f} ± {se:.{d}f}"

    def sk(r, k):
        lo, hi = r[f"{k}_ci95"]
        return f"{r[k][0]:+.2f} [{lo:.2f}, {hi:.2f}] ({r[f'{k}_verdict']})"

    for r in rows:
        n = len(r["seeds"])
        lines.append("| " + " | ".join(
            [str(r[a]) for a in axes]
            + [str(n), ms(r, "grains_sigma_l2_rel"), ms(r, "uniform_sigma_l2_rel"),
               ms(r, "isotropic_sigma_l2_rel"), ms(r, "mean_fabric_sigma_l2_rel"),
               sk(r, "skill_vs_uniform"), sk(r, "skill_vs_isotropic"),
               sk(r, "skill_vs_mean_fabric"),
               f"{r['seeds_beating_isotropic']} / {r['seeds_losing_to_isotropic']} of {n}",
               ms(r, "correction_correlation", 2), ms(r, "correction_slope", 2)]) + " |")
    return "\n".join(lines)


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

    fig, ax = plt.subplots(figsize=(9.5, 4.4), dpi=110)
    names = list(cases)
    for k, b in enumerate(BASES):
        x = np.arange(len(names)) + (k - 1) * 0.22
        v = np.array([cases[n][f"skill_{b}"] for n in names])
        ci = np.array([cases[n][f"skill_{b}_ci95"] for n in names])
        ax.errorbar(x, v, yerr=[v - ci[:, 0], ci[:, 1] - v], fmt="o", ms=4, capsize=3,
                    label=f"against {b.replace('_', ' ')}")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xticks(np.arange(len(names)), names, rotation=35, ha="right", fontsize=8)
    ax.set_ylabel("skill = 1 − err(theory)/err(baseline)")
    ax.set_ylim(max(ax.get_ylim()[0], -2.0), min(ax.get_ylim()[1], 1.0))
    ax.legend(fontsize=8)
    ax.set_title("theory against grains: skill with 95 % block-bootstrap interval", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def ensemble_figure(ensembles: dict[str, list[dict]], path: Path) -> None:
    """Per ensemble group: each packing's skill against isotropic elasticity (dots) and the
    mean over the packings with its 95 % interval (bar), and the same for the mean fabric."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for rs in ensembles.values() for r in rs]
    labels = [" ".join(str(r[a]).replace("response-", "+") for a in r["axes"]) for r in rows]
    fig, ax = plt.subplots(figsize=(7.5, 3.8), dpi=110)
    x = np.arange(len(rows))
    per = [np.array(r["per_seed_skill_vs_isotropic"])[:, 0] for r in rows]
    for k, v in enumerate(per):
        ax.plot(np.full(len(v), k - 0.12), v, ".", color="0.6", ms=4,
                label="one packing vs isotropic" if k == 0 else None)
    for off, col, name in ((-0.12, "skill_vs_isotropic", "isotropic elasticity"),
                           (0.12, "skill_vs_mean_fabric", "mean fabric")):
        m = np.array([r[col][0] for r in rows])
        ci = np.array([r[f"{col}_ci95"] for r in rows])
        ax.errorbar(x + off, m, yerr=[m - ci[:, 0], ci[:, 1] - m], fmt="o", ms=5, capsize=3,
                    label=f"mean skill vs {name}, 95 % interval")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xticks(x, labels, rotation=25, ha="right", fontsize=8)
    ax.set_ylabel("skill = 1 − err(theory)/err(baseline)")
    ax.legend(fontsize=7)
    ax.set_title("DEM ensembles of LAMMPS packings (9 or 10 per group): theory against grains",
                 fontsize=9)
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
                         "(axes joined by +) over axis OVER, e.g. "
                         "out/sweeps/dem-walled/results.csv:kind+state:seed")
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
        print(f"\n{name}:\n" + ensemble_markdown(rows))
    if extra:
        ensemble_figure(extra, ROOT / "docs" / "figures" / "results-ensemble.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
