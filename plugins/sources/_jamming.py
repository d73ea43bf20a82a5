"""Jammed soft-disk configurations whose every bit is the same on every machine.

The harmonic overlap energy E = ½ Σ (r_i + r_j - d_ij)²₊ (walls alike, at 0 and L) is
minimised from random positions by FIRE (Bitzek et al., PRL 97, 170201 (2006), with the
semi-implicit Euler step and back-step of Guénolé et al., Comput. Mater. Sci. 175, 109584
(2020)), the standard minimiser of jamming studies. The minimisation is chaotic: a
difference in the last bit of one step grows into another jammed state. A quasi-Newton
minimiser calls BLAS, whose kernels (chosen at run time for the CPU) sum in different
orders, so the same seed gave different packings on different CPUs. FIRE here uses only
IEEE-exact element-wise operations, ``sqrt`` and numpy's pairwise sums over arrays in a fixed
order (the neighbour pairs are sorted), so a seed gives the same configuration bit for bit
on any CPU and numpy build.
"""

from __future__ import annotations

import numpy as np

from workbench.geometry.periodic import NeighbourSearch

#: FIRE's constants (Guénolé et al. 2020, Table 1), the time step in units of the contact
#: period for unit stiffness and mass
DT, DT_MAX, DT_MIN = 0.05, 0.5, 1e-3
N_DELAY, F_INC, F_DEC, ALPHA0, F_ALPHA = 5, 1.1, 0.5, 0.25, 0.99
#: converged when the largest net force on a grain is below this (a typical contact force at
#: the default density is 1e-2)
FORCE_TOL = 1e-10
MAX_STEPS = 200_000
#: Verlet skin of the neighbour list, as a fraction of the largest radius
SKIN = 0.4


def norms(v: np.ndarray) -> np.ndarray:
    """Lengths of 2-vectors (rows), by IEEE-exact operations and sqrt (``hypot`` is libm's and
    differs between C libraries)."""
    return np.sqrt(v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1])


def pairs_within(x: np.ndarray, cutoff: float) -> np.ndarray:
    """Index pairs (i < j) closer than ``cutoff``, sorted (a fixed order for the sums)."""
    p = NeighbourSearch(x).pairs(cutoff)
    if len(p) == 0:
        return p.reshape(0, 2)
    p.sort(axis=1)
    return p[np.lexsort((p[:, 1], p[:, 0]))]


def overlaps(x: np.ndarray, r: np.ndarray, pairs: np.ndarray):
    """Branch vectors, distances and overlaps r_i + r_j - d_ij of the given pairs."""
    dv = x[pairs[:, 1]] - x[pairs[:, 0]]
    dist = norms(dv)
    return dv, dist, r[pairs[:, 0]] + r[pairs[:, 1]] - dist


def _forces(x, r, L, pairs):
    """Minus the gradient of the overlap energy (grain pairs and the four walls)."""
    n = len(x)
    dv, dist, ov = overlaps(x, r, pairs)
    ov = np.maximum(ov, 0.0)
    u = dv / np.maximum(dist, 1e-12)[:, None] * ov[:, None]
    f = np.empty_like(x)
    for d in range(2):
        f[:, d] = np.bincount(pairs[:, 1], u[:, d], n) - np.bincount(pairs[:, 0], u[:, d], n)
    f += np.maximum(r[:, None] - x, 0.0) - np.maximum(r[:, None] - (L - x), 0.0)
    return f


def jam(L: np.ndarray, r: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Positions of a jammed configuration of disks of radii ``r`` in the box [0, L]: FIRE
    from uniform random positions until the largest net force is below ``FORCE_TOL``."""
    x = rng.random((len(r), 2)) * L
    rmax = float(r.max())
    skin = SKIN * rmax
    pairs, x_list = pairs_within(x, 2 * rmax + skin), x.copy()
    v = np.zeros_like(x)
    f = _forces(x, r, L, pairs)
    dt, alpha, positive = DT, ALPHA0, 0
    for step in range(MAX_STEPS):
        if float(np.max(np.abs(f))) < FORCE_TOL:
            break
        power = float((f * v).sum())
        if power > 0:
            positive += 1
            if positive > N_DELAY:
                dt, alpha = min(dt * F_INC, DT_MAX), alpha * F_ALPHA
        else:
            positive = 0
            if step >= N_DELAY:
                dt = max(dt * F_DEC, DT_MIN)
                alpha = ALPHA0
            x = x - 0.5 * dt * v
            v = np.zeros_like(x)
        v = v + dt * f
        fnorm = float(np.sqrt((f * f).sum()))
        if fnorm > 0:
            v = (1 - alpha) * v + (alpha * float(np.sqrt((v * v).sum())) / fnorm) * f
        x = x + dt * v
        moved = norms(x - x_list)
        if float(moved.max()) > 0.5 * skin:
            pairs, x_list = pairs_within(x, 2 * rmax + skin), x.copy()
        f = _forces(x, r, L, pairs)
    return x
