"""What a backend returns: ψ and σ evaluable anywhere, plus what reports and checks need."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class QuadratureSample:
    """Points and weights of a quadrature over Ω with the solution's values there; error
    norms and averages are computed on it without interpolation."""

    points: np.ndarray
    weights: np.ndarray
    psi: np.ndarray
    stress: np.ndarray  # (N, 3): xx, yy, xy


@dataclass(frozen=True)
class SampleMesh:
    """A linear mesh on which the fields are sampled for pictures and VTU files (a
    high-order solution is sampled on a refined mesh so its detail shows)."""

    points: np.ndarray                      # (N, 2)
    cells: list[tuple[str, np.ndarray]]     # meshio cell blocks, e.g. ("triangle", (M, 3))
    psi: np.ndarray
    stress: np.ndarray                      # (N, 3)
    #: > 1: the points come in one block per element, the lattice (i/n, j/n), i + j ≤ n
    #: (j slowest) of its reference triangle mapped by the element map, so that pictures can
    #: draw each element as a Lagrange cell of this order (curved edges and all)
    order: int = 1


@dataclass
class Solution(ABC):
    backend: str
    dofs: int
    residual: float
    info: dict = field(default_factory=dict)

    @abstractmethod
    def psi(self, points: np.ndarray) -> np.ndarray:
        """ψ at points (N, 2) inside Ω."""

    @abstractmethod
    def stress(self, points: np.ndarray) -> np.ndarray:
        """σ at points (N, 2), as (N, 3): xx, yy, xy (compressive positive)."""

    @abstractmethod
    def quadrature(self) -> QuadratureSample: ...

    @abstractmethod
    def sample_mesh(self) -> SampleMesh: ...
