"""Tractions coarse-grained from the forces a packing's boundary carries.

The load on the continuum domain is what the rest of the world exerts on the grains inside
it: the forces of the contacts that the domain boundary cuts (one grain inside, its partner
outside) and of the walls touching inside grains. Each such force is placed where its contact
lies, projected onto the nearest boundary piece, and spread along the boundary by a 1D
Gaussian of the fabric kernel's width, mirrored at the piece's ends and normalised on the
piece, so the piece carries exactly its forces and a row of equal forces stays even up to the
corners. With compression positive, t = σ·n is minus the force per length that the outside
exerts on the body (a pressure P pushes inward with -P n, and t = P n; docs/theory.md §1).

Coarse-graining moves points of application, so the sum is balanced only up to that
smoothing: the smallest correction t → t + α + β ⊥(r - r_c) that closes the net force and
moment (docs/theory.md §5) is applied and reported, and loads that need more than ``balance_tol``
of the total (a packing under gravity, say) are rejected with their net force and moment.
"""

from __future__ import annotations

import numpy as np

from workbench.continuum.boundary_data import TractionBoundaryData
from workbench.continuum.equilibrium import Balance, balancing_correction
from workbench.errors import LoadingError
from workbench.geometry.boundary import curve_rule
from workbench.geometry.domain import Domain, Piece
from workbench.geometry.periodic import minimum_image
from workbench.grains.packing import Packing, contact_offset


def boundary_forces(packing: Packing, domain: Domain) -> tuple[np.ndarray, np.ndarray]:
    """Points (K, 2) and forces (K, 2) exerted on the grains inside the domain from outside."""
    if packing.contacts is None or packing.forces is None:
        raise LoadingError('[loading] kind = "packing" needs a packing with contact forces; '
                           f"{packing.provenance.get('file', 'this packing')} has none")
    ij, f = packing.contacts, packing.forces
    inside = domain.contains(packing.centers)
    wall = ij[:, 1] < 0
    i, j = ij[:, 0], np.where(wall, 0, ij[:, 1])
    in_i, in_j = inside[i], np.where(wall, False, inside[j])
    cut = in_i != in_j                       # walls count as outside
    branch = minimum_image(packing.centers[j] - packing.centers[i], packing.periodic_box)
    if packing.contact_points is not None:
        points = packing.contact_points.copy()
    else:
        r = packing.radii
        off = contact_offset(branch, None if r is None else r[i], None if r is None else r[j])
        points = packing.centers[i] + np.where(wall[:, None], 0.0, off)
    # force on the inside grain: f is on grain i; on j it is -f
    force = np.where(in_i[:, None], f, -f)
    # a wall contact of an inside grain: the contact point (or the grain) projected outward
    return points[cut], force[cut]


def _images(s_c: np.ndarray, L: float) -> np.ndarray:
    """Each centre and its mirror images in the piece's two ends (K, 3): a row of equal
    forces then smooths to an even traction right up to the corners."""
    return np.stack([s_c, -s_c, 2 * L - s_c], axis=1)


def _piece_weights(piece: Piece, s_c: np.ndarray, width: float):
    """∫ over the piece of each centre's Gaussian with its images (normalisation)."""
    from scipy.special import erf

    L = piece.length
    c = _images(s_c, L)
    a = (0.0 - c) / (np.sqrt(2) * width)
    b = (L - c) / (np.sqrt(2) * width)
    return (0.5 * (erf(b) - erf(a))).sum(axis=1)


class CoarseGrainedTraction:
    """t(s) = Σ_c f_c g_w(s - s_c) / Z_c on one piece, plus the balancing field."""

    def __init__(self, piece: Piece, s_c: np.ndarray, forces: np.ndarray, width: float):
        self.piece, self.s_c, self.width = piece, s_c, width
        z = _piece_weights(piece, s_c, width)
        self.amp = forces / np.maximum(z, 1e-300)[:, None]
        self.balance: Balance | None = None   # set once all pieces are known

    def __call__(self, points, piece, u):
        s = u * self.piece.length
        c = _images(self.s_c, self.piece.length)
        g = np.exp(-0.5 * ((s[:, None, None] - c[None]) / self.width) ** 2).sum(axis=2) \
            / (np.sqrt(2 * np.pi) * self.width)
        t = g @ self.amp
        return t if self.balance is None else t + self.balance.at(points)


class _PartTraction:
    """The traction of a part made of several pieces: dispatch on the piece (by value, the
    pieces being frozen dataclasses: a cached copy of the data meets equal, not identical,
    pieces of the case's domain)."""

    def __init__(self, by_piece: dict[Piece, CoarseGrainedTraction]):
        self.by_piece = by_piece

    def __call__(self, points, piece, u):
        return self.by_piece[piece](points, piece, u)


def packing_boundary_data(packing: Packing, domain: Domain, width: float,
                          balance_tol: float = 0.05) -> tuple[TractionBoundaryData, dict]:
    """Boundary data from the packing's boundary forces, and a summary for the report."""
    if width <= 0:
        raise LoadingError("coarse-graining boundary forces needs a kernel width > 0 (a "
                           "grain-scale fabric estimator)")
    pts, forces = boundary_forces(packing, domain)
    if len(pts) == 0:
        raise LoadingError("no contact of the packing crosses the domain boundary and no wall "
                           "touches a grain inside it: there is no boundary load")
    k_of, u_of, _ = domain.locate(pts)
    pieces = domain.pieces
    by_part: dict[str, dict[Piece, CoarseGrainedTraction]] = {}
    for k, piece in enumerate(pieces):
        sel = k_of == k
        t = CoarseGrainedTraction(piece, u_of[sel] * piece.length, -forces[sel], width)
        by_part.setdefault(piece.part, {})[piece] = t
    tractions = {part: _PartTraction(d) for part, d in by_part.items()}
    raw = TractionBoundaryData(domain, tractions, tol=np.inf)
    F = raw.net_force
    curve, weights = curve_rule(domain.pieces)
    fix = balancing_correction(curve, weights, F, raw.net_moment)
    correction = fix.size(curve, weights)
    total = float(np.abs(forces).sum())
    summary = {"boundary_contacts": int(len(pts)), "total_force": total,
               "net_force": F.tolist(), "net_moment": float(raw.net_moment),
               "balance_correction": correction / max(total, 1e-300),
               "kernel_width": float(width)}
    if correction > balance_tol * total:
        net = forces.sum(axis=0)
        net = np.where(np.abs(net) <= 1e-12 * total, 0.0, net)
        moment = float(np.sum(pts[:, 0] * forces[:, 1] - pts[:, 1] * forces[:, 0]))
        raise LoadingError(
            f"the packing's boundary forces are not in equilibrium: their net force on the "
            f"grains inside is (Fx, Fy) = ({net[0]:.6g}, {net[1]:.6g}) and their moment about "
            f"the origin M = {moment:.6g}, for a total boundary force {total:.6g}; balancing "
            f"them would change the load by "
            f"{correction / total:.1%} > balance_tol = {balance_tol:g} (body forces such as "
            "gravity are not part of the stress-geometry equation)")
    for part in by_part.values():
        for t in part.values():
            t.balance = fix
    return TractionBoundaryData(domain, tractions), summary
