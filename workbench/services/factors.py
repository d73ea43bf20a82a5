"""Sparse LU factorisations reused by content: within a process, and on disk on request.

A backend calls :func:`splu` instead of scipy's. Inside a cached run
(:func:`workbench.services.cache.reuse`) a matrix equal, entry for entry and with the same
options, to one factorised before gets the same factors back: a case that changes only its
loads, the superposed solves of a domain with holes and the behaviour tests then solve by
substitution instead of factorising again. Outside a cached run (``--no-cache``, a
benchmark, a backend called directly) every call factorises.

In memory the SuperLU object itself is kept (the solution is the same to the last bit). On
disk, in the stage cache, L, U and the two permutations are written only on request: set
``STRESSGEO_FACTOR_DISK_SECONDS`` to write factorisations that took at least that many
seconds (and take at most ``STRESSGEO_FACTOR_DISK_MB``, default 512); a later process then
gets :class:`StoredFactors`, the same solution to rounding. Off by default, by measurement
(benchmarks/bench_speed.py prints it): SuperLU's factors are ten times the matrix, so on
the fd systems of aniso-mms (5459 to 81 809 unknowns) writing them costs 60-70 % of a
factorisation and reading them back and substituting 60-100 % of one, and mfem's condition
estimate, a few solves, is slower by substitution than with SuperLU's own solve.
"""

from __future__ import annotations

import hashlib
import threading
import time
from collections import OrderedDict
from typing import Any

import numpy as np

from workbench.services.cache import env_number, reusing, stage_cache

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


class StoredFactors:
    """SuperLU's ``Pr A Pc = L U`` read back from disk: the same ``solve`` and ``nnz``."""

    kind = "stored"

    def __init__(self, L, U, perm_r: np.ndarray, perm_c: np.ndarray, nnz: int):
        self.L, self.U, self.perm_r, self.perm_c = L, U, perm_r, perm_c
        self.shape = L.shape
        self.nnz = nnz              # SuperLU's count (its supernodes store some zeros)

    @classmethod
    def of(cls, lu) -> StoredFactors:
        L, U = lu.L, lu.U          # CSC; sorted indices spare every solve a canonicalisation
        L.sort_indices()
        U.sort_indices()
        return cls(L, U, lu.perm_r.copy(), lu.perm_c.copy(), int(lu.nnz))

    def solve(self, b: np.ndarray, trans: str = "N") -> np.ndarray:
        """x with A x = b (``trans="T"``: Aᵀ x = b), by substitution with L and U."""
        from scipy.sparse.linalg import spsolve_triangular as tri

        b = np.asarray(b, dtype=float)
        y = np.empty_like(b)
        if trans == "N":     # L U (Pc⁻¹ x) = Pr b
            y[self.perm_r] = b
            z = tri(self.U, tri(self.L, y, lower=True, unit_diagonal=True), lower=False)
            return z[self.perm_c]
        y[self.perm_c] = b   # Uᵀ Lᵀ (Pr x) = Pc⁻¹ b (the transposes of CSC are CSR: no copy)
        z = tri(self.L.T, tri(self.U.T, y, lower=True), lower=False, unit_diagonal=True)
        return z[self.perm_r]


def _disk_key(key: str) -> str:
    return hashlib.sha256(b"factorisation\n" + key.encode()).hexdigest()


def splu(A, **options):
    """``scipy.sparse.linalg.splu(A, **options)``, or inside a cached run the factors of an
    equal matrix factorised earlier: in this process (SuperLU's own object) or, when asked
    for, in an earlier one (:class:`StoredFactors`, from the stage cache)."""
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
    stored = stage_cache.disk.get(_disk_key(key))
    if isinstance(stored, StoredFactors) and stored.shape == A.shape:
        record("factorisation", "disk")
        _remember(key, stored, _size(stored))
        return stored
    t0 = time.perf_counter()
    lu = spla.splu(A, **options)
    seconds = time.perf_counter() - t0
    size = _size(lu)
    _remember(key, lu, size)
    slow = seconds >= env_number("STRESSGEO_FACTOR_DISK_SECONDS", float("inf"))
    if slow and size <= _megabytes("STRESSGEO_FACTOR_DISK_MB", 512):
        stage_cache.disk.put(_disk_key(key), StoredFactors.of(lu))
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
    """Forget every factorisation stored in this process (the disk entries stay)."""
    with _lock:
        _store.clear()
