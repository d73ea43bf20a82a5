"""Fabric fields F(r): what every fabric estimator hands to the rest of the pipeline.

A fabric field is evaluable at any set of points at once (grid nodes, quadrature points),
together with the derivatives the continuum equation needs: the row-wise divergence ∇·F
(docs/theory.md §4, the mixed form) and the Laplacian ΔF (docs/theory.md §6, dispersion criterion).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import sympy as sp


@dataclass(frozen=True)
class FabricSample:
    """Fabric and its derivatives at N points.

    F: (N, 2, 2) symmetric; div: (N, 2) with div[:, i] = ∂_j F_ij; lap: (N, 2, 2) = ΔF.
    """

    F: np.ndarray
    div: np.ndarray
    lap: np.ndarray
    #: (N, 2, 2, 2) with grad[:, m, i, j] = ∂_m F_ij, when the field has it at no extra cost
    #: (the verdict's prediction takes central differences otherwise)
    grad: np.ndarray | None = None

    def take(self, index) -> FabricSample:
        """The sample at a subset of its points (an index or a slice)."""
        return FabricSample(self.F[index], self.div[index], self.lap[index],
                            None if self.grad is None else self.grad[index])

    @property
    def components(self) -> dict[str, np.ndarray]:
        return {"Fxx": self.F[:, 0, 0], "Fxy": self.F[:, 0, 1], "Fyy": self.F[:, 1, 1]}


class FabricField(ABC):
    """A symmetric fabric tensor field on the plane."""

    #: length below which the field carries no information (kernel width of a coarse-graining;
    #: 0 for a field given analytically). Used by the dispersion criterion (docs/theory.md §6).
    coarse_graining_scale: float = 0.0

    @abstractmethod
    def evaluate(self, points: np.ndarray) -> FabricSample:
        """F, ∇·F and ΔF at points (N, 2)."""

    def laplacian_noise(self, points: np.ndarray) -> float:
        """Size (spectral norm, RMS over the points) of the ΔF that sampling noise alone
        produces in an estimated field; 0 for a field given analytically. The dispersion
        criterion ignores ΔF below a few times this (docs/theory.md §6)."""
        return 0.0

    def symbolic(self) -> sp.Matrix | None:
        """The exact 2×2 sympy matrix in x, y, when the field has one (for manufactured
        sources); None otherwise."""
        return None

    def summary(self, points: np.ndarray) -> dict:
        """Numbers about the field for the report, from a sample of points in the domain."""
        F = self.evaluate(points).F
        mean = F.mean(axis=0)
        return {"mean": [float(mean[0, 0]), float(mean[0, 1]), float(mean[1, 1])],
                "coarse_graining_scale": float(self.coarse_graining_scale)}


def symmetric(fxx: np.ndarray, fxy: np.ndarray, fyy: np.ndarray) -> np.ndarray:
    """Stack three component arrays into (N, 2, 2) symmetric tensors."""
    return np.stack([np.stack([fxx, fxy], -1), np.stack([fxy, fyy], -1)], -2)


def eigenvalues(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest and largest eigenvalues of symmetric 2×2 tensors (N, 2, 2), in closed form."""
    a, b, c = F[:, 0, 0], F[:, 0, 1], F[:, 1, 1]
    mid = 0.5 * (a + c)
    rad = np.hypot(0.5 * (a - c), b)
    return mid - rad, mid + rad


def spectral_norm(T: np.ndarray) -> np.ndarray:
    """Largest |eigenvalue| of symmetric 2×2 tensors (N, 2, 2)."""
    lmin, lmax = eigenvalues(T)
    return np.maximum(np.abs(lmin), np.abs(lmax))


class ConstantFabric(FabricField):
    """A homogeneous fabric F (2×2 symmetric): the comparison's baselines, isotropic elasticity
    (F = δ) and the homogeneous mean fabric (theory.md §4, §9)."""

    def __init__(self, F: np.ndarray):
        F = np.asarray(F, float)
        self.F = 0.5 * (F + F.T)

    def evaluate(self, points: np.ndarray) -> FabricSample:
        n = len(points)
        return FabricSample(np.broadcast_to(self.F, (n, 2, 2)).copy(), np.zeros((n, 2)),
                            np.zeros((n, 2, 2)))

    def symbolic(self) -> sp.Matrix:
        return sp.Matrix(self.F.tolist())
