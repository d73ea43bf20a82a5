"""Tractions on domains with holes: fixing the affine freedom of ψ on each hole.

Integrating a hole's tractions gives ψ and ∇ψ on it only up to an affine function a + b·r
(docs/theory.md §5), three constants per hole that the loads do not fix, and docs/theory.md does not
say what fixes them. The choice made here: w = F:∇∇ψ is harmonic (Δw = 0, eq. eqn!), and a
hole, a void that carries no stress, must hide no source and no dipole of w, so that w's
harmonic continuation into the hole is regular:

    ∮_hole (ℓ ∂w/∂n - w ∂ℓ/∂n) ds = 0        for ℓ = 1, x, y.

For an isotropic fabric this is isotropic elasticity: with balanced loads on every boundary
(as here they must be), Michell's conditions for single-valued displacements exclude the
r² ln r and r ln r (cos θ, sin θ) terms of ψ, which are the monopole and the dipole of
w ∝ Δψ, and the stress does not depend on the elastic constants (tested: Lamé's thick
cylinder). By Green's identity, with
V = χ ℓ (χ = 1 at the hole, a smooth step to 0 before any other boundary),
the condition reads ∫_Ω (w ΔV - f V) dA = 0, an integral over the band around the hole where
χ varies, evaluated with the solution's stress at the points of a polar quadrature. The
solve is by superposition: the problem as loaded, plus one solve per hole constant with
ψ = ℓ on that hole and no other load; the combination that satisfies the conditions is the
answer. Holes must be circles (the annulus).
"""

from __future__ import annotations

import numpy as np

from workbench.continuum.boundary_data import BoundaryData
from workbench.continuum.problem import Problem
from workbench.continuum.solution import QuadratureSample, SampleMesh, Solution
from workbench.errors import LoadingError
from workbench.geometry.domain import Arc, Domain

AFFINE = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))  # ℓ = 1, x, y


class AffineOnLoop(BoundaryData):
    """ψ = c0 + c1 x + c2 y on one boundary loop, ψ = 0 and ∇ψ = 0 on the others."""

    def __init__(self, domain: Domain, loop: int, coeffs):
        self.domain = domain
        self.loop = loop
        self.c = np.asarray(coeffs, dtype=float)
        self.loop_of_piece = domain.loop_index

    def evaluate(self, points):
        points = np.asarray(points, dtype=float)
        k_of, _, _ = self.domain.locate(points)
        on = self.loop_of_piece[k_of] == self.loop
        psi = np.where(on, self.c[0] + points @ self.c[1:], 0.0)
        grad = np.where(on[:, None], self.c[1:][None, :], 0.0)
        return psi, grad


class HoleTests:
    """V = χ(ρ) ℓ around a circular hole and ΔV, with χ a smooth step (1 at the hole, 0 from
    ρ = R + δ on); δ is half the gap between the hole and the nearest other boundary."""

    def __init__(self, domain: Domain, loop: int):
        pieces = domain.loops[loop]
        if len(pieces) != 1 or not isinstance(pieces[0], Arc):
            raise LoadingError("tractions on a domain with holes need circular holes (each "
                               "hole one circle, as in the annulus); this hole has parts "
                               f"{', '.join(dict.fromkeys(p.part for p in pieces))}")
        arc = pieces[0]
        self.centre = np.asarray(arc.center, dtype=float)
        self.R = float(arc.radius)
        others = np.concatenate([domain.outline(k) for k in range(len(domain.loops))
                                 if k != loop])
        gap = float(np.hypot(*(others - self.centre).T).min()) - self.R
        if gap <= 0:
            raise LoadingError("a hole touches another boundary")
        self.delta = 0.5 * gap

    def band(self, n_rho: int = 40, n_theta: int = 256) -> tuple[np.ndarray, np.ndarray]:
        """Quadrature of the band R ≤ ρ ≤ R + δ where V varies (Gauss–Legendre in ρ, the
        periodic trapezoid rule in θ): accurate to round-off for the smooth integrand, so the
        conditions are as exact as the solution's w."""
        xi, wx = np.polynomial.legendre.leggauss(n_rho)
        rho = self.R + 0.5 * self.delta * (xi + 1)
        wr = 0.5 * self.delta * wx * rho
        th = np.arange(n_theta) * (2 * np.pi / n_theta)
        R, T = np.meshgrid(rho, th, indexing="ij")
        pts = np.column_stack([self.centre[0] + (R * np.cos(T)).ravel(),
                               self.centre[1] + (R * np.sin(T)).ravel()])
        return pts, np.repeat(wr, n_theta) * (2 * np.pi / n_theta)

    def __call__(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """V (3, N) and ΔV (3, N) for ℓ = 1, x, y at points (N, 2)."""
        d = points - self.centre
        rho = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-300)
        chi, dchi, d2chi = smooth_step((rho - self.R) / self.delta)
        dchi, d2chi = dchi / self.delta, d2chi / self.delta**2   # d/dρ = (1/δ) d/ds
        lap_chi = d2chi + dchi / rho
        grad_chi = (dchi / rho)[:, None] * d
        x, y = points[:, 0], points[:, 1]
        V = np.stack([chi, chi * x, chi * y])
        lapV = np.stack([lap_chi, x * lap_chi + 2 * grad_chi[:, 0],
                         y * lap_chi + 2 * grad_chi[:, 1]])
        return V, lapV


def smooth_step(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """χ(s) = 1 for s ≤ 0, 0 for s ≥ 1, and 1/(1 + exp(1/(1-s) - 1/s)) between: infinitely
    smooth, so ∫ w ΔV is integrated by the backend's quadrature to its full order. Returns
    χ, χ' and χ''."""
    s = np.asarray(s, dtype=float)
    inside = (s > 0) & (s < 1)
    t = np.where(inside, s, 0.5)
    g = np.clip(1 / (1 - t) - 1 / t, -700, 700)
    dg = 1 / (1 - t) ** 2 + 1 / t**2
    d2g = 2 / (1 - t) ** 3 - 2 / t**3
    chi = 1 / (1 + np.exp(g))
    c1 = chi * (1 - chi)
    dchi = -c1 * dg
    d2chi = -(dchi * (1 - 2 * chi) * dg + c1 * d2g)
    chi = np.where(inside, chi, (s <= 0).astype(float))
    return chi, np.where(inside, dchi, 0.0), np.where(inside, d2chi, 0.0)


class HoleConditions:
    """The three conditions of every hole, ∫_Ω (w ΔV - f V) dA = 0, on the band quadrature
    of each hole; the fabric, V and ΔV there are evaluated once for all the solves."""

    def __init__(self, domain: Domain, holes: list[int], fabric, source):
        self.bands = []
        for h in holes:
            t = HoleTests(domain, h)
            pts, wts = t.band()
            V, lapV = t(pts)
            f = source(pts[:, 0], pts[:, 1]) if source is not None else np.zeros(len(pts))
            self.bands.append((pts, wts, fabric.evaluate(pts).F, V, lapV, f))

    def residuals(self, solution: Solution, with_rhs: bool = True) -> np.ndarray:
        """The 3 values per hole for a solution (without the source term: for the unit
        solves, which have none)."""
        rows = []
        for pts, wts, F, V, lapV, f in self.bands:
            s = solution.stress(pts)
            # w = F:∇∇ψ with ψ_xx = σ_yy, ψ_yy = σ_xx, ψ_xy = -σ_xy (docs/theory.md §1)
            w = F[:, 0, 0] * s[:, 1] + F[:, 1, 1] * s[:, 0] - 2 * F[:, 0, 1] * s[:, 2]
            rows.append((lapV * w - (V * f if with_rhs else 0.0)) @ wts)
        return np.concatenate(rows)


class CombinedSolution(Solution):
    """base + Σ_k c_k unit_k: the same mesh, so values combine point by point."""

    def __init__(self, base: Solution, units: list[Solution], coef: np.ndarray, info: dict):
        super().__init__(base.backend, base.dofs,
                         max([base.residual, *[u.residual for u in units]]),
                         {**base.info, **info})
        self.parts = [base, *units]
        self.weights = np.concatenate([[1.0], coef])

    def _sum(self, values):
        return sum(c * v for c, v in zip(self.weights, values, strict=True))

    def psi(self, points):
        return self._sum([p.psi(points) for p in self.parts])

    def stress(self, points):
        return self._sum([p.stress(points) for p in self.parts])

    def quadrature(self):
        qs = [p.quadrature() for p in self.parts]
        return QuadratureSample(qs[0].points, qs[0].weights, self._sum([q.psi for q in qs]),
                                self._sum([q.stress for q in qs]))

    def sample_mesh(self):
        ms = [p.sample_mesh() for p in self.parts]
        return SampleMesh(ms[0].points, ms[0].cells, self._sum([m.psi for m in ms]),
                          self._sum([m.stress for m in ms]), order=ms[0].order)


def solve_with_holes(backend, problem: Problem, params) -> Solution:
    """Solve; on a domain with holes loaded by tractions, fix each hole's affine constants
    by the no-source, no-dipole conditions (module docstring)."""
    holes = list(problem.boundary.holes)
    if not holes:
        return backend.solve(problem, params)
    conditions = HoleConditions(problem.domain, holes, problem.fabric, problem.rhs)
    base = backend.solve(problem, params)
    units = [backend.solve(Problem(problem.domain, problem.fabric,
                                   AffineOnLoop(problem.domain, h, c)), params)
             for h in holes for c in AFFINE]
    r0 = conditions.residuals(base)
    U = np.column_stack([conditions.residuals(u, with_rhs=False) for u in units])
    try:
        coef = np.linalg.solve(U, -r0)
    except np.linalg.LinAlgError:
        raise LoadingError("the hole conditions are singular on this mesh (refine it)") from None
    info = {"hole_constants": [coef[3 * k:3 * k + 3].tolist() for k in range(len(holes))],
            "hole_solves": len(units) + 1}
    return CombinedSolution(base, units, coef, info)
