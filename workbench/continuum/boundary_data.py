"""Boundary data (ψ, ∇ψ on ∂Ω) from the case's loads (docs/theory.md §5).

Tractions t on the counter-clockwise boundary give, by integration along arc length s,

    ∇ψ(s) = ∫_0^s (-t_y, t_x) ds'                     (d(ψ_x)/ds = -t_y, d(ψ_y)/ds = t_x)
    ψ(s)  = r(s)·∇ψ(s) - ∫_0^s (y t_x - x t_y) ds'      (since d(r·∇ψ)/ds = dψ/ds + x ψ_x' + y ψ_y')

so ψ needs single integrals only. They close around the loop exactly when the net force
∮ t ds and the net moment ∮ (x t_y - y t_x) ds vanish; otherwise the loads are rejected.
The integrals are composite Gauss–Legendre with breakpoints at every corner (and wherever a
load says it jumps), so boundary data is exact to round-off for smooth loads on each piece.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np

from workbench.continuum.equilibrium import check_equilibrium
from workbench.errors import LoadingError
from workbench.fields.expressions import ScalarField, numeric
from workbench.fields.polynomial import Polynomial
from workbench.geometry.boundary import composite_rule, traction_breakpoints
from workbench.geometry.domain import Arc, Domain, Piece

TractionFn = Callable[[np.ndarray, Piece, np.ndarray], np.ndarray]
"""(points (N, 2), piece, u (N,)) -> tractions (N, 2)."""


class BoundaryData(ABC):
    """ψ and ∇ψ on the boundary, evaluable at any boundary points."""

    #: boundary loops (holes) where ψ is known only up to an affine function, which the
    #: solve fixes (workbench.continuum.holes)
    holes: tuple[int, ...] = ()

    @abstractmethod
    def evaluate(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(ψ (N,), ∇ψ (N, 2)) at boundary points (N, 2)."""


class ExactBoundaryData(BoundaryData):
    """Boundary data read off a known ψ (kind = "exact", and uniform stress)."""

    def __init__(self, psi: ScalarField):
        self.psi = psi
        self.psi_x = psi.diff("x")
        self.psi_y = psi.diff("y")

    def evaluate(self, points):
        x, y = points[:, 0], points[:, 1]
        return self.psi(x, y), np.stack([self.psi_x(x, y), self.psi_y(x, y)], axis=1)


class ExpressionTraction:
    """Traction (tx, ty) from expressions in x, y, and on arcs also the polar angle theta
    (numeric forms: no symbolic work). Breakpoints are where an argument of heaviside, abs,
    sign, min or max changes sign: a jump or kink the quadrature must respect."""

    SCAN = 4096  # samples per piece when looking for breakpoints

    def __init__(self, tx: str | float, ty: str | float, curved: bool = False):
        variables = ("x", "y", "theta") if curved else ("x", "y")
        exprs = [numeric(e, variables) for e in (tx, ty)]
        self._f = exprs
        self._switches = [s for e in exprs for s in e.switches]

    @staticmethod
    def _call(f, points, piece, u):
        x, y = points[:, 0], points[:, 1]
        theta = piece.angle(u) if isinstance(piece, Arc) else np.zeros_like(x)
        return f(x=x, y=y, theta=theta)

    def __call__(self, points, piece, u):
        return np.stack([self._call(f, points, piece, u) for f in self._f], axis=1)

    def breakpoints(self, piece: Piece) -> list[float]:
        """Parameters u on the piece where the load jumps or kinks (a switch argument changes
        sign), located to round-off."""
        from scipy.optimize import brentq

        cuts: list[float] = []
        u = np.linspace(0.0, 1.0, self.SCAN + 1)
        pts = piece.point(u)
        for f in self._switches:
            v = self._call(f, pts, piece, u)

            def value(t, f=f):
                t = np.array([t])
                return float(self._call(f, piece.point(t), piece, t)[0])

            for k in np.flatnonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0):
                cuts.append(brentq(value, u[k], u[k + 1], xtol=1e-15))
            cuts += list(u[v == 0])
        return sorted(cuts)


class TractionBoundaryData(BoundaryData):
    """Boundary data integrated from tractions, loop by loop.

    Each boundary loop (the outer boundary, and every hole) is integrated from its own start
    and must be in equilibrium on its own. On a hole the result is known only up to an affine
    function (``holes`` lists the loops where that freedom remains): the solve fixes it
    (workbench.continuum.holes)."""

    GAUSS = 16
    SUBDIVISIONS = 32  # per piece as long as the domain's diameter; fewer for short pieces

    def __init__(self, domain: Domain, tractions: dict[str, TractionFn],
                 breakpoints: dict[str, list[float]] | None = None, tol: float = 1e-9):
        self.domain = domain
        self.tractions = tractions
        self.pieces = domain.pieces
        self.loop_of_piece = domain.loop_index
        self.holes = tuple(range(1, len(domain.loops)))
        breakpoints = breakpoints or {}
        self._nodes, self._cum = [], []
        self.load_scale = 0.0
        size = max(domain.diameter, 1.0)
        for k, loop in enumerate(domain.loops):
            total = np.zeros(3)
            scale = 0.0
            for piece in loop:
                extra = [*breakpoints.get(piece.part, []),
                         *traction_breakpoints(tractions.get(piece.part), piece)]
                cuts = np.unique(np.clip([0.0, 1.0, *extra], 0, 1))
                n_sub = int(np.clip(np.ceil(self.SUBDIVISIONS * piece.length / domain.diameter),
                                    4, self.SUBDIVISIONS))
                nodes = np.unique(np.concatenate([np.linspace(a, b, n_sub + 1) for a, b in
                                                  zip(cuts[:-1], cuts[1:], strict=True)]))
                q, absq = self._integrate(piece, nodes[:-1], nodes[1:])
                cum = total + np.concatenate([[np.zeros(3)], np.cumsum(q, axis=0)])
                total = cum[-1]
                scale += absq
                self._nodes.append(nodes)
                self._cum.append(cum)
            net_force = np.array([total[1], -total[0]])  # ∮ t ds
            net_moment = -total[2]                        # ∮ (x t_y - y t_x) ds
            if k == 0:
                self.net_force, self.net_moment = net_force, net_moment
            self.load_scale += scale
            if np.isfinite(tol):
                where = "" if len(domain.loops) == 1 else \
                    f" on the {'outer boundary' if k == 0 else 'hole'} (parts " \
                    f"{', '.join(dict.fromkeys(p.part for p in loop))})"
                check_equilibrium(net_force, net_moment, max(scale, 1e-300), size, tol, where)
        self._gauge = [(0.0, np.zeros(2))] * len(domain.loops)
        self._gauge = [self._affine_gauge(k) for k in range(len(domain.loops))]

    def _affine_gauge(self, loop: int) -> tuple[float, np.ndarray]:
        """The affine function a + b·r closest to the loop's ψ (least squares along it). It
        carries no stress; subtracting it keeps ψ near zero, whichever corner the integration
        starts from, so pictures of ψ show its stress-bearing part."""
        u = np.linspace(0.0, 1.0, 65)[:-1] + 0.5 / 64
        pieces = self.domain.loops[loop]
        pts = np.concatenate([p.point(u) for p in pieces])
        w = np.concatenate([np.full(len(u), p.length / len(u)) for p in pieces])
        psi, _ = self.evaluate(pts)
        A = np.column_stack([np.ones(len(pts)), pts]) * np.sqrt(w)[:, None]
        coef, *_ = np.linalg.lstsq(A, psi * np.sqrt(w), rcond=None)
        return float(coef[0]), coef[1:]

    def _integrand(self, piece: Piece, u: np.ndarray) -> np.ndarray:
        pts = piece.point(u)
        t = self.tractions[piece.part](pts, piece, u) if piece.part in self.tractions \
            else np.zeros_like(pts)
        x, y = pts[:, 0], pts[:, 1]
        return piece.length * np.stack([-t[:, 1], t[:, 0], y * t[:, 0] - x * t[:, 1]], axis=1), \
            piece.length * np.hypot(t[:, 0], t[:, 1])

    def _integrate(self, piece: Piece, a: np.ndarray, b: np.ndarray):
        """Gauss integrals of the integrand over [a_i, b_i] (u-intervals), and of |t|."""
        u, w = composite_rule(a, b, self.GAUSS)
        vals, absv = self._integrand(piece, u)
        q = (vals * w[:, None]).reshape(len(a), self.GAUSS, 3).sum(axis=1)
        return q, float((absv * w).sum())

    def integrals(self, k: int, u: np.ndarray) -> np.ndarray:
        """The three running integrals from its loop's start to parameter u on piece k."""
        nodes, cum = self._nodes[k], self._cum[k]
        m = np.clip(np.searchsorted(nodes, u, side="right") - 1, 0, len(nodes) - 2)
        q, _ = self._integrate(self.pieces[k], nodes[m], u)
        return cum[m] + q

    def evaluate(self, points):
        points = np.asarray(points, dtype=float)
        k_of, u_of, dist = self.domain.locate(points)
        size = max(self.domain.diameter, 1.0)
        if np.any(dist > 1e-6 * size):
            worst = points[np.argmax(dist)]
            raise LoadingError(f"boundary data asked at ({worst[0]:.6g}, {worst[1]:.6g}), which "
                               f"is {dist.max():.3g} away from the boundary")
        psi = np.empty(len(points))
        grad = np.empty((len(points), 2))
        for k in np.unique(k_of):
            sel = k_of == k
            piece = self.pieces[k]
            I = self.integrals(k, u_of[sel])
            g = I[:, :2]
            r = piece.point(u_of[sel])
            a, b = self._gauge[self.loop_of_piece[k]]
            grad[sel] = g - b
            psi[sel] = (r * g).sum(axis=1) - I[:, 2] - a - r @ b
        return psi, grad


def uniform_stress_psi(xx: float, yy: float, xy: float) -> Polynomial:
    """ψ of a uniform stress: σ_xx = ψ_yy, σ_yy = ψ_xx, σ_xy = -ψ_xy (theory.md §1)."""
    return Polynomial({(2, 0): 0.5 * yy, (0, 2): 0.5 * xx, (1, 1): -xy})
