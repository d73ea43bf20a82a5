"""The dense source gives the same packing on every machine.

The jamming minimisation is chaotic, so any difference in rounding grows into another
packing. Two things could differ between machines: the BLAS kernel that OpenBLAS picks for
the CPU (``OPENBLAS_CORETYPE`` forces another one), numpy's SIMD loops
(``NPY_DISABLE_CPU_FEATURES`` turns them off), and the LP solver's path to the force state.
The packing's bytes are compared across the first two in fresh processes; for the third the
dual simplex and the interior-point method must land on the same force state (the LP's
optimum is unique for generic costs, so the answer does not depend on the solver's path).
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
from stressgeo_plugins.sources import dense

SCRIPT = """
import hashlib, numpy as np
from stressgeo_plugins.sources.dense import make_dense
p = make_dense(size=[12.0, 12.0], seed=3, stress=[0.5, 1.0, 0.0])
h = hashlib.sha256()
for a in (p.centers, p.radii, p.contacts, p.forces):
    h.update(np.ascontiguousarray(a).tobytes())
print(h.hexdigest())
"""


def _digest(**env) -> str:
    run = subprocess.run([sys.executable, "-c", SCRIPT], env={**os.environ, **env},
                         capture_output=True, text=True, check=True)
    return run.stdout.strip()


def test_same_packing_bits_with_other_blas_kernels_and_simd():
    here = _digest()
    others = {name: _digest(**env) for name, env in {
        "OpenBLAS Prescott kernels": {"OPENBLAS_CORETYPE": "Prescott"},
        "OpenBLAS SandyBridge kernels": {"OPENBLAS_CORETYPE": "SandyBridge"},
        "numpy without AVX2 loops": {"NPY_DISABLE_CPU_FEATURES": "X86_V3"},
    }.items()}
    assert all(d == here for d in others.values()), others


def test_force_state_does_not_depend_on_the_lp_method():
    p = dense.DenseParams(size=[14.0, 14.0], seed=1, stress=[0.5, 1.0, 0.0])
    geo = dense.jammed_geometry(p)
    tractions = dense.wall_tractions(p.stress, np.asarray(p.size), None)
    states = [dense.admissible_forces(geo, tractions, p.mu, p.window, p.seed, p.sparsify,
                                      method=m) for m in ("highs-ds", "highs-ipm")]
    (_, _, act_a, wall_a, fg_a, fw_a, _), (_, _, act_b, wall_b, fg_b, fw_b, _) = states
    assert act_a.sum() > 100
    assert (act_a == act_b).all() and (wall_a == wall_b).all()
    scale = np.abs(fg_a).max()
    assert np.abs(fg_a - fg_b).max() < 1e-8 * scale
    assert np.abs(fw_a - fw_b).max() < 1e-8 * scale

