"""Accuracy on request for the mfem backend: ``[solver] target_error`` picks p and h.

p-refinement on a fixed mesh with the p/p+1 difference as the a-posteriori estimate: for
orders p = order, order + 1, …, 8 the relative L2 difference of σ between the order-p and
order-(p+1) solutions estimates the error of the order-p solution (for a solution converging
exponentially in p the error of p + 1 is much smaller, so the difference is the error of p up
to that smaller term). When it is at most the target, the order-(p+1) solution is returned,
with the estimate as a bound on its error (conservative: its own error is smaller still).
When p + 1 = 8 is reached without meeting the target, h is halved and p restarts (from
order, then from 5 at the latest: the low orders on a finer mesh rarely meet a target that
p = 7 missed on the coarser one).
"""

from __future__ import annotations

import time

import numpy as np

from workbench.continuum.accuracy import FROBENIUS
from workbench.errors import SolverError

MAX_ORDER = 8
MAX_HALVINGS = 4


def sigma_difference(a, b) -> float:
    """Relative L2 difference ‖σ_a - σ_b‖/‖σ_b‖ of two mfem solutions on the same mesh,
    both evaluated at the quadrature points of b's order (same elements, same reference
    points)."""
    from workbench.continuum.stress import stress_from_hessian

    from .mfem_fe import triangle_rule

    db, da = b.disc, a.disc
    R, wq = triangle_rule(2 * db.order + 4)
    num = den = 0.0
    for start in range(0, db.ne, 4096):
        e = np.arange(start, min(start + 4096, db.ne))
        g, _, _, hb = db.fields(b.psi_coef, e, R, shared=True)
        _, _, _, ha = da.fields(a.psi_coef, e, R, shared=True)
        w = np.abs(g.det) * wq
        sb = stress_from_hessian(hb) * FROBENIUS
        sa = stress_from_hessian(ha) * FROBENIUS
        num += float(np.sum(w[..., None] * (sa - sb) ** 2))
        den += float(np.sum(w[..., None] * sb ** 2))
    return float(np.sqrt(num / max(den, 1e-300)))


def solve_to_target(backend, problem, params):
    """Solve with increasing p (then smaller h) until the p/p+1 estimate meets
    ``params.target_error``; the returned solution's info holds the estimate and the path."""
    from workbench.services.sizes import check_step_size, estimate_unknowns

    target = params.target_error
    t0 = time.perf_counter()
    steps: list[dict] = []
    h = params.h

    def step(order: int, h: float):
        """One solve of the path, refused before it is made when beyond the run's limits."""
        ps = params.model_copy(update={"order": order, "h": h})
        check_step_size(estimate_unknowns(backend, problem.domain, ps),
                        f"target_error = {target:g}: the solve at p = {order}, h = {h:g}")
        return backend.solve_once(problem, ps)

    for k in range(MAX_HALVINGS + 1):
        p = min(params.order if k == 0 else max(params.order, MAX_ORDER - 3), MAX_ORDER - 1)
        prev = step(p, h)
        while p < MAX_ORDER:
            nxt = step(p + 1, h)
            est = sigma_difference(prev, nxt)
            steps.append({"order": p, "h": h, "dofs": prev.dofs, "estimate": est})
            if est <= target:
                nxt.info.update({"target_error": target, "error_estimate": est,
                                 "estimate_of_order": p, "adaptive_steps": steps,
                                 "adaptive_seconds": time.perf_counter() - t0})
                return nxt
            prev, p = nxt, p + 1
        h = h / 2
    raise SolverError(f"mfem: target_error = {target:g} not reached: the p/p+1 estimate was "
                      f"{steps[-1]['estimate']:.3g} at p = {MAX_ORDER - 1}, h = {2 * h:g} "
                      f"after {MAX_HALVINGS} halvings of h")
