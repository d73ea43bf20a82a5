"""An example third-party stressgeo plugin: one component of three kinds.

- fabric estimator ``principal`` (:mod:`.fabric`): a homogeneous fabric from its principal
  values and the angle of the major axis;
- packing source ``lattice`` (:mod:`.lattice`): a triangular lattice of equal disks, every
  touching pair a contact;
- backend ``richardson`` (:mod:`.richardson`): two solves of another backend, at h and h/2,
  combined by Richardson extrapolation.

The module's hooks return the component classes; the distribution's one entry point (group
``stressgeo``) names this module. docs/plugins/ in the stressgeo repository describes each
kind's contract; this package is the tested example of three of them.
"""

from __future__ import annotations

from workbench import hookimpl

from .fabric import PrincipalEstimator
from .lattice import LatticeSource
from .richardson import RichardsonBackend


@hookimpl
def stressgeo_fabric_estimators():
    return [PrincipalEstimator]


@hookimpl
def stressgeo_packing_sources():
    return [LatticeSource]


@hookimpl
def stressgeo_backends():
    return [RichardsonBackend]
