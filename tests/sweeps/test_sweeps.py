"""Sweeps: expansion and validation, the same table from a Dask cluster and the local pool,
worker loss, resumption, shared packings, failed cases, the summary files, and the stripe
sweep's prediction change at the period theory.md §6 gives."""

from __future__ import annotations

import copy
import csv
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import CASES
from workbench.cli.main import main
from workbench.errors import CaseError
from workbench.study import load_sweep, run_sweep
from workbench.study.execute import plan_groups

#: how the cases ran; reused_stages too: the stage cache persists on disk between sweeps
RUN_COLUMNS = ["seconds", "attempts", "reused", "worker", "reused_stages"]

pytestmark = pytest.mark.requires("pandas", "distributed")


def assert_same_table(a, b) -> None:
    """Equal tables but for how the cases ran (seconds, worker, attempts, reuse)."""
    import pandas as pd

    pd.testing.assert_frame_equal(a.drop(columns=RUN_COLUMNS), b.drop(columns=RUN_COLUMNS))


def mms_sweep(h: list[float], a: list[float], **settings) -> dict:
    """Manufactured-solution cases on the 2 × 1 rectangle (fd), Fxx = 1 + a x."""
    return {
        "sweep": {"solver.h": h, "a": a, **settings},
        "domain": {"shape": "rectangle", "bounds": [0.0, 0.0, 2.0, 1.0]},
        "fabric": {"estimator": "expression", "Fxx": "1 + {a}*x", "Fxy": "0.1*sin(y)",
                   "Fyy": "0.6"},
        "loading": {"kind": "exact", "psi": "exp(0.5*x)*cos(y) + x**2*y"},
        "solver": {"backend": "fd", "h": 0.1},
        "output": {"formats": ["json"]},
    }


def fd_unknowns(h: float) -> int:
    """ψ on the (nx+1)(ny+1) grid plus the ghost ring and its 4 corners: (nx+3)(ny+3)."""
    return (round(2 / h) + 3) * (round(1 / h) + 3)


def test_product_and_zip_expansion(tmp_path):
    sw = load_sweep(mms_sweep([0.1, 0.05], [0.1, 0.2, 0.3]), out=tmp_path)
    assert len(sw.cases) == 6
    assert [c.axes for c in sw.cases[:3]] == [{"solver.h": 0.1, "a": a} for a in (0.1, 0.2, 0.3)]
    job = sw.cases[4]  # h = 0.05, a = 0.2
    assert job.raw["solver"]["h"] == 0.05 and job.raw["fabric"]["Fxx"] == "1 + 0.2*x"
    assert Path(job.out_dir) == tmp_path / "cases" / job.id
    zipped = load_sweep(mms_sweep([0.1, 0.05], [0.1, 0.2], mode="zip"), out=tmp_path)
    assert [c.axes for c in zipped.cases] == [{"solver.h": 0.1, "a": 0.1},
                                              {"solver.h": 0.05, "a": 0.2}]
    with pytest.raises(CaseError, match=r"\[sweep\] mode: Input should be 'product' or 'zip'"):
        load_sweep(mms_sweep([0.1], [0.1], mode="grid"))
    with pytest.raises(CaseError, match=r"\[sweep\] workers: .*greater than or equal to 1"):
        load_sweep(mms_sweep([0.1], [0.1], workers=0))
    with pytest.raises(CaseError, match=r"\[sweep\] mode.*equal length"):
        load_sweep(mms_sweep([0.1, 0.05], [0.1, 0.2, 0.3], mode="zip"))


def test_given_out_is_relative_to_the_working_directory(tmp_path, monkeypatch):
    """A folder given by the caller (``--out``, ``out=``) is a command-line path: relative to
    where the user stands; the sweep file's own ``out`` key is relative to the file."""
    sweep = tmp_path / "sub" / "s.sweep.toml"
    sweep.parent.mkdir()
    (tmp_path / "sub" / "base.toml").write_text((CASES / "demo.toml").read_text())
    sweep.write_text('[sweep]\nbase = "base.toml"\nout = "own"\n"solver.h" = [0.2]\n')
    monkeypatch.chdir(tmp_path)
    assert load_sweep(sweep, out="given").out_dir == tmp_path / "given"
    assert load_sweep(sweep).out_dir == tmp_path / "sub" / "own"


def test_exclude_leaves_out_matching_combinations(tmp_path):
    spec = mms_sweep([0.1, 0.05], [0.1, 0.2, 0.3])
    h, second = "solver.h", "a"
    spec["sweep"]["exclude"] = [{h: 0.05, second: [0.2, 0.3]}]
    sw = load_sweep(spec, out=tmp_path)
    got = sorted((c.axes[h], c.axes[second]) for c in sw.cases)
    assert got == [(0.05, 0.1), (0.1, 0.1), (0.1, 0.2), (0.1, 0.3)]
    for bad, match in (({"nope": 1}, "not an axis"), ({h: 0.7}, "not a value of that axis")):
        spec["sweep"]["exclude"] = [bad]
        with pytest.raises(CaseError, match=match):
            load_sweep(spec, out=tmp_path)


def test_every_case_is_validated_before_any_runs(tmp_path):
    bad = mms_sweep([0.1, "fine"], [0.1])
    with pytest.raises(CaseError, match=r"case h-fine_a-0\.1.*\[solver\] h"):
        run_sweep(bad, out=tmp_path, workers=1)
    assert not (tmp_path / "cases").exists()  # nothing ran
    with pytest.raises(CaseError, match=r"axis 'b' is neither a case key"):
        load_sweep({**mms_sweep([0.1], [0.1]), "sweep": {"b": [1, 2]}})
    unbalanced = mms_sweep([0.1], [0.1])
    unbalanced["loading"] = {"kind": "traction", "top": {"tx": "0", "ty": "{a}"}}
    with pytest.raises(CaseError, match=r"case .*net force"):
        load_sweep(unbalanced)


def test_cli_bad_sweep_file_exits_2(tmp_path, capsys):
    path = tmp_path / "bad.sweep.toml"
    path.write_text('[sweep]\n"fabric.M" = 3\n[domain]\nshape = "rectangle"\n')
    assert main(["sweep", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "[sweep] \"fabric.M\"" in err and "list of values" in err
    path.write_text('[sweep]\n"fabric.M" = [3.0]\nexclude = [{ seed = 1 }]\n'
                    '[domain]\nshape = "rectangle"\n')
    assert main(["sweep", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "exclude" in err and "'seed', not an axis" in err


def test_dask_cluster_table_equals_local_pool(tmp_path):
    """12 cases through a LocalCluster's scheduler address, as a user with a real cluster
    would, and the same sweep on the local pool: equal tables."""
    from dask.distributed import LocalCluster

    sweep = mms_sweep([0.1, 0.05, 0.04, 0.025], [0.1, 0.3, 0.5])
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster:
        on_dask = run_sweep(sweep, out=tmp_path / "dask", scheduler=cluster.scheduler_address,
                            summary=False)
    on_pool = run_sweep(sweep, out=tmp_path / "pool", workers=2, summary=False)
    assert len(on_dask) == 12 and (on_dask["status"] == "ok").all()
    assert_same_table(on_dask, on_pool)
    pid = str(os.getpid())
    for df in (on_dask, on_pool):  # really elsewhere, on two processes
        assert df["worker"].nunique() == 2 and not df["worker"].str.endswith(pid).any()
    # the numbers are the solver's: grid unknowns, second-order σ errors
    assert list(on_pool["dofs"]) == [fd_unknowns(h) for h in on_pool["solver.h"]]
    for _, part in on_pool.groupby("a"):
        err = part.set_index("solver.h")["sigma_l2_rel"]
        assert 3.5 < err[0.1] / err[0.05] < 4.5 and err[0.025] < 1e-4


def _first_record_writer(records: Path, limit: float) -> tuple[str, str, int]:
    """The first case record a pool worker stores: its name, text and the worker's pid
    (polled every millisecond, so the kill that follows lands while that worker is still
    handing its group back to the pool)."""
    t0 = time.time()
    while time.time() - t0 < limit:
        for path in records.glob("[!.]*.json"):
            text = path.read_text()
            return path.stem, text, int(json.loads(text)["worker"].rsplit(":", 1)[1])
        time.sleep(0.001)
    raise AssertionError(f"no case stored within {limit} s")


#: the sweep in its own process, so that however the pool behaves the test's wait is bounded;
#: run from a second thread, the pool's workers fork from a forkserver instead of the sweep
SWEEP_PROCESS = """
import json, sys, threading
from workbench.study import run_sweep
sweep, out, retries, thread = json.loads(sys.argv[1]), sys.argv[2], int(sys.argv[3]), sys.argv[4]
run = lambda: run_sweep(sweep, out=out, workers=2, retries=retries,
                        summary=False).to_pickle(out + "/df.pkl")
if thread == "thread":
    t = threading.Thread(target=run)
    t.start()
    t.join()
else:
    run()
"""


@pytest.mark.parametrize("retries, thread", [(2, "main"), (0, "thread")])
def test_killed_worker_leaves_others_intact(tmp_path, retries, thread):
    """SIGKILL the worker that has just stored a case, while it hands its group back to
    the pool: the pool notices, the cases in flight are retried, or with retries = 0
    reported lost; none is missing and nothing stored is rewritten."""
    import pandas as pd

    sweep = mms_sweep([0.02], [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8])
    out = tmp_path / "sweep"
    out.mkdir()
    proc = subprocess.Popen([sys.executable, "-c", SWEEP_PROCESS, json.dumps(sweep), str(out),
                             str(retries), thread], start_new_session=True)
    try:
        first, first_text, pid = _first_record_writer(out / "records", 120)
        assert pid != proc.pid, "the sweep should be running on pool workers"
        os.kill(pid, signal.SIGKILL)
        before = {p.stem: p.read_text() for p in out.glob("records/[!.]*.json")}
        assert before[first] == first_text
        try:
            assert proc.wait(120) == 0
        except subprocess.TimeoutExpired:
            pytest.fail("the sweep still waits 120 s after its pool worker was killed")
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    df = pd.read_pickle(out / "df.pkl")
    assert len(df) == 8  # every case has a row
    for case_id, text in before.items():  # stored before the kill, untouched since
        assert (out / "records" / f"{case_id}.json").read_text() == text
    ok = df[df["status"] == "ok"]
    assert list(ok["dofs"]) == [fd_unknowns(0.02)] * len(ok)
    assert (ok["sigma_l2_rel"] < 1e-3).all()
    by_killed = ok[ok["worker"].str.endswith(f":{pid}")]  # nothing stored after its death
    assert set(by_killed["case"]) <= set(before)
    if retries:
        assert len(ok) == 8 and df["attempts"].max() >= 2
    else:
        lost = df[df["status"] == "lost"]
        assert len(lost) >= 1 and len(ok) + len(lost) == 8
        assert lost["error"].str.contains("worker process died").all()


def test_killed_dask_worker_task_is_rescheduled(tmp_path):
    """On a cluster the scheduler reruns a dead worker's task elsewhere: no case missing."""
    from dask.distributed import Client, LocalCluster

    sweep = mms_sweep([0.02], [0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    out = tmp_path / "sweep"
    holder = {}
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster, Client(cluster) as client:
        pids = list(client.run(os.getpid).values())
        thread = threading.Thread(target=lambda: holder.update(df=run_sweep(
            sweep, out=out, scheduler=cluster.scheduler_address, summary=False)))
        t0 = time.time()
        thread.start()
        while not list(out.glob("records/[!.]*.json")) and time.time() - t0 < 120:
            time.sleep(0.05)
        before = {p.stem: p.read_text() for p in out.glob("records/[!.]*.json")}
        os.kill(pids[0], signal.SIGKILL)
        thread.join(300)
    df = holder["df"]
    assert len(df) == 6 and (df["status"] == "ok").all()
    assert list(df["dofs"]) == [fd_unknowns(0.02)] * 6
    for case_id, text in before.items():
        assert (out / "records" / f"{case_id}.json").read_text() == text


def test_rerun_skips_unchanged_cases(tmp_path):
    sweep = mms_sweep([0.1], [0.1, 0.2, 0.3])
    first = run_sweep(sweep, out=tmp_path, workers=1, summary=False)
    stamps = {p: p.stat().st_mtime_ns for p in tmp_path.glob("records/[!.]*.json")}
    again = run_sweep(sweep, out=tmp_path, workers=1, summary=False)
    assert again["reused"].all() and not first["reused"].any()
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    assert_same_table(first, again)
    grown = mms_sweep([0.1], [0.1, 0.2, 0.3, 0.4])
    df = run_sweep(grown, out=tmp_path, workers=1, summary=False)
    assert list(df["reused"]) == [True, True, True, False]
    edited = copy.deepcopy(grown)
    edited["fabric"]["Fyy"] = "0.7"  # a changed input invalidates every stored result
    assert not run_sweep(edited, out=tmp_path, workers=1, summary=False)["reused"].any()


def test_failed_case_is_recorded_and_others_run(tmp_path, capsys):
    """Fxx = 1 - a x turns indefinite for a > 0.5 on [0, 2]: that solve is refused at run
    time, the verdict still reported, the other cases solved; the CLI exits 1."""
    sweep = mms_sweep([0.1], [0.2, 0.8, 0.4])
    sweep["fabric"]["Fxx"] = "1 - {a}*x"
    text = ("[sweep]\n\"solver.h\" = [0.1]\na = [0.2, 0.8, 0.4]\n"
            + (CASES / "aniso-mms.toml").read_text().replace('"1 + 0.3*x"', '"1 - {a}*x"'))
    path = tmp_path / "s.sweep.toml"
    path.write_text(text)
    assert main(["sweep", str(path), "--out", str(tmp_path / "cli"), "--workers", "1"]) == 1
    assert "refused: type mixed" in capsys.readouterr().err
    df = run_sweep(sweep, out=tmp_path / "api", workers=1, summary=False)
    assert list(df["status"]) == ["ok", "failed", "ok"]
    assert "refused: type mixed" in df["error"][1] and df["verdict"][1] == "mixed"
    assert list(df["verdict"]) == ["elliptic", "mixed", "elliptic"]
    assert df["sigma_l2_rel"][0] < 1e-2 and np.isnan(df["sigma_l2_rel"][1])


def test_cases_sharing_a_packing_run_together_and_reuse_it(tmp_path):
    sweep = {"sweep": {"fabric.M": [8.0, 12.0, 16.0], "packing.seed": [1, 2]},
             "packing": {"source": "synthetic", "size": [20.0, 20.0], "seed": 1},
             "verdict": {"grid_points": 30},
             "fabric": {"estimator": "loop", "M": 10.0},
             "domain": {"shape": "packing", "region": "box"},
             "output": {"formats": ["json"]}}
    sw = load_sweep(sweep, out=tmp_path)
    groups = plan_groups(sw.cases, 2)
    assert sorted(sorted(c.axes["fabric.M"] for c in g) for g in groups) == \
        [[8.0, 12.0, 16.0]] * 2
    assert all(len({c.axes["packing.seed"] for c in g}) == 1 for g in groups)
    df = run_sweep(sw, workers=2, summary=False)
    assert (df["status"] == "ok").all()
    for _, part in df.groupby("packing.seed"):  # the packing loaded once per seed
        assert part["reused_stages"].fillna("").str.contains("packing").sum() == 2
    assert sorted(df["M"].round(6)) == sorted(df["fabric.M"].round(6))


@pytest.mark.requires("matplotlib")
def test_table_plots_and_index(tmp_path):
    df = run_sweep(mms_sweep([0.1, 0.05], [0.1, 0.3]), out=tmp_path, workers=1)
    with open(tmp_path / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["case"] for r in rows] == list(df["case"])
    for r in rows:  # the csv holds each case's own report numbers
        rep = json.loads((tmp_path / "cases" / r["case"] / "report.json").read_text())
        assert math.isclose(float(r["sigma_l2_rel"]), rep["errors"]["sigma_l2_rel"],
                            rel_tol=1e-12)
        assert int(r["dofs"]) == rep["solver"]["dofs"] == fd_unknowns(float(r["solver.h"]))
    try:
        import pyarrow  # noqa: F401
        has_arrow = True
    except ImportError:
        has_arrow = False
    assert (tmp_path / "results.parquet").exists() == has_arrow
    varying = [c for c in ("sigma_l2_rel", "psi_l2_rel", "dofs", "min_eigenvalue_ratio")
               if df[c].nunique() > 1]
    for col in varying:
        for axis in ("solver.h", "a"):
            assert (tmp_path / "plots" / f"{col}--{axis}.png").stat().st_size > 1000
    page = (tmp_path / "index.html").read_text()
    for case_id in df["case"]:
        assert f'href="cases/{case_id}/report.json"' in page
    assert page.count("<img ") == len(list((tmp_path / "plots").glob("*.png")))


def stripe_critical_period(a: float, L: float, threshold: float) -> float:
    """The period below which the dispersion criterion fires (theory.md §6) for
    Fxx = 1 + a sin(2π x/P), Fyy = 1: k*² = a q² s / (1 - a s) where s = -sin > 0, so
    2π/k* ≤ L where s ≥ r / (a (1 + r)), r = (P/L)²; that band is the fraction
    (π - 2 asin c)/(2π) of a period, equal to the threshold at c = cos(π threshold)."""
    c = math.cos(math.pi * threshold)
    return L * math.sqrt(a * c / (1 - a * c))


def stripe_sweep(with_probe: bool) -> dict:
    with open(CASES / "sweeps" / "stripes.sweep.toml", "rb") as fh:
        raw = tomllib.load(fh)
    raw["sweep"].pop("out")
    if not with_probe:
        raw.pop("probe")
        raw.pop("solver")
    return raw


def check_stripe_table(df) -> None:
    L, threshold = math.sqrt(17.0), 0.05
    assert np.allclose(df["L"], L) and np.allclose(df["area_threshold"], threshold)
    for a, part in df.groupby("amplitude"):
        part = part.sort_values("period")
        # the paper's frozen criterion (without the gradient term), whose closed form is known
        fires = (part["oscillatory_area_fraction_without_gradient"] > threshold).to_numpy()
        periods = part["period"].to_numpy()
        change = int(np.argmin(fires))  # the first period where it no longer fires
        assert fires[:change].all() and not fires[change:].any()
        step = periods[1] - periods[0]
        measured = 0.5 * (periods[change - 1] + periods[change])
        expected = stripe_critical_period(a, L, threshold)
        assert abs(measured - expected) <= step, (a, measured, expected)
        # with the gradient term, one-directional stripes admit no real wavenumber
        assert (part["oscillatory_area_fraction"] <= threshold).all()
    # definite stripes: elliptic by type wherever the criterion fires or not
    assert (df["verdict"] == "elliptic").all() and (df["basis"] == "type").all()


def test_stripe_sweep_prediction_changes_at_the_criterion_period(tmp_path):
    df = run_sweep(stripe_sweep(with_probe=False), out=tmp_path, workers=1, summary=False)
    assert len(df) == 39 and (df["status"] == "ok").all()
    check_stripe_table(df)


@pytest.mark.slow
def test_stripe_sweep_with_measured_behaviour(tmp_path):
    """The whole sweep file: the prediction next to the point-load response on the same
    cases (one peak throughout, elastic-like but for the odd ray)."""
    df = run_sweep(stripe_sweep(with_probe=True), out=tmp_path)
    assert (df["status"] == "ok").all()
    check_stripe_table(df)
    assert df["response"].notna().all() and df["width_exponent"].notna().all()
    fires = df["oscillatory_area_fraction_without_gradient"] > 0.05
    hyperbolic = df["response"] == "hyperbolic"
    assert fires.sum() == 20 and (df["response_peaks"] == 1).all()
    # a ray-like response only where the paper's criterion fires, and in few of those
    # cases: the behaviour mostly does not follow the prediction
    assert not (hyperbolic & ~fires).any() and hyperbolic.sum() < fires.sum() / 4
    print(df[["amplitude", "period", "oscillatory_area_fraction_without_gradient",
              "oscillatory_area_fraction", "verdict", "response",
              "response_peaks", "width_exponent"]].to_string())


def test_skill_columns_and_spread_over_seeds(tmp_path):
    """The baseline skills of each case's comparison with their intervals, and spread.csv's
    mean, standard deviation and standard error over the seeds, recomputed from the cases'
    own report files."""
    import pandas as pd

    sweep = {"sweep": {"fabric.M": [60.0, 120.0], "packing.seed": [1, 2],
                       "spread": "packing.seed"},
             "packing": {"source": "synthetic", "size": [20.0, 20.0], "seed": 1},
             "fabric": {"estimator": "loop", "M": 60.0},
             "domain": {"shape": "packing", "region": "box", "shrink": 1.0},
             "loading": {"kind": "uniform", "stress": {"xx": 0.0, "yy": 1.0, "xy": 0.0}},
             "solver": {"backend": "fd", "h": 1.0},
             "verdict": {"grid_points": 20},
             "discrete": {"compare": True},
             "output": {"formats": ["json"]}}
    df = run_sweep(sweep, out=tmp_path, workers=2)
    assert (df["status"] == "ok").all()
    bases = ("uniform", "isotropic", "mean_fabric")
    for row in df.itertuples():
        rep = json.loads((tmp_path / "cases" / row.case / "report.json").read_text())
        theory = rep["comparison"]["sigma_l2_rel"]
        for b in bases:
            err = rep["comparison"]["baselines"][b]["sigma_l2_rel"]
            assert getattr(row, f"skill_vs_{b}") == pytest.approx(1 - theory / err, rel=1e-9)
            assert getattr(row, f"{b}_sigma_l2_rel") == pytest.approx(err, rel=1e-12)
            # the skill's interval, from the report's own block-bootstrap replicates
            lo, hi = rep["comparison"]["baselines"][b]["skill"]["ci95"]["sigma_l2_rel"]
            assert (getattr(row, f"skill_vs_{b}_lo"), getattr(row, f"skill_vs_{b}_hi")) == \
                pytest.approx((lo, hi), rel=1e-12)
        assert row.sqrtM_over_L == pytest.approx(rep["validity"]["sqrtM_over_L"], rel=1e-12)
    spread = pd.read_csv(tmp_path / "spread.csv")
    assert list(spread["fabric.M"]) == [60.0, 120.0] and list(spread["ok"]) == [2, 2]
    assert "packing.seed" not in spread
    for M, part in df.groupby("fabric.M"):
        row = spread[spread["fabric.M"] == M].iloc[0]
        for col in ("skill_vs_isotropic", "grains_sigma_l2_rel", "xi_f_over_bound"):
            values = part[col].to_numpy()
            assert row[f"{col}_mean"] == pytest.approx(values.mean(), rel=1e-9)
            assert row[f"{col}_std"] == pytest.approx(values.std(ddof=1), rel=1e-9)
            assert row[f"{col}_sem"] == pytest.approx(values.std(ddof=1) / np.sqrt(2),
                                                      rel=1e-9)
    page = (tmp_path / "index.html").read_text()
    assert "Mean and standard deviation over packing.seed" in page
    with pytest.raises(CaseError, match=r"spread = 'seed' is not an axis"):
        load_sweep({**sweep, "sweep": {**sweep["sweep"], "spread": "seed"}})


@pytest.mark.requires("threadpoolctl")
def test_pool_workers_use_one_blas_thread():
    """The pool's initialiser limits every BLAS library to one thread (in a new process, so
    the test run's own limits stay as they are)."""
    code = ("import numpy; from workbench.study.pool import one_blas_thread; "
            "from threadpoolctl import threadpool_info; one_blas_thread(); "
            "info = [i for i in threadpool_info() if i['user_api'] == 'blas']; "
            "assert info and all(i['num_threads'] == 1 for i in info), info")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_rerun_after_a_code_change_runs_again(tmp_path, monkeypatch):
    """A stored case result of older code is never reused: its record's hash covers the
    source of the core and of the built-in plugins, by content."""
    from workbench.services import cache as cache_mod

    sweep = mms_sweep([0.1], [0.1, 0.2])
    cache_mod.code_fingerprint.cache_clear()
    assert not run_sweep(sweep, out=tmp_path, workers=1, summary=False)["reused"].any()
    real = cache_mod._source_digest
    monkeypatch.setattr(cache_mod, "_source_digest",   # one core module's bytes edited
                        lambda p: real(p) + ("-edited" if p.name == "uncertainty.py" else ""))
    cache_mod.code_fingerprint.cache_clear()
    assert not run_sweep(sweep, out=tmp_path, workers=1, summary=False)["reused"].any()
    assert run_sweep(sweep, out=tmp_path, workers=1, summary=False)["reused"].all()
    cache_mod.code_fingerprint.cache_clear()
