"""Process pools for sweeps: the start method, and one BLAS thread per worker."""

from __future__ import annotations


def pool_context():
    """fork when this process has no other thread (workers start at once and inherit the
    loaded plugins); otherwise forking could copy a lock another thread holds, so workers
    fork from a forkserver that has loaded the runner and the plugins instead."""
    import multiprocessing as mp
    import threading

    if threading.active_count() == 1:
        return mp.get_context("fork")
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(["workbench.study.execute", "workbench.study.warm"])
    return ctx


def one_blas_thread() -> None:
    """Initialiser of pool workers: one BLAS thread each. With a worker per core, more
    threads per worker only contend for the cores (numpy is already loaded when a worker is
    forked, so environment variables come too late; threadpoolctl sets the limit at run
    time, and without it workers keep the default)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return
    threadpool_limits(1)
