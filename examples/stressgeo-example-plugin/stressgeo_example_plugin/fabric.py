"""Fabric estimator ``principal``: a homogeneous fabric given the way experimenters describe
anisotropy, its two principal values and the angle of the major axis. It shows a Params
schema (validated with the case file, errors name the key) and a FabricField."""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field, model_validator

from workbench import FabricEstimator, FabricField, FabricSample, Params


class PrincipalParams(Params):
    major: float = Field(gt=0, description="largest principal value of F")
    minor: float = Field(description="smallest principal value of F")
    angle: float = Field(default=0.0, description="angle of the major axis from x, degrees")

    @model_validator(mode="after")
    def _ordered(self):
        if self.minor > self.major:
            raise ValueError(f"minor = {self.minor} must not exceed major = {self.major}")
        return self


class HomogeneousFabric(FabricField):
    """F = R diag(major, minor) Rᵀ everywhere; its derivatives vanish."""

    def __init__(self, major: float, minor: float, angle_deg: float):
        a = math.radians(angle_deg)
        R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        self.tensor = R @ np.diag([major, minor]) @ R.T

    def evaluate(self, points: np.ndarray) -> FabricSample:
        n = len(points)
        return FabricSample(np.broadcast_to(self.tensor, (n, 2, 2)).copy(), np.zeros((n, 2)),
                            np.zeros((n, 2, 2)))

    def symbolic(self):
        import sympy as sp

        return sp.Matrix(self.tensor.tolist())


class PrincipalEstimator(FabricEstimator):
    name = "principal"
    description = "homogeneous fabric from principal values and major-axis angle (example)"
    Params = PrincipalParams

    def estimate(self, params: PrincipalParams, context) -> HomogeneousFabric:
        return HomogeneousFabric(params.major, params.minor, params.angle)

