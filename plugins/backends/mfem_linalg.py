"""The mfem backend's linear solve: factorisation, condition estimate, residual check.

:func:`factorise` picks a dense LU (LAPACK through scipy.linalg) for systems of at most
``DENSE_MAX`` unknowns, where it is faster than a sparse factorisation, and scipy's SuperLU
with a COLAMD column ordering above (measured on the condensed systems of the bench problem,
factorisation + solve + condition estimate, one thread: 106 unknowns 0.13 ms dense against
0.40 ms SuperLU, 178: 0.34 against 0.76, 322: 1.2 against 1.1, 514: 6.6 against 2.0).
Both give a 1-norm condition estimate from their own factors: LAPACK's ``gecon`` for the
dense LU, Hager–Higham's estimator (scipy's ``onenormest``, a few solves) for SuperLU.
GMRES with an incomplete-LU preconditioner is the iterative choice.
"""

from __future__ import annotations

import time

import numpy as np

from workbench.errors import SolverError

#: largest system factorised densely (LAPACK); above it SuperLU
DENSE_MAX = 300


class Factor:
    """An LU factorisation of K with ``solve(b)``, ``condition()`` and ``nnz``."""

    def __init__(self, K, kind: str):
        self.K = K
        self.kind = kind
        self.shape = K.shape

    def solve(self, b: np.ndarray) -> np.ndarray:  # pragma: no cover - overridden
        raise NotImplementedError

    def condition(self) -> float:  # pragma: no cover - overridden
        raise NotImplementedError


class DenseFactor(Factor):
    def __init__(self, K):
        import scipy.linalg as sla

        super().__init__(K, "dense")
        A = K.toarray()
        self.norm1 = float(np.abs(A).sum(axis=0).max())
        self.lu, self.piv = sla.lu_factor(A, check_finite=False, overwrite_a=True)
        if np.any(np.diag(self.lu) == 0.0) or not np.all(np.isfinite(self.lu)):
            raise RuntimeError("exactly singular")
        self.nnz = int(A.size)

    def solve(self, b: np.ndarray) -> np.ndarray:
        import scipy.linalg as sla

        return sla.lu_solve((self.lu, self.piv), b, check_finite=False)

    def condition(self) -> float:
        from scipy.linalg import lapack

        rcond, info = lapack.dgecon(self.lu, self.norm1, norm="1")
        return float(np.inf if rcond == 0.0 else 1.0 / rcond)


class SparseFactor(Factor):
    def __init__(self, K):
        from workbench.services.factors import splu

        super().__init__(K, "superlu")
        self.lu = splu(K, permc_spec="COLAMD")   # reused when only the loads changed
        self.nnz = int(self.lu.nnz)

    def solve(self, b: np.ndarray) -> np.ndarray:
        return self.lu.solve(b)

    def condition(self) -> float:
        """‖K‖₁ ‖K⁻¹‖₁ by Hager–Higham's 1-norm estimator (a few solves with the factors)."""
        import scipy.sparse.linalg as spla

        lu = self.lu
        inv = spla.LinearOperator(self.shape, matvec=lu.solve,
                                  rmatvec=lambda v: lu.solve(v, trans="T"), dtype=float)
        return float(spla.onenormest(inv, t=1) * norm1(self.K))


def norm1(K) -> float:
    """The 1-norm (largest absolute column sum) of a sparse matrix."""
    K = K.tocsc()
    if K.nnz == 0:
        return 0.0
    starts = K.indptr[:-1]
    sums = np.add.reduceat(np.abs(K.data), np.minimum(starts, K.nnz - 1))
    return float(np.where(np.diff(K.indptr) > 0, sums, 0.0).max())


def factorise(K) -> Factor:
    """LU factors of the square sparse matrix K (CSC): dense LAPACK up to DENSE_MAX unknowns,
    SuperLU (COLAMD ordering) above; a singular matrix is a SolverError."""
    try:
        return DenseFactor(K) if K.shape[0] <= DENSE_MAX else SparseFactor(K)
    except (RuntimeError, np.linalg.LinAlgError) as exc:
        raise SolverError(f"mfem: the LU factorisation failed ({exc}); the system "
                          f"({K.shape[0]} unknowns) is singular") from None


def linear_solve(K, b: np.ndarray, params) -> tuple[np.ndarray, float, dict]:
    """Direct LU (with its condition check against ``condition_limit``) or ILU-preconditioned
    GMRES; the residual is checked against ``residual_tol``."""
    import scipy.sparse.linalg as spla

    t0 = time.perf_counter()
    info: dict = {"nnz": int(K.nnz)}
    if params.linear_solver == "direct":
        lu = factorise(K)
        x = lu.solve(b)
        info["lu_nnz"] = lu.nnz
        info["factorisation"] = lu.kind
        info["condition_estimate"] = lu.condition()
    else:
        try:
            ilu = spla.spilu(K, drop_tol=1e-5, fill_factor=20, permc_spec="COLAMD")
        except RuntimeError as exc:
            raise SolverError(f"mfem: the incomplete LU preconditioner failed ({exc})") from None
        pre = spla.LinearOperator(K.shape, ilu.solve)
        its = [0]

        def count(_):
            its[0] += 1

        x, code = spla.gmres(K, b, M=pre, rtol=0.1 * params.residual_tol, atol=0.0,
                             restart=200, maxiter=20, callback=count, callback_type="pr_norm")
        info["iterations"] = its[0]
        if code < 0:
            raise SolverError(f"mfem: GMRES broke down (code {code})")
    info["solve_seconds"] = time.perf_counter() - t0
    cond = info.get("condition_estimate")
    if cond is not None and not cond <= params.condition_limit:
        msg = (f"mfem: the system's condition estimate {cond:.3g} exceeds condition_limit = "
               f"{params.condition_limit:g} ({K.shape[0]} unknowns): about "
               f"{np.log10(cond * np.finfo(float).eps) + 16:.0f} of 16 digits may be lost "
               f"(a nearly degenerate fabric, or p and h far too fine)")
        if not params.allow_ill_conditioned:
            raise SolverError(msg + "; set allow_ill_conditioned = true to accept it")
        info.setdefault("warnings", []).append(msg)
    residual = float(np.linalg.norm(K @ x - b) / max(np.linalg.norm(b), 1e-300))
    if not np.all(np.isfinite(x)) or not residual <= params.residual_tol:  # NaN fails too
        raise SolverError(f"mfem: the linear solve did not converge: relative residual "
                          f"{residual:.3g} exceeds residual_tol = {params.residual_tol:g} "
                          f"({params.linear_solver} solver, {K.shape[0]} unknowns)")
    return x, residual, info
