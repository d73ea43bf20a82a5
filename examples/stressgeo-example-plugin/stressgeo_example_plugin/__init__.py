"""An example third-party stressgeo plugin: one component of each of five kinds.

- fabric estimator ``principal`` (:mod:`.fabric`): a homogeneous fabric from its principal
  values and the angle of the major axis;
- packing source ``lattice`` (:mod:`.lattice`): a triangular lattice of equal disks, every
  touching pair a contact;
- backend ``richardson`` (:mod:`.richardson`): two solves of another backend, at h and h/2,
  the stress combined by Richardson extrapolation;
- reporter ``csv`` (:mod:`.csv_report`): ψ and σ at the sample points as a table;
- domain reader ``outline`` (:mod:`.outline`): a polygon from a text file of vertices.

The module's hooks return the component classes; the distribution's one entry point (group
``stressgeo``) names this module. docs/plugins/ in the stressgeo repository describes each
kind's contract; this package is its tested example (a command's is in docs/plugins/).
"""

from __future__ import annotations

from workbench import hookimpl

from .csv_report import CSVReporter
from .fabric import PrincipalEstimator
from .lattice import LatticeSource
from .outline import OutlineReader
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


@hookimpl
def stressgeo_reporters():
    return [CSVReporter]


@hookimpl
def stressgeo_domain_readers():
    return [OutlineReader]
