"""The stages of a run, each a small function of declared inputs.

    packing → network → fabric → domain → loads → verdict → problem → solve → checks → grains

The runner (workbench.run.runner) calls them in order, only when the case needs them, and
times each. Nothing here reads a component attribute that its base class or a capability
(workbench.plugin.capabilities) does not declare.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from workbench.errors import CaseError, FabricError
from workbench.plugin.capabilities import AveragingEstimator, GrainFabric

if TYPE_CHECKING:
    from workbench.case.loader import Case
    from workbench.case.loads import CaseLoads
    from workbench.continuum.fabric import FabricField
    from workbench.continuum.problem import Problem
    from workbench.continuum.solution import Solution
    from workbench.continuum.verdict import Classification
    from workbench.geometry.domain import Domain
    from workbench.grains.forces import ForceSolution
    from workbench.grains.network import ContactNetwork
    from workbench.grains.packing import Packing
    from workbench.plugin.components import Context
    from workbench.plugin.registry import Registry


def component(kind: str, name: str) -> str:
    """How messages name a component: "backend 'fd'"."""
    from workbench.plugin.registry import KIND_TITLES

    return f"{KIND_TITLES.get(kind, kind)} {name!r}"


def load_packing(case: Case, registry: Registry, context: Context) -> Packing:
    """The case's packing, from its packing source (checked at the contract)."""
    from workbench.run.contract import calling, check_packing

    name = case.model.packing.source
    comp = registry.get("packing", name)
    packing = calling(component("packing", name),
                      lambda: comp().load(case.params["packing"], context))
    check_packing(packing, component("packing", name))
    return packing


def estimate_fabric(case: Case, registry: Registry, context: Context,
                    params=None) -> FabricField:
    """F(r) from the case's fabric estimator (with other parameters for an M sweep)."""
    from workbench.continuum.fabric import FabricField
    from workbench.errors import PluginError
    from workbench.run.contract import calling

    name = case.model.fabric.estimator
    est = registry.get("fabric", name)()
    fabric = calling(component("fabric", name), lambda: est.estimate(
        params if params is not None else case.params["fabric"], context))
    if not isinstance(fabric, FabricField) and not callable(getattr(fabric, "evaluate", None)):
        raise PluginError(f"{component('fabric', name)} returned {type(fabric).__name__}, "
                          "not a FabricField")
    return fabric


def fabric_with_M(case: Case, registry: Registry, context: Context, M: float) -> FabricField:
    """The case's fabric re-estimated with M grains per neighbourhood."""
    est = registry.get("fabric", case.model.fabric.estimator)()
    if not isinstance(est, AveragingEstimator):
        raise CaseError(f"[discrete] M_sweep varies M, but the fabric estimator "
                        f"{case.model.fabric.estimator!r} has no averaging size",
                        file=case.file, key="discrete.M_sweep")
    return est.estimate(est.params_for_M(case.params["fabric"], M), context)


def contact_network(packing: Packing, fabric: FabricField | None) -> ContactNetwork:
    """The packing's contact network: the grain fabric's own when it measured one."""
    if isinstance(fabric, GrainFabric):
        return fabric.network
    from workbench.grains.network import build_network

    return build_network(packing)


def packing_domain(case: Case, packing: Packing, network: ContactNetwork,
                   fabric: FabricField) -> Domain:
    """The domain of a packing ([domain] shape = "packing"), shrunk by the kernel width."""
    from workbench.grains.region import domain_from_packing

    d = case.model.domain
    shrink = (1.0 if d.shrink is None else d.shrink) * fabric.coarse_graining_scale
    try:
        return domain_from_packing(packing, network.active, d.region or "box", shrink)
    except CaseError as exc:
        raise CaseError(exc.detail, file=case.file, key=exc.key) from None


def classify_fabric(case: Case, fabric: FabricField, domain: Domain,
                    sample=None, boundary=None, boundary_sample=None) -> Classification:
    """The verdict from the fabric alone: its certified type (docs/theory.md §6)."""
    from workbench.continuum.verdict import classify

    v = case.model.verdict
    return classify(fabric, domain, area_threshold=v.area_threshold,
                    coarse_graining_scale=v.coarse_graining_scale, samples=v.grid_points,
                    tolerance=v.definite_tolerance, maps=v.maps, sample=sample,
                    boundary=boundary, boundary_sample=boundary_sample)


def checked_verdict(case: Case, fabric: FabricField, domain: Domain) -> Classification:
    """The verdict, after checking that the fabric is finite on the verdict's grid and the
    domain's boundary points (never a verdict on NaN); the fabric is evaluated once for
    both, and the type certificate searches from both."""
    import numpy as np

    from workbench.case import values
    from workbench.continuum.verdict import sample_points
    from workbench.run.contract import calling, check_fabric_sample

    grid, _ = sample_points(domain, case.model.verdict.grid_points)
    _, boundary = values.check_points(domain)
    points = np.concatenate([grid, boundary])
    name = component("fabric", case.model.fabric.estimator)
    sample = calling(name, lambda: values.sample_fabric(fabric, points))
    check_fabric_sample(sample, len(points), name, semidefinite=isinstance(fabric, GrainFabric))
    values.check_fabric(fabric, points, case.file, case.params.get("fabric"), sample)
    return classify_fabric(case, fabric, domain, sample.take(slice(0, len(grid))), boundary,
                           sample.take(slice(len(grid), None)))


def fabric_report(case: Case, fabric: FabricField, domain: Domain,
                  network: ContactNetwork | None) -> dict:
    """The fabric's numbers for the report: its summary, and for a grain fabric the network
    and the §7 validity ratios (docs/theory.md §7)."""
    from workbench.continuum.validity import validity_from_fabric
    from workbench.continuum.verdict import sample_points

    pts, _ = sample_points(domain, case.model.verdict.grid_points)
    out: dict = {"fabric": {"estimator": case.model.fabric.estimator, **fabric.summary(pts)}}
    if network is not None:
        out["network"] = network.summary()
    if isinstance(fabric, GrainFabric):
        out["validity"] = validity_from_fabric(out["fabric"], domain.diameter)
    return out


def _floquet_frame(case: Case, domain: Domain) -> tuple[tuple, tuple]:
    """Where the period starts (the bounding box's corner) and the range across the axis."""
    x0, y0, x1, y1 = domain.bbox
    return (x0, y0), ((y0, y1) if case.model.verdict.floquet.axis == "x" else (x0, x1))


def check_floquet_fabric(case: Case, fabric: FabricField, domain: Domain) -> None:
    """[verdict.floquet] asks for a fabric periodic along its axis and constant across it:
    refused before the run when it is not (a coarse sample; the stage samples finely)."""
    from workbench.continuum.floquet import periodic_profile

    spec = case.model.verdict.floquet
    origin, across = _floquet_frame(case, domain)
    try:
        periodic_profile(fabric, spec.period, spec.axis, origin, across, samples=64)
    except FabricError as exc:
        raise CaseError(str(exc), file=case.file, key="verdict.floquet") from None


def floquet(case: Case, fabric: FabricField, domain: Domain) -> dict:
    """The Floquet–Bloch spectrum of a fabric periodic along one axis ([verdict.floquet],
    docs/theory.md §6): evidence for the reader; it does not set the verdict."""
    from workbench.continuum.floquet import analyse_fabric

    spec = case.model.verdict.floquet
    origin, across = _floquet_frame(case, domain)
    try:
        return analyse_fabric(fabric, spec.period, spec.modes, spec.axis, tuple(spec.bloch),
                              spec.oscillatory_tolerance, origin, across)
    except FabricError as exc:
        raise CaseError(str(exc), file=case.file, key="verdict.floquet") from None


def refuse_ill_posed(case: Case, classification: Classification) -> None:
    """No solve where F is not definite: the clamped problem is ill-posed (§6). The reason is
    the verdict's own (the type certificate's), word for word."""
    from workbench.continuum.verdict import definite_everywhere

    if definite_everywhere(classification):
        return
    raise FabricError(
        f"{case.file}: [solver] refused: {classification.numbers['reasons'][0]} "
        "(docs/theory.md §6); a run reports the verdict")


def problem_parts(loads: CaseLoads, domain: Domain, fabric: FabricField) -> tuple:
    """The right-hand side and the exact solution (or None): the problem's own parts."""
    exact = loads.exact(domain, fabric)
    return loads.rhs(fabric, exact), exact


def solve(case: Case, registry: Registry, problem: Problem, params=None) -> Solution:
    """The continuum solution by the case's backend (holes handled by superposition), with
    the case's [solver] parameters or ``params`` (a behaviour test's finer re-solve), under
    the meshing time and size limits and checked at the contract."""
    from workbench.continuum.holes import solve_with_holes
    from workbench.run.contract import calling, check_solution
    from workbench.services.sizes import mesh_time_limit, solve_size_limit

    solver = case.model.solver
    backend = registry.get("backend", solver.backend)()
    params = params or case.params["solver"]
    name = component("backend", solver.backend)
    with mesh_time_limit(solver.mesh_time_limit, case.file), \
            solve_size_limit(solver.max_unknowns, case.file):
        try:
            solution = calling(name, lambda: solve_with_holes(backend, problem, params))
        except CaseError as exc:
            if exc.file is not None:
                raise
            raise CaseError(exc.detail, file=case.file, key=exc.key) from None
    check_solution(solution, name)
    return solution


def behaviour_media(case: Case, registry: Registry, domain, fabric: FabricField,
                    network=None, packing=None):
    """The continuum solve and the grains' force solve, as the callbacks the behaviour
    tests take (continuum/behaviour.py): each solves the tests' own loads."""
    from workbench.continuum.behaviour import Media
    from workbench.continuum.problem import Problem

    media = Media()
    if case.model.solver is not None:
        def solve_stress(boundary, params=None):
            return solve(case, registry, Problem(domain, fabric, boundary), params)

        media.solve, media.params = solve_stress, case.params["solver"]
    if case.model.packing is not None:
        media.grains = lambda tractions: grain_stress(case, fabric, network, packing, domain,
                                                      tractions)
        media.kernel_width = float(fabric.kernel.width) \
            if isinstance(fabric, GrainFabric) else None
    return media


def _xx_yy_xy(stress_2x2):
    import numpy as np

    def at(points):
        S = stress_2x2(points)
        return np.column_stack([S[:, 0, 0], S[:, 1, 1], S[:, 0, 1]])
    return at


def grain_stress(case: Case, fabric: FabricField, network, packing, domain, tractions: dict):
    """The force solve (§9) under these tractions: σ of the coarse-grained forces, [xx, yy,
    xy], and a summary of the solve."""
    from workbench.grains import forces as dm
    from workbench.grains.cg_stress import CGStress

    if not isinstance(fabric, GrainFabric):
        raise FabricError("behaviour on the grains needs a grain-scale fabric estimator "
                          "(loop or contact): its kernel coarse-grains the grain forces")
    spec = case.model.discrete
    sol = dm.solve_forces(network, domain=domain, mu=packing.mu, tractions=tractions,
                          boundary=spec.boundary if spec else "window",
                          window=spec.load_window if spec else 6)
    summary = {"method": sol.method, "residual": float(sol.residual),
               "isostatic": bool(sol.isostatic), "kernel_width": float(fabric.kernel.width)}
    return _xx_yy_xy(CGStress(sol, fabric.kernel).evaluate), {"force_solve": summary}


def coarse_grained_stress(forces, fabric):
    """The coarse-grained stress of a force solution, [xx, yy, xy] at points."""
    from workbench.grains.cg_stress import CGStress

    return _xx_yy_xy(CGStress(forces, fabric.kernel).evaluate)


def coulomb(fabric: FabricField, packing: Packing, solution: Solution) -> dict | None:
    """The Coulomb inequalities of §8 on the solved stress, for a grain fabric."""
    from workbench.continuum.validity import coulomb_check, coulomb_summary, mohr_coulomb_check

    if not isinstance(fabric, GrainFabric):
        return None
    if packing.mu is None:
        return {"checked": False, "why": "the packing has no friction coefficient mu"}
    q = solution.quadrature()
    check = coulomb_check(q.points, q.stress, fabric.normal_fabric(q.points), packing.mu,
                          q.weights)
    return {"checked": True, **coulomb_summary(check),
            "mohr_coulomb": mohr_coulomb_check(q.points, q.stress, packing.mu, q.weights)}


def grain_forces(case: Case, network: ContactNetwork, packing: Packing, domain: Domain,
                 loads: CaseLoads, window: int | None = None) -> ForceSolution:
    """The grains' contact forces: the packing's own, or solved for the case's loads (§9)
    with the case's load window (or ``window``)."""
    from workbench.grains import forces

    spec = case.model.discrete
    if packing.has_forces and spec.use_file:
        return forces.forces_from_file(network, mu=packing.mu)
    return forces.solve_forces(network, domain=domain, mu=packing.mu, boundary=spec.boundary,
                               window=window or spec.load_window, **loads.grain_loads(domain))


def compare(case: Case, fabric: FabricField, forces: ForceSolution, solution: Solution,
            domain: Domain, registry: Registry | None = None,
            problem: Problem | None = None) -> dict:
    """Continuum σ against the grains' coarse-grained σ with the fabric's kernel, both
    treated alike (§9); with ``registry`` and ``problem``, also against the three baselines
    (uniform, isotropic elasticity, mean fabric: solved with the same backend and loads)."""
    from workbench.continuum.problem import Problem as P
    from workbench.grains.comparison import compare_stress, compare_with_baselines

    if not isinstance(fabric, GrainFabric):
        raise FabricError("[discrete] compare needs a grain-scale fabric estimator (loop or "
                          "contact), whose kernel coarse-grains the discrete stress too")
    spec = case.model.discrete
    points = spec.compare_points
    boot = {"block_widths": spec.bootstrap_block, "replicates": spec.bootstrap_replicates,
            "seed": spec.bootstrap_seed}
    if registry is None or problem is None:
        out = compare_stress(forces, fabric.kernel, solution.stress, domain, points,
                             bootstrap=boot)
    else:
        def solve_with(f):
            return solve(case, registry, P(problem.domain, f, problem.boundary, problem.rhs))

        out = compare_with_baselines(forces, fabric.kernel, solution.stress, fabric, domain,
                                     solve_with, points, bootstrap=boot)
    out["M"] = float(fabric.M)
    return out


def load_window_study(case: Case, fabric: FabricField, network: ContactNetwork,
                      packing: Packing, loads: CaseLoads, forces: ForceSolution,
                      solution: Solution, domain: Domain) -> dict | None:
    """The force solve with each of [discrete] load_windows, compared (§9): the theory's
    error per window and the grain network's Saint-Venant spread."""
    from workbench.grains.comparison import window_study

    spec = case.model.discrete
    if not spec.load_windows or spec.boundary != "window" or (packing.has_forces
                                                               and spec.use_file):
        return None
    sols = {w: forces if w == spec.load_window else
            grain_forces(case, network, packing, domain, loads, window=w)
            for w in spec.load_windows}
    return window_study(sols, fabric.kernel, solution.stress, domain, spec.compare_points)


def area_fraction(packing: Packing) -> float | None:
    """The packing's area fraction: the source's own figure, else Σ π r² over the box."""
    import numpy as np

    phi = packing.provenance.get("area_fraction")
    if phi is None and packing.radii is not None and packing.box is not None:
        b = packing.box
        phi = float(np.pi * np.sum(packing.radii ** 2) / ((b[2] - b[0]) * (b[3] - b[1])))
    return None if phi is None else float(phi)


def sweep_point(case: Case, registry: Registry, context: Context, forces: ForceSolution,
                problem: Problem, M: float) -> dict:
    """Re-estimate the fabric with M grains per neighbourhood, re-solve on the same domain
    and loads, and compare again."""
    from workbench.continuum.problem import Problem as P

    fabric = fabric_with_M(case, registry, context, M)
    solution = solve(case, registry, P(problem.domain, fabric, problem.boundary))
    c = compare(case, fabric, forces, solution, problem.domain)
    keep = ("kernel_width", "sigma_l2_rel", "xx", "yy", "xy", "by_distance_from_boundary")
    return {"M": float(M), **{k: c[k] for k in keep}}


def exact_errors(problem: Problem, solution: Solution) -> dict | None:
    """Relative L2 errors against the exact solution, when there is one."""
    from workbench.continuum.accuracy import l2_errors

    return None if problem.exact is None else l2_errors(problem.exact, solution)

