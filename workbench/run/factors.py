"""Sparse LU factorisations reused by content, within a process.

A backend calls :func:`splu` instead of scipy's. Inside a cached run
(:func:`workbench.run.cache.reuse`) a matrix equal, entry for entry and with the same
options, to one factorised before in this process gets the same factors back: a case that
changes only its loads, the superposed solves of a domain with holes and the behaviour tests
then solve by substitution instead of factorising again, and the solution is the same to the
last bit. Outside a cached run (``--no-cache``, a benchmark, a backend called directly) every
call factorises.

Not stored on disk, by measurement (benchmarks/bench_speed.py prints it): written out as L,
U and the two permutations, the factors of the aniso-mms fd system take 11 MB at 5459
unknowns, 76 MB at 20 909 and 183 MB at 42 194; reading them back and solving by sparse
triangular substitution is 2-4× faster than factorising again, but writing them costs
every first run 30-45 % of a factorisation more (the cache's SHA-256 over the payload, on
writing and reading, comes on top), and entries that size would push the other stages out of
the cache's 4 GB. A second run that changed only its loads saves the factorisation only
within a process (a sweep worker, the behaviour tests, the solves of a domain with holes).
"""

from __future__ import annotations

import hashlib
import os
import threading
from collections import OrderedDict
from typing import Any

import numpy as np

from workbench.run.cache import reusing

#: factorisations kept at most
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


def _budget_bytes() -> int:
    return int(float(os.environ.get("STRESSGEO_FACTOR_CACHE_MB", 1024)) * 2**20)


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
    size, budget = _size(lu), _budget_bytes()
    if size <= budget:
        with _lock:
            _store[key] = (lu, size)
            while len(_store) > MAX_ENTRIES or sum(s for _, s in _store.values()) > budget:
                _store.popitem(last=False)
    return lu


def clear() -> None:
    """Forget every stored factorisation."""
    with _lock:
        _store.clear()
