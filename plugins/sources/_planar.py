"""What every file importer shares about the third dimension: the ``slab`` key and the check.

Each importer hands its packing and the out-of-plane coordinate of every grain centre to
:func:`planar`, which runs the one planarity check (:mod:`workbench.grains.planarity`): a
planar packing passes, a 3D one is refused with its out-of-plane spread unless ``[packing]
slab = [z0, z1]`` asks for the grains whose centres lie in that slab.
"""

from __future__ import annotations

import numpy as np

from workbench import Params
from workbench.grains.packing import Packing
from workbench.grains.planarity import to_plane


class SlabParams(Params):
    #: [z0, z1]: read a 3D packing as the grains whose centres lie in this slab
    slab: list[float] | None = None


def planar(packing: Packing, out: np.ndarray | None, params, axis: str = "z") -> Packing:
    """``packing`` checked for planarity (or cut to ``params.slab``)."""
    return to_plane(packing, out, axis=axis, slab=getattr(params, "slab", None))
