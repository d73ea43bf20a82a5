"""Loads coarse-grained from a packing's boundary forces ([loading] kind = "packing")."""

import numpy as np
import pytest

from workbench import load_case, run_case
from workbench.errors import LoadingError

SXX, SYY = 1.0, 2.0


def lattice_packing(tmp_path, top_factor=1.0):
    """Square lattice, spacing 1, 11 × 11 grains; the contact forces of a uniform stress
    σ = diag(SXX, SYY): a horizontal contact pushes its grains apart with force SXX, a
    vertical one with SYY (Love–Weber gives back σ exactly, docs/theory.md §1)."""
    n = 11
    X, Y = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float), indexing="ij")
    idx = np.arange(n * n).reshape(n, n)
    grains = np.column_stack([X.ravel(), Y.ravel(), np.full(n * n, 0.5)])
    h = np.column_stack([idx[:-1, :].ravel(), idx[1:, :].ravel()])    # i at x, j at x + 1
    v = np.column_stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()])    # j above i
    fh = np.tile([-SXX, 0.0], (len(h), 1))                            # on i, away from j
    fv = np.tile([0.0, -SYY], (len(v), 1))
    top = grains[v[:, 1], 1] == n - 1   # the bonds the top of the domain cuts
    fv[top] *= top_factor
    contacts = np.column_stack([np.concatenate([h, v]), np.concatenate([fh, fv])])
    np.savetxt(tmp_path / "grains.csv", grains, delimiter=",", header="x,y,r", comments="")
    np.savetxt(tmp_path / "contacts.csv", contacts, delimiter=",", header="i,j,fx,fy",
               comments="", fmt=["%d", "%d", "%.17g", "%.17g"])
    return {
        "packing": {"source": "table", "grains": str(tmp_path / "grains.csv"),
                    "contacts": str(tmp_path / "contacts.csv"),
                    "box": [-1.0, -1.0, 11.0, 11.0]},
        "fabric": {"estimator": "loop", "kernel_width": 1.5},
        "domain": {"shape": "packing", "region": "box"},
        "loading": {"kind": "packing"},
        "solver": {"backend": "fd", "h": 0.1},
    }


def test_lattice_boundary_forces_give_back_the_uniform_stress(tmp_path):
    res = run_case(load_case(lattice_packing(tmp_path)), write=False)
    assert res.ok, res.error
    loads = res.extra["boundary_loads"]
    # the domain [0.5, 9.5]² passes through the bond midpoints of the first and last rows:
    # grains 1..9 inside, 9 cut bonds a side, one per unit length as in the lattice
    assert loads["boundary_contacts"] == 4 * 9
    assert loads["balance_correction"] < 1e-12          # the lattice loads balance exactly
    assert res.domain.params["bounds"] == pytest.approx([0.5, 0.5, 9.5, 9.5])
    # away from the corners, where smoothing reshapes the load, σ is the lattice's stress
    pts = np.array([[x, y] for x in np.linspace(3.5, 6.5, 5) for y in np.linspace(3.5, 6.5, 5)])
    s = res.solution.stress(pts)
    np.testing.assert_allclose(s[:, 0], SXX, rtol=0.02)
    np.testing.assert_allclose(s[:, 1], SYY, rtol=0.02)
    assert np.abs(s[:, 2]).max() < 0.02


def test_unbalanced_boundary_forces_are_rejected_with_their_resultant(tmp_path):
    case = lattice_packing(tmp_path, top_factor=1.5)    # the top row pushes 50 % harder
    res = run_case(load_case(case), write=False)
    assert isinstance(res.error, LoadingError)
    msg = str(res.error)
    # 9 cut bonds at the top, each pushing 0.5 × SYY harder
    assert "not in equilibrium" in msg
    assert "net force on the grains inside is (Fx, Fy) = (0, -9)" in msg
    assert "balance_tol" in msg


def test_packing_loads_need_a_packing_with_forces(tmp_path):
    case = lattice_packing(tmp_path)
    case["packing"].pop("contacts")
    res = run_case(load_case(case), write=False)
    assert isinstance(res.error, LoadingError) and "needs a packing with contact forces" in \
        str(res.error)
