"""What plugins return, checked where the run receives it: shapes, finiteness, symmetry.

A plugin is code the run did not write: a packing source, a fabric estimator or a backend may
return arrays of the wrong shape, NaN, an asymmetric fabric, or call ``sys.exit``. Each is a
failure of that plugin (exit status 1, :class:`PluginError`) whose message names the
component, never a result passed on (a NaN residual reported as a solve). Definiteness of the
fabric is the verdict's to judge (an indefinite fabric is a verdict, not a broken plugin),
except for a grain fabric, a sum of t⊗t that cannot have a negative eigenvalue: there the
type function of the verdict (equation_type.point_ratio) checks it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import numpy as np

from workbench.errors import PackingError, PluginError, StressgeoError

T = TypeVar("T")
#: |F_xy - F_yx| allowed, relative to the largest |F| of the sample
SYMMETRY_TOLERANCE = 1e-9


def calling(component: str, work: Callable[[], T]) -> T:
    """work(), with sys.exit inside it (SystemExit) made a failure of ``component``."""
    try:
        return work()
    except SystemExit as exc:
        raise PluginError(f"{component} called sys.exit({exc.code!r}); a plugin must raise "
                          "an exception instead (the run was stopped there)") from None


def _shape(value, shape: tuple, what: str, component: str, finite: bool = True) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise PluginError(f"{component} returned {what} that is not an array of numbers "
                          f"({type(value).__name__})") from None
    want = tuple(len(arr) if s is None else s for s in shape)
    if arr.shape != want:
        text = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise PluginError(f"{component} returned {what} of shape {arr.shape}, expected "
                          f"{text}")
    bad = ~np.isfinite(arr)
    if finite and bad.any():
        k = int(np.argwhere(bad)[0][0])
        raise PluginError(f"{component} returned {what} with a non-finite value "
                          f"({arr.reshape(len(arr), -1)[k][bad.reshape(len(arr), -1)[k]][0]})"
                          f" at entry {k}")
    return arr


def check_fabric_sample(sample, n: int, component: str, semidefinite: bool = False) -> None:
    """F (n, 2, 2) and symmetric, ∇·F (n, 2), ΔF (n, 2, 2). Their finiteness is the
    verdict's check (values.check_fabric, after this one): a formula's NaN is the case's."""
    from workbench.continuum.fabric import FabricSample

    if not isinstance(sample, FabricSample):
        raise PluginError(f"{component} evaluated its fabric to {type(sample).__name__}, not "
                          "a FabricSample")
    F = _shape(sample.F, (n, 2, 2), "a fabric F", component, finite=False)
    _shape(sample.div, (n, 2), "a fabric divergence", component, finite=False)
    _shape(sample.lap, (n, 2, 2), "a fabric Laplacian", component, finite=False)
    with np.errstate(invalid="ignore"):
        finite = np.abs(F[np.isfinite(F)])   # the largest finite |F|: inf is not a scale
        scale = float(finite.max()) if finite.size else 0.0
        gap = np.nan_to_num(np.abs(F[:, 0, 1] - F[:, 1, 0]))
    if scale > 0 and gap.max() > SYMMETRY_TOLERANCE * scale:
        k = int(np.argmax(gap))
        raise PluginError(f"{component} returned an asymmetric fabric: F_xy = "
                          f"{F[k, 0, 1]:.6g} but F_yx = {F[k, 1, 0]:.6g} at sample point {k} "
                          "(a fabric tensor is symmetric)")
    if semidefinite and np.isfinite(F).all():   # Σ t⊗t / N: never a negative eigenvalue
        from workbench.continuum.equation_type import point_ratio

        ratio, _ = point_ratio(F, SYMMETRY_TOLERANCE * scale)
        if ratio.min() < -SYMMETRY_TOLERANCE:
            k = int(np.argmin(ratio))
            raise PluginError(f"{component} measures a grain fabric (a sum of t⊗t, positive "
                              f"semidefinite by construction) but returned F with "
                              f"λmin/λmax = {ratio[k]:.3g} at sample point {k}")


def check_packing(packing, component: str) -> None:
    """A Packing, with no two grains at one centre (coincident grains in a file)."""
    from workbench.grains.packing import Packing

    if not isinstance(packing, Packing):
        raise PluginError(f"{component} returned {type(packing).__name__}, not a Packing")
    c = packing.centers
    if len(c) < 2:
        return
    order = np.lexsort((c[:, 1], c[:, 0]))
    s = c[order]
    scale = float(np.abs(c).max()) or 1.0
    same = np.all(np.abs(np.diff(s, axis=0)) <= 1e-12 * scale, axis=1)
    if same.any():
        k = int(np.argmax(same))
        i, j = sorted((int(order[k]), int(order[k + 1])))
        src = packing.provenance.get("file", component)
        raise PackingError(f"{src}: grains {i} and {j} have the same centre "
                           f"({c[i, 0]:.6g}, {c[i, 1]:.6g}); coincident grains cannot touch")


def check_solution(solution, component: str) -> None:
    """A finite residual, a positive number of unknowns, and finite quadrature values of the
    right shapes (ψ (N,), σ (N, 3))."""
    from workbench.continuum.solution import Solution

    if not isinstance(solution, Solution):
        raise PluginError(f"{component} returned {type(solution).__name__}, not a Solution")
    try:
        residual = float(solution.residual)
    except (TypeError, ValueError):
        raise PluginError(f"{component} returned a residual that is not a number "
                          f"({solution.residual!r})") from None
    if not np.isfinite(residual) or residual < 0:
        raise PluginError(f"{component} returned the residual {residual}; a solve's residual "
                          "is a finite number ≥ 0")
    dofs = solution.dofs
    if isinstance(dofs, bool) or not isinstance(dofs, int | np.integer) or dofs < 1:
        raise PluginError(f"{component} returned {dofs!r} unknowns; expected a positive count")
    try:
        q = solution.quadrature()
    except StressgeoError:
        raise
    except Exception as exc:
        raise PluginError(f"{component}: its solution's quadrature() failed: "
                          f"{type(exc).__name__}: {exc}") from exc
    pts = _shape(q.points, (None, 2), "quadrature points", component)
    n = len(pts)
    _shape(q.weights, (n,), "quadrature weights", component)
    _shape(q.psi, (n,), "psi at the quadrature points", component)
    _shape(q.stress, (n, 3), "a stress at the quadrature points", component)
