"""Running a sweep's cases: serially, on a local process pool, or on a Dask cluster.

The unit of work is a group of cases that share their most expensive input (the packing, or
for formula fabrics the fabric section): one worker process runs a group in order, so the
in-process stage cache loads that packing or fabric once. Every case's outcome is written
to ``records/<case>.json`` in the sweep folder as soon as it is known (with the input
hash), so a worker that dies loses only the case it was running, and a re-run skips what is
stored.

Worker loss: a local pool whose worker dies is broken as a whole (``BrokenProcessPool`` for
every group in flight); those groups are resubmitted to a new pool, up to ``retries`` times,
then their unfinished cases are recorded as lost. The pool's workers send nothing back but a
short note: the outcomes travel through the records. (A result is pickled down a pipe; a
worker killed halfway through writing a large one, such as a case report, leaves a partial
message that the pool's reader thread waits on for ever, since the pipe's other writers keep
it open, and the pool never sees the death. A note below the pipe's atomic size, 4096 bytes,
is written whole or not at all.) On a Dask cluster the scheduler itself reschedules a task
whose worker died (``distributed.scheduler.allowed-failures``, default 3) and then raises
``KilledWorker``, which is recorded per case likewise.
"""

from __future__ import annotations

import json
import math
import os
import socket
import time
import traceback
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from workbench.errors import StressgeoError
from workbench.services.cache import content_key
from workbench.services.outputs import atomic_write_text
from workbench.study.pool import one_blas_thread, pool_context
from workbench.study.sweep import CaseJob, case_record_path, stored_record

STUDY_HINT = "pip install 'stressgeo[study]'"


def _json_default(obj):
    if isinstance(obj, np.ndarray | np.generic):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


def write_record(job: CaseJob, rec: dict) -> None:
    atomic_write_text(case_record_path(job), json.dumps(rec, default=_json_default) + "\n")


def run_job(job: CaseJob) -> dict:
    """Run one case (or return its stored result) and store the outcome beside it."""
    rec = stored_record(job)
    if rec is not None:
        return rec
    from workbench.case.loader import load_case
    from workbench.run.runner import run_case

    t0 = time.perf_counter()
    report, trace = None, None
    try:
        case = load_case(job.raw, file=f"sweep case {job.id}", base_dir=job.base_dir)
        result = run_case(case)
        report = json.loads(json.dumps(result.report(), default=_json_default))
        status, error = ("ok", None) if result.ok else ("failed", str(result.error))
    except StressgeoError as exc:
        status, error = "failed", str(exc)
    except Exception as exc:  # a component's bug: record it and let the other cases run
        status, error = "failed", f"{type(exc).__name__}: {exc}"
        trace = traceback.format_exc()
    rec = {"id": job.id, "input_hash": job.input_hash, "axes": job.axes, "status": status,
           "error": error, "seconds": round(time.perf_counter() - t0, 6),
           "worker": f"{socket.gethostname()}:{os.getpid()}", "report": report}
    if trace:
        rec["traceback"] = trace
    write_record(job, rec)
    return rec


def run_group(jobs: list[CaseJob]) -> list[dict]:
    """A worker's task: the cases of one group, in order (they share a cached stage)."""
    return [run_job(job) for job in jobs]


#: the longest note a local pool worker sends back: at most 4 bytes a character, the pickled
#: result stays below the 4096 bytes a pipe writes whole
NOTE_CHARS = 800


def store_group(jobs: list[CaseJob]) -> str | None:
    """A local pool worker's task: run_group, every outcome stored in its record, and only
    a short note back (None, or why a record could not be written)."""
    try:
        for job in jobs:
            run_job(job)
    except Exception as exc:  # the record itself could not be written (disk full, ...)
        return f"{type(exc).__name__}: {exc}"[:NOTE_CHARS]
    return None


def share_key(job: CaseJob) -> str:
    """Cases with equal keys share their packing (or, without one, their fabric)."""
    section = "packing" if "packing" in job.raw else "fabric"
    return content_key(f"share {section}", job.raw.get(section) or {},
                       base_dir=Path(job.base_dir))


def plan_groups(jobs: list[CaseJob], workers: int) -> list[list[CaseJob]]:
    """Group cases by shared input, splitting big groups so every worker has work."""
    by_key: dict[str, list[CaseJob]] = {}
    for job in jobs:
        by_key.setdefault(share_key(job), []).append(job)
    size = max(1, math.ceil(len(jobs) / max(workers, 1)))
    return [g[i:i + size] for g in by_key.values() for i in range(0, len(g), size)]


def lost_record(job: CaseJob, error: str, attempts: int) -> dict:
    return {"id": job.id, "input_hash": job.input_hash, "axes": job.axes, "status": "lost",
            "error": error, "seconds": None, "worker": None, "report": None,
            "attempts": attempts}


Done = Callable[[list[dict]], None]


def run_serial(groups: list[list[CaseJob]], done: Done) -> None:
    for group in groups:
        done(run_group(group))


def run_local_pool(groups: list[list[CaseJob]], workers: int, retries: int,
                   done: Done) -> None:
    """A process pool (one worker per core by default); a broken pool is rebuilt and the
    groups it held resubmitted, without the cases they had already stored."""
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    ctx = pool_context()
    pending = dict(enumerate(groups))
    attempts = dict.fromkeys(pending, 1)

    def collect(gi: int) -> None:
        """Report the group's stored cases; the group keeps only the others."""
        recs, rest = [], []
        for job in pending[gi]:
            rec = stored_record(job)
            if rec is None:
                rest.append(job)
            else:
                recs.append({**rec, "attempts": attempts[gi]})
        if recs:
            done(recs)
        pending[gi] = rest

    def lose(gi: int, error: str) -> None:
        done([lost_record(j, error, attempts[gi]) for j in pending.pop(gi)])

    while pending:
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                                 initializer=one_blas_thread) as pool:
            futures = {}
            try:
                for gi, jobs in pending.items():
                    futures[pool.submit(store_group, jobs)] = gi
            except BrokenProcessPool:
                pass  # a worker died while we were still submitting: all resubmitted below
            for fut in as_completed(futures):
                gi = futures[fut]
                collect(gi)
                exc = fut.exception()
                if isinstance(exc, BrokenProcessPool):
                    continue  # what is not stored is resubmitted below
                note = f"{type(exc).__name__}: {exc}" if exc else fut.result()
                if pending[gi]:  # the task ended without storing them
                    lose(gi, note or "the worker returned without storing this case")
                else:
                    del pending[gi]
        for gi in list(pending):
            collect(gi)  # stored after the pool broke, before its workers were stopped
            if not pending[gi]:
                del pending[gi]
            elif attempts[gi] > retries:
                lose(gi, f"a worker process died while this case was queued or running "
                         f"({attempts[gi]} attempts)")
            else:
                attempts[gi] += 1


def run_dask(jobs: list[CaseJob], address: str, retries: int, done: Done,
             label: str = "sweep") -> None:
    """The same groups as tasks on a Dask distributed cluster (the scheduler at address),
    planned for the cluster's thread count."""
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise StressgeoError(f"--scheduler needs dask.distributed: {STUDY_HINT}") from None
    try:
        client = Client(address, timeout="10s", set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise StressgeoError(f"cannot reach the Dask scheduler at {address!r}: {exc}") from None
    token = f"{time.time_ns():x}"
    try:
        groups = plan_groups(jobs, sum(client.nthreads().values()) or 1)
        futures = {client.submit(run_group, jobs, pure=False, retries=retries,
                                 key=f"stressgeo-{label}-{gi}-{token}"): gi
                   for gi, jobs in enumerate(groups)}
        for fut in as_completed(list(futures), loop=client.loop):
            gi = futures[fut]
            try:
                recs = fut.result()
            except Exception as exc:  # KilledWorker after the scheduler's allowed failures
                recs = []
                for job in groups[gi]:
                    rec = stored_record(job)  # cases stored before the loss (shared disk)
                    recs.append(rec or lost_record(job, f"lost on the cluster: "
                                                        f"{type(exc).__name__}: {exc}",
                                                   retries + 1))
            for rec in recs:
                rec.setdefault("attempts", 1)
            done(recs)
    finally:
        client.close()


def progress_bar(total: int, initial: int, enabled: bool | None):
    """A bar over the sweep's cases on a terminal, silent otherwise (logs, pipes, CI)."""
    from workbench.run.progress import count_bar

    return count_bar(total, initial, "sweep", enabled)


def execute(jobs: Iterable[CaseJob], *, scheduler: str | None, workers: int, retries: int,
            done: Done, label: str) -> None:
    jobs = list(jobs)
    if not jobs:
        return
    if scheduler:
        run_dask(jobs, scheduler, retries, done, label)
    elif workers <= 1:
        run_serial(plan_groups(jobs, 1), done)
    else:
        run_local_pool(plan_groups(jobs, workers), workers, retries, done)
