"""How big a run will be, estimated before anything is allocated, and the limits it must fit.

A solve's unknowns come from the backend when it can say (the SizedBackend capability),
otherwise from the mesh size: about 2.3 p² A / h² for the two fields (ψ, w) of order p on
triangles of size h over an area A. Memory is estimated per unknown of a sparse direct solve
(fill-in included, measured on fd and mfem), and a synthetic packing's memory per grain;
both are compared with the memory the machine has available now. Meshing, whose work the
unknowns do not bound (a ``.geo`` script sets its own sizes), has a wall-clock limit: the run
sets it with :func:`mesh_time_limit`, and a mesher runs its work through
:func:`within_mesh_time_limit`, in a child process that is stopped at the limit (a library's
C++ loop cannot be interrupted from Python).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import TypeVar

from workbench.errors import CaseError, ComputationError, SizeError
from workbench.plugin.capabilities import SizedBackend, SizedSource

#: bytes per unknown of a sparse direct solve, and per grain of a packing with its network.
#: Measured peak memory above the process baseline: fd 5.3 kB per unknown (41209 unknowns,
#: 218 MB), mfem order 2 13.8 kB per unknown (52436 unknowns, 725 MB); rounded up.
BYTES_PER_UNKNOWN = 16_000
BYTES_PER_GRAIN = 4_000
#: grains a synthetic packing may have
MAX_GRAINS = 5_000_000


def available_memory() -> int:
    """Bytes of memory available now (MemAvailable), or the physical memory."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not a POSIX system
        return 1 << 40


def _gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB"


def estimate_triangles(domain, h: float) -> float:
    """Triangles of a mesh of size h over the domain: about 2.3 A / h², A its area without
    the holes (gmsh's frontal meshing, measured)."""
    from workbench.geometry.domain import polygon_area

    area = abs(polygon_area(domain.outline(0)))
    for k in range(1, len(domain.loops)):
        area -= abs(polygon_area(domain.outline(k)))
    return 2.3 * area / h**2


def estimate_unknowns(backend, domain, params) -> int:
    """Unknowns of the solve of this backend on this domain, before meshing."""
    if isinstance(backend, SizedBackend):
        return int(backend.estimate_unknowns(domain, params))
    h = float(getattr(params, "h", 0.0) or 0.0)
    if not h > 0:
        return 0
    order = int(getattr(params, "order", 2) or 2)
    return int(min(order**2 * estimate_triangles(domain, h), 1e18))


def check_solve_size(unknowns: int, limit: int, file: str, what: str = "the solve",
                     advice: str = "use a coarser h (or raise max_unknowns)") -> None:
    """Refuse a solve (``what``) beyond max_unknowns or the available memory, with the
    numbers."""
    if unknowns > limit:
        raise SizeError(f"{file}: [solver] {what} would have about {unknowns:.3g} unknowns, "
                        f"more than max_unknowns = {limit:.3g}; {advice}")
    need, have = unknowns * BYTES_PER_UNKNOWN, available_memory()
    if need > have:
        raise SizeError(f"{file}: [solver] {what} would need about {_gib(need)} of memory "
                        f"({unknowns:.3g} unknowns), more than the {_gib(have)} available; "
                        "use a coarser h")


def check_packing_size(source, params, file: str) -> None:
    """Refuse a synthetic packing beyond MAX_GRAINS or the available memory."""
    if not isinstance(source, SizedSource):
        return
    grains = int(source.estimate_grains(params))
    if grains > MAX_GRAINS:
        raise SizeError(f"{file}: [packing] size asks for about {grains:.3g} grains, more than "
                        f"the {MAX_GRAINS:.3g} a packing may have")
    need, have = grains * BYTES_PER_GRAIN, available_memory()
    if need > have:
        raise SizeError(f"{file}: [packing] size: about {grains:.3g} grains would need about "
                        f"{_gib(need)} of memory, more than the {_gib(have)} available")


#: (max_unknowns, case file) of the solve in progress
_SOLVE_LIMIT: ContextVar[tuple[int, str] | None] = ContextVar("solve_size_limit", default=None)


@contextmanager
def solve_size_limit(max_unknowns: int, file: str) -> Iterator[None]:
    """Solves a backend makes on its own inside this block (target_error's steps) stay
    within ``max_unknowns`` ([solver] max_unknowns of the case ``file``)."""
    token = _SOLVE_LIMIT.set((int(max_unknowns), file))
    try:
        yield
    finally:
        _SOLVE_LIMIT.reset(token)


def check_step_size(unknowns: int, what: str) -> None:
    """Refuse a backend's next solve (``what``: which one) beyond the run's max_unknowns or
    the available memory, before it is made; nothing when no run set a limit."""
    limit = _SOLVE_LIMIT.get()
    if limit is None:
        return
    most, file = limit
    check_solve_size(unknowns, most, file, what, "ask for less (a larger target_error, a "
                     "coarser h) or raise max_unknowns")


#: (seconds, case file) of the meshing time limit of the run in progress
_MESH_LIMIT: ContextVar[tuple[float, str] | None] = ContextVar("mesh_time_limit", default=None)
T = TypeVar("T")


@contextmanager
def mesh_time_limit(seconds: float, file: str) -> Iterator[None]:
    """Meshing inside this block stops after ``seconds`` ([solver] mesh_time_limit of the
    case ``file``)."""
    token = _MESH_LIMIT.set((float(seconds), file))
    try:
        yield
    finally:
        _MESH_LIMIT.reset(token)


def within_mesh_time_limit(work: Callable[[], T], here: Callable[[], T] | None = None, *,
                           what: str = "meshing the domain",
                           hint: str = "use a coarser h (or fewer refine points)") -> T:
    """work() (it must return something picklable), in a forked child process stopped at the
    run's meshing time limit with a CaseError naming the case file and the key; ``here()``
    (default work()) in this process when no limit is set or the platform cannot fork. The
    child is a plain fork (not a multiprocessing Process), so that daemonic workers, which
    multiprocessing forbids children, can mesh within the limit too."""
    limit = _MESH_LIMIT.get()
    if limit is None or not hasattr(os, "fork"):
        return (here or work)()
    import pickle
    import select
    import signal
    import time

    seconds, file = limit
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:   # the child: do the work, send the pickled outcome, leave at once
        os.close(read)
        try:
            data = pickle.dumps((True, work()))
        except BaseException as exc:   # handed to the parent, which raises it
            try:
                data = pickle.dumps((False, exc))
            except Exception:   # an exception that does not pickle: its message
                data = pickle.dumps((False, RuntimeError(f"{type(exc).__name__}: {exc}")))
        with os.fdopen(write, "wb") as fh:
            fh.write(data)
        os._exit(0)
    os.close(write)
    chunks, deadline, status = [], time.monotonic() + seconds, None
    try:
        while True:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([read], [], [], left)[0]:
                raise CaseError(f"{what} took longer than {seconds:g} s and was stopped; "
                                f"{hint}, or raise mesh_time_limit", file=file,
                                key="solver.mesh_time_limit")
            chunk = os.read(read, 1 << 20)
            if not chunk:
                break
            chunks.append(chunk)
    finally:
        os.close(read)
        try:
            os.kill(pid, signal.SIGKILL)   # gone already when it answered
        except ProcessLookupError:  # pragma: no cover - reaped by someone else
            pass
        status = os.waitpid(pid, 0)[1]
    if not chunks:   # the child died without an answer (a crash inside the library)
        raise ComputationError(f"{file}: meshing the domain failed: the mesher's process "
                               f"ended with status {status}")
    ok, value = pickle.loads(b"".join(chunks))
    if not ok:
        raise value
    return value
