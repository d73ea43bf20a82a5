"""Sparse LU factorisations reused by content, within a process.

A backend calls :func:`splu` instead of scipy's. Inside a cached run
(:func:`workbench.services.cache.reuse`) a matrix equal, entry for entry and with the same
options, to one factorised before gets the same factors back: a case that changes only its
loads, the superposed solves of a domain with holes and the behaviour tests then solve by
substitution instead of factorising again. Outside a cached run (``--no-cache``, a
benchmark, a backend called directly) every call factorises.

The SuperLU object itself is kept (the solution is the same to the last bit). Factors are
not written to disk: they are ten times the size of the matrix, and writing and reading them
back costs about as much as factorising again.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from typing import Any

import numpy as np

from workbench.services.cache import env_number, reusing

#: factorisations kept in memory at most
MAX_ENTRIES = 4
_store: OrderedDict[str, Any] = OrderedDict()
_lock = threading.Lock()   # runs in threads (a Dask worker's) share the store


def matrix_key(A, **options) -> str:
    """A hash of a sparse matrix's format, shape, pattern and values, and the options."""
    h = hashlib.sha256(repr((A.format, A.shape, str(A.dtype), sorted(options.items())))
                       .encode())
    for arr in (A.indptr, A.indices, A.data):
        h.update(np.ascontiguousarray(arr).tobytes())
    return h.hexdigest()


def _megabytes(name: str, default: float) -> int:
    return int(env_number(name, default) * 2**20)


def _size(lu) -> int:
    return int(lu.nnz) * 12   # a double and an index per stored entry of L and U


def splu(A, **options):
    """``scipy.sparse.linalg.splu(A, **options)``, or inside a cached run the factors of an
    equal matrix factorised earlier in this process."""
    import scipy.sparse.linalg as spla

    record = reusing()
    if record is None:
        return spla.splu(A, **options)
    key = matrix_key(A, **options)
    with _lock:
        hit = _store.get(key)
        if hit is not None:
            _store.move_to_end(key)
    if hit is not None:
        record("factorisation", "memory")
        return hit[0]
    lu = spla.splu(A, **options)
    _remember(key, lu, _size(lu))
    return lu


def _remember(key: str, lu, size: int) -> None:
    budget = _megabytes("STRESSGEO_FACTOR_CACHE_MB", 1024)
    if size > budget:
        return
    with _lock:
        _store[key] = (lu, size)
        while len(_store) > MAX_ENTRIES or sum(s for _, s in _store.values()) > budget:
            _store.popitem(last=False)


def clear() -> None:
    """Forget every factorisation stored in this process."""
    with _lock:
        _store.clear()
