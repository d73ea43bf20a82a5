"""Packing source ``lattice``: a triangular lattice of equal disks, nx per row and ny rows,
every touching pair a contact (z = 6 inside). It shows a PackingSource: a Params schema with
bounds, a declared size (``estimate_grains``, checked before anything is built) and a
:class:`workbench.grains.packing.Packing`, validated on construction."""

from __future__ import annotations

import numpy as np
from pydantic import Field

from workbench import PackingSource, Params
from workbench.grains.packing import Packing


class LatticeParams(Params):
    nx: int = Field(ge=2, le=2000, description="disks per row")
    ny: int = Field(ge=2, le=2000, description="rows")
    diameter: float = Field(default=1.0, gt=0, description="disk diameter")


class LatticeSource(PackingSource):
    name = "lattice"
    description = "triangular lattice of equal disks in contact (example)"
    Params = LatticeParams

    def estimate_grains(self, params: LatticeParams) -> int:
        return params.nx * params.ny

    def load(self, params: LatticeParams, context) -> Packing:
        from scipy.spatial import cKDTree  # heavy imports inside the method

        d = params.diameter
        i, j = np.meshgrid(np.arange(params.nx), np.arange(params.ny), indexing="xy")
        x = (i + 0.5 * (j % 2)) * d
        y = j * d * np.sqrt(3.0) / 2.0
        centers = np.column_stack([x.ravel(), y.ravel()])
        pairs = cKDTree(centers).query_pairs(d * (1 + 1e-9), output_type="ndarray")
        branch = centers[pairs[:, 1]] - centers[pairs[:, 0]]
        return Packing(centers=centers, radii=np.full(len(centers), d / 2), contacts=pairs,
                       contact_points=centers[pairs[:, 0]] + branch / 2,
                       normals=branch / np.linalg.norm(branch, axis=1, keepdims=True),
                       provenance={"importer": self.name, "source": self.name})
