"""Discrete reference solutions (docs/theory.md §1, §9): isostatic force solve, loop
potentials and the discrete Airy function, Love–Weber mean stress."""

from __future__ import annotations

import numpy as np
import pytest
from stressgeo_plugins.sources.synthetic import make_synthetic

from workbench.continuum.boundary_data import ExpressionTraction
from workbench.errors import LoadingError, PackingError
from workbench.geometry.domain import rectangle
from workbench.grains.forces import forces_from_file, love_weber_stress, solve_forces
from workbench.grains.network import build_network
from workbench.grains.packing import Packing
from workbench.grains.potentials import loop_potentials

DOMAIN = rectangle([8.0, 8.0, 42.0, 42.0])


@pytest.fixture(scope="module", params=[False, True], ids=["bounded", "periodic"])
def net(request):
    return build_network(make_synthetic(size=[50.0, 50.0], periodic=request.param, seed=1))


@pytest.fixture(scope="module")
def solved(net):
    return solve_forces(net, domain=DOMAIN, stress=[1.0, 0.4, 0.2])


def _tractions():
    # σ_xx = 1, σ_yy = 0.5, σ_xy = 0 as traction callables t = σ·n per side
    return {"right": ExpressionTraction(1, 0), "left": ExpressionTraction(-1, 0),
            "top": ExpressionTraction(0, 0.5), "bottom": ExpressionTraction(0, -0.5)}


def test_isostatic_count_and_residual_is_round_off(solved):
    s = solved
    # the network inside the domain is isostatic: 3 equations a grain = Σ_g z_g unknowns
    assert s.isostatic and s.info["newton_equations"] == s.info["contact_unknowns"]
    assert s.rank_deficiency == 0 and s.method.startswith("isostatic")
    assert s.residual < 1e-10
    F, T = s.newton_residual()
    load = np.abs(s.boundary.force).max()
    assert np.abs(F).max() < 1e-10 * load and np.abs(T).max() < 1e-10 * load * 5


def test_normal_load_treatment_is_square(net):
    s = solve_forces(net, domain=DOMAIN, stress=[1.0, 0.4, 0.2], boundary="normal")
    assert s.equations == s.unknowns and s.rank_deficiency == 0
    assert s.residual < 1e-10
    nb = s.boundary.normal
    assert np.allclose(np.einsum("kd,kd->k", s.boundary.force, nb),
                       np.einsum("kd,kd->k", s.boundary.load, nb), atol=1e-12)
    assert loop_potentials(s).psi_mismatch < 1e-10
    lw = love_weber_stress(s)
    print("normal-load treatment: Love–Weber", lw.ravel(), "applied [1, 0.2, 0.2, 0.4]")


def test_window_resultants_are_the_applied_ones(solved):
    """Each run of `window` boundary contacts carries the applied resultant force and moment
    (the windowed load treatment), though single contacts deviate from their tributary load."""
    from workbench.grains.forces import _windows
    s = solved
    b = s.boundary
    win = _windows(b, s.info["window_contacts"])
    nw = win.max() + 1
    r = s.network.packing.centers[b.grain] + b.arm
    d = b.force - b.load
    res = np.stack([np.bincount(win, d[:, 0], nw), np.bincount(win, d[:, 1], nw),
                    np.bincount(win, r[:, 0] * d[:, 1] - r[:, 1] * d[:, 0], nw)], 1)
    scale = np.abs(b.load).max()
    print("window resultant mismatch", np.abs(res).max() / scale,
          "single-contact deviation", s.info["boundary_deviation"])
    assert np.abs(res[:, :2]).max() < 1e-10 * scale
    assert np.abs(res[:, 2]).max() < 1e-10 * scale * DOMAIN.diameter
    assert s.info["boundary_deviation"] > 1e-3          # not the trivial tributary loads


def test_traction_callables_agree_with_uniform_stress(net):
    a = solve_forces(net, domain=DOMAIN, tractions=_tractions())
    b = solve_forces(net, domain=DOMAIN, stress=[1.0, 0.5, 0.0])
    assert a.residual < 1e-10
    assert np.allclose(a.boundary.load, b.boundary.load, atol=1e-12)
    assert np.allclose(a.forces, b.forces, atol=1e-9)


def test_global_balance_of_boundary_forces(solved):
    F, M = solved.global_balance()
    scale = np.abs(solved.boundary.force).sum()
    print("net boundary force", F, "moment", M, "scale", scale)
    assert np.hypot(*F) < 1e-12 * scale
    assert abs(M) < 1e-12 * scale * DOMAIN.diameter


def test_discrete_airy_function_is_single_valued(solved):
    pot = loop_potentials(solved)
    print("psi mismatch", pot.psi_mismatch, "rho mismatch", pot.rho_mismatch,
          "dual edges", pot.dual_edges, "tree", pot.tree_edges)
    assert pot.dual_edges > pot.tree_edges > 100      # non-tree edges are real checks
    assert pot.rho_mismatch < 1e-10 and pot.psi_mismatch < 1e-10
    # negative control: unbalanced forces make ψ multivalued
    bad = solved.forces.copy()
    k = np.nonzero(solved.interior)[0][len(bad) // 3]
    bad[k] += 0.3
    wrong = type(solved)(**{**solved.__dict__, "forces": bad})
    assert loop_potentials(wrong).rho_mismatch > 1e-3


def test_love_weber_is_the_grain_sum_and_the_boundary_sum(solved):
    s, net = solved, solved.network
    c = net.packing.centers
    # explicit double sum Σ_g Σ_c (r^c - r^g) ⊗ f^c_g over grains of S
    from workbench.grains.forces import _arms
    ai, aj = _arms(net)
    k = s.interior
    S = np.zeros((2, 2))
    S += np.einsum("ka,kb->ab", ai[k], s.forces[k])
    S += np.einsum("ka,kb->ab", aj[k], -s.forces[k])
    S += np.einsum("ka,kb->ab", s.boundary.arm, s.boundary.force)
    lw = love_weber_stress(s)
    assert np.allclose(-S / s.area, lw, atol=1e-12)
    r = c[s.boundary.grain] + s.boundary.arm
    assert np.allclose(-np.einsum("ka,kb->ab", r, s.boundary.force) / s.area, lw, atol=1e-10)
    assert abs(lw[0, 1] - lw[1, 0]) < 1e-10       # symmetric: torque balance


def test_applied_boundary_loads_carry_the_applied_stress(solved):
    """The prescribed loads F^b = -∫ t ds alone reproduce σ (the discretisation of the load)."""
    s = solved
    r = s.network.packing.centers[s.boundary.grain] + s.boundary.arm
    S = -np.einsum("ka,kb->ab", r, s.boundary.load) / s.area
    print("applied-load Love–Weber", S.ravel())
    assert np.allclose(S, [[1.0, 0.2], [0.2, 0.4]], atol=0.02)


def test_love_weber_equals_applied_stress(solved):
    lw = love_weber_stress(solved)
    print("Love–Weber", lw.ravel(), "applied [1, 0.4, 0.2]")
    # exact up to the discretisation of the load on windows of ~6 contacts (O(window / L))
    assert np.allclose(lw, [[1.0, 0.2], [0.2, 0.4]], atol=0.02)


def test_love_weber_converges_to_the_applied_stress_with_domain_size():
    net = build_network(make_synthetic(size=[100.0, 100.0], seed=5))
    err = []
    for half in (10.0, 20.0, 40.0):
        s = solve_forces(net, domain=rectangle([50 - half, 50 - half, 50 + half, 50 + half]),
                         stress=[1.0, 1.0, 0.0])
        err.append(np.abs(love_weber_stress(s) - np.eye(2)).max())
    print("Love–Weber error against side", err)
    assert err[-1] < 0.01 and err[-1] < err[0]


def test_non_isostatic_network_is_labelled_and_solved_in_least_squares():
    # triangular lattice of touching disks: z = 6, underdetermined
    a = np.arange(16)
    X, Y = np.meshgrid(a, a)
    c = np.stack([X.ravel() + 0.5 * (Y.ravel() % 2), Y.ravel() * np.sqrt(3) / 2], 1)
    p = Packing(centers=c, radii=np.full(len(c), 0.5))
    net = build_network(p, tolerance=1e-6)
    s = solve_forces(net, domain=rectangle([2.2, 2.0, 12.8, 11.0]), stress=[1, 1, 0])
    assert s.unknowns > s.equations and not s.isostatic
    assert s.method.startswith("minimum-norm")
    assert s.residual < 1e-8
    assert loop_potentials(s).psi_mismatch < 1e-8


def test_forces_from_file_are_used_with_their_orientation():
    p = make_synthetic(size=[30.0, 30.0], periodic=True, seed=4)
    net = build_network(p)
    sol = solve_forces(net, domain=rectangle([5, 5, 25, 25]), stress=[1, 1, 0])
    # a force on every contact (a zero force is no contact, and the network would drop it)
    f = np.full((len(p.contacts), 2), 1e-3)
    f[sol.interior] = sol.forces[sol.interior]
    # flip the orientation of every other contact in the file
    flip = np.arange(len(f)) % 2 == 1
    ij = np.where(flip[:, None], p.contacts[:, ::-1], p.contacts)
    q = Packing(centers=p.centers, contacts=ij, forces=np.where(flip[:, None], -f, f),
                box=p.box, periodic=p.periodic)
    s = forces_from_file(build_network(q))
    assert s.method == "from file"
    assert np.allclose(np.abs(s.forces).sum(), np.abs(f).sum())
    with pytest.raises(PackingError, match="no contact forces"):
        forces_from_file(net)


def test_bad_loads_are_rejected(net):
    with pytest.raises(LoadingError, match="not in equilibrium"):
        solve_forces(net, domain=DOMAIN, tractions={"top": ExpressionTraction(0, -1)})
    with pytest.raises(LoadingError, match="exactly one"):
        solve_forces(net, domain=DOMAIN)
    with pytest.raises(LoadingError, match="no walls"):
        solve_forces(net, stress=[1, 1, 0])
    with pytest.raises(LoadingError, match="inside the packing"):
        solve_forces(net, domain=rectangle([100, 100, 101, 101]), stress=[1, 1, 0])


def test_wall_loads_on_a_non_isostatic_box_packing():
    """No domain: the loads act at wall contacts (triangular lattice of disks, z = 6: the
    minimum-norm solution, labelled so); Newton and ψ hold to round-off."""
    from workbench.grains.packing import Wall
    a = np.arange(12)
    X, Y = np.meshgrid(a, a)
    c = np.stack([X.ravel() + 0.5 * (Y.ravel() % 2) + 0.5, Y.ravel() * np.sqrt(3) / 2 + 0.5], 1)
    top = c[:, 1].max() + 0.5
    walls = (Wall("bottom", (0, 0), (0, 1)), Wall("top", (0, top), (0, -1)),
             Wall("left", (0, 0), (1, 0)), Wall("right", (12.0, 0), (-1, 0)))
    net = build_network(Packing(centers=c, radii=np.full(len(c), 0.5), walls=walls))
    s = solve_forces(net, stress=[1.0, 1.0, 0.0])
    assert len(s.boundary) == len(net.wall_pairs) > 0
    assert s.method.startswith("minimum-norm") and s.residual < 1e-10
    assert loop_potentials(s).psi_mismatch < 1e-10
    F, M = s.global_balance()
    assert np.hypot(*F) < 1e-10 * np.abs(s.boundary.force).sum()


def test_dual_tree_integration_on_a_large_graph():
    """Spanning-tree integration (pointer jumping) on a 50 001-node path, past the int32 range
    of the node-pair keys: the integral of unit steps is the distance from the root."""
    from workbench.grains.potentials import _accumulate, _integrate_tree
    n = 50_001
    src, dst = np.arange(n - 1), np.arange(1, n)
    pred, used = _integrate_tree(n, src, dst, np.array([0]))
    assert np.all(pred[1:] == np.arange(n - 1)) and np.all(used[1:] == np.arange(n - 1))
    delta = np.concatenate([np.zeros(1), np.ones(n - 1), np.zeros(1)])
    pe = np.concatenate([np.where(pred < 0, n, pred), [-9999]])
    assert np.array_equal(_accumulate(pe, delta, n)[:n], np.arange(n, dtype=float))
