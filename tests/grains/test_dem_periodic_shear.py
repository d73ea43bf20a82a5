"""Periodic simple shear made by LAMMPS (studies/dem kind periodic-shear): a tilted cell.

The stored packing (2000 disks, seed 1) is read through the importer: its contact stress
equals LAMMPS' pressure tensor and the shear left its mark, a shear stress and a contact
fabric whose major axis leans with the stress's major axis, away from the cell's axes. The
slow test makes a small packing (300 disks, LAMMPS niced) and reads it with the project's
importer: every grain balances force and torque with its contact forces (Newton's laws, a
conservation law the importer cannot fake: a contact read through the wrong periodic image
would leave its two grains unbalanced and its gap open), the loops tile the torus (Euler's
formula), and the mean stress of the contacts, -(1/A) Σ ℓ ⊗ f, equals LAMMPS' own pressure
tensor, pxy included.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from stressgeo_plugins.sources.lammps import LammpsDumpSource

from tests.importers.test_importers import lammps_executable
from workbench import Context
from workbench.grains.contact_filter import real_contacts
from workbench.grains.forces import forces_from_file, love_weber_stress
from workbench.grains.network import build_network

STUDY = Path(__file__).resolve().parents[2] / "studies" / "dem"
sys.path.insert(0, str(STUDY))

import make_packings  # noqa: E402

COLUMNS = {"id1": "id1", "id2": "id2", "fx": ["fnx", "ftx"], "fy": ["fny", "fty"]}
#: |σ_contacts - P_LAMMPS| per component, relative to the pressure: the dumps keep 9-10
#: significant digits and the kinetic part of LAMMPS' tensor is ~1e-12 at rest
STRESS_TOL = 1e-5


def read(folder: Path):
    src = LammpsDumpSource()
    return src.load(src.Params.model_validate({"atoms": "base.atoms",
                                               "contacts": "base.contacts", "mu": 0.5,
                                               "columns": COLUMNS}), Context(folder))


def principal_axis(t: np.ndarray) -> float:
    """Direction of the major eigenvector of a symmetric 2x2 tensor, degrees in [-90, 90)."""
    w, v = np.linalg.eigh(t)
    return float((np.degrees(np.arctan2(v[1, 1], v[0, 1])) + 90.0) % 180.0 - 90.0)


def test_stored_periodic_shear_packing_carries_the_shear():
    folder = STUDY / "data" / "periodic-shear" / "seed-1"
    state = json.loads((folder / "summary.json").read_text())["states"]["base"]
    p = read(folder)
    assert p.tilt / (p.box[3] - p.box[1]) == pytest.approx(0.1, abs=0.005)
    net = build_network(p)
    sigma = love_weber_stress(forces_from_file(net))
    lammps = np.array([[state["pxx"], state["pxy"]], [state["pxy"], state["pyy"]]])
    pressure = 0.5 * np.trace(lammps)
    np.testing.assert_allclose(sigma, lammps, atol=STRESS_TOL * pressure, rtol=0)
    assert abs(state["pxy"]) > 0.15 * pressure
    n = net.normals
    fabric = np.einsum("ka,kb->ab", n, n) / len(n)
    w = np.linalg.eigvalsh(fabric)
    assert 2 * (w[1] - w[0]) / (w[1] + w[0]) > 0.15         # isotropic packing: 0.015
    along, stress_axis = principal_axis(fabric), principal_axis(lammps)
    assert abs(along - stress_axis) < 5.0 and -70.0 < along < -20.0


def niced_lmp(tmp_path: Path) -> str:
    """An ``lmp`` that runs at nice 10 (the machine is shared)."""
    wrapper = tmp_path / "lmp-nice"
    wrapper.write_text(f'#!/bin/sh\nexec nice -n 10 "{lammps_executable()}" "$@"\n')
    wrapper.chmod(0o755)
    return str(wrapper)


@pytest.mark.slow
def test_small_periodic_shear_packing_balances_and_matches_lammps_pressure(tmp_path):
    out = tmp_path / "dem"
    assert make_packings.main([str(out), "--kinds", "periodic-shear", "--seeds", "1",
                               "--n", "300", "--jobs", "1", "--lmp", niced_lmp(tmp_path)]) == 0
    folder = out / "periodic-shear" / "seed-1"
    summary = json.loads((folder / "summary.json").read_text())
    state, facts = summary["states"]["base"], summary["facts"]["base"]
    assert state["fres"] < summary["material"]["ftol"]
    assert facts["tensile_normal_forces"] == 0
    assert 0.09 < facts["shear_strain"] < 0.11             # tilt xy / L_y

    p = read(folder)
    assert p.tilt == pytest.approx(facts["tilt_xy"], rel=1e-12)
    assert p.box[2] - p.box[0] == pytest.approx(state["lx"], rel=1e-9)
    keep, info = real_contacts(p, p.periodic_box)
    assert info.gap_with_force == 0                      # every force is between touching grains
    assert int(keep.sum()) == facts["pair_contacts"]

    net = build_network(p)
    assert net.euler_ok                                  # the loops tile the sheared torus
    sol = forces_from_file(net)
    force, torque = sol.newton_residual()              # per force-bearing grain
    assert len(force) == net.N_RG > 0.8 * p.n_grains
    fmean = float(np.hypot(*sol.forces.T).mean())
    assert np.abs(force).max() < 1e-5 * fmean
    lbar = float(np.hypot(*net.branch.T).mean())
    assert np.abs(torque).max() < 1e-5 * fmean * lbar

    sigma = love_weber_stress(sol)
    lammps = np.array([[state["pxx"], state["pxy"]], [state["pxy"], state["pyy"]]])
    pressure = 0.5 * (state["pxx"] + state["pyy"])
    assert abs(state["pxy"]) > 0.05 * pressure           # the shear left a shear stress
    np.testing.assert_allclose(sigma, lammps, atol=STRESS_TOL * pressure, rtol=0)
