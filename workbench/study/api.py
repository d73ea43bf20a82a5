"""`run_sweep`: a sweep from a file or a dict, run and summarised; what `stressgeo sweep`
calls."""

from __future__ import annotations

import os
from pathlib import Path

from workbench.study.execute import execute, progress_bar
from workbench.study.folder import check_sweep_dir, record_summary
from workbench.study.summary import write_index, write_plots
from workbench.study.sweep import (
    Sweep,
    bounded_workers,
    case_record_path,
    load_sweep,
    stored_record,
)
from workbench.study.table import results_frame, spread_frame, write_table


def run_sweep(sweep: Sweep | str | Path | dict, *, out: str | Path | None = None,
              scheduler: str | None = None, workers: int | None = None,
              retries: int | None = None, force: bool = False,
              progress: bool | None = None, summary: bool = True):
    """Run every case of a sweep and return the results table (a pandas DataFrame).

    Cases whose stored result matches their inputs are not run again (``force`` re-runs
    all). ``scheduler``: a Dask scheduler address (else the sweep's ``scheduler`` key, else
    a local process pool of ``workers`` processes, default one per core; 1 runs serially in
    this process). ``progress``: a progress bar (default: when stderr is a terminal).
    Writes results.csv (and .parquet), plots/ and index.html in the sweep's folder, and
    with a ``spread`` axis spread.csv (mean and s.d. over it; also ``df.attrs["spread"]``).
    """
    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep, out=out, workers=workers)
    check_sweep_dir(sweep)   # never overwrite a results.csv or index.html it did not write
    scheduler = scheduler or sweep.scheduler
    bounded_workers(workers, sweep.file, "workers", sweep.oversubscribe)
    workers = workers or sweep.workers or os.cpu_count() or 1
    workers = min(workers, max(len(sweep.cases), 1))   # never more processes than cases
    retries = sweep.retries if retries is None else retries

    records: dict[str, dict] = {}
    todo = []
    for job in sweep.cases:
        if force:
            case_record_path(job).unlink(missing_ok=True)
        elif (rec := stored_record(job)) is not None:
            records[job.id] = {**rec, "reused": True}
            continue
        todo.append(job)
    bar = progress_bar(len(sweep.cases), len(records), progress)

    def done(recs: list[dict]) -> None:
        for rec in recs:
            records[rec["id"]] = rec
        bar.update(len(recs))

    try:
        execute(todo, scheduler=scheduler, workers=workers, retries=retries, done=done,
                label=sweep.name)
    finally:
        bar.close()
    df = results_frame(sweep, records)
    df.attrs["sweep_dir"] = str(sweep.out_dir)
    if sweep.spread is not None:
        df.attrs["spread"] = spread_frame(sweep, df)
    if summary:
        write_summary(sweep, df)
    return df


def write_summary(sweep: Sweep, df) -> Path:
    """The table files, the plots and index.html; returns the index's path. The sweep
    folder's manifest lists them first, so a later sweep knows them as its own."""
    record_summary(sweep)
    tables = write_table(df, sweep.out_dir)
    spread = spread_frame(sweep, df)
    if spread is not None:
        tables += write_table(spread, sweep.out_dir, "spread")
    note = None
    try:
        plots = write_plots(sweep, df, sweep.out_dir)
    except ImportError:
        plots, note = [], "No plots: matplotlib is not installed (pip install " \
                          "'stressgeo[images]')."
    return write_index(sweep, df, sweep.out_dir, plots, tables, note, spread)
