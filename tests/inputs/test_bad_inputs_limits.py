"""Inputs that only fail deep inside a run unless validation sees them: kinks in formulas the
equation differentiates, fabrics that are not definite, meshing that takes too long. Each is
refused by `stressgeo check` and `stressgeo run` alike, with one message and exit status 2."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from tests.inputs.test_bad_inputs_cli import case_text, cli, refused, write
from workbench import load_case, run_case

UNIFORM = '[loading]\nkind = "uniform"\nstress = { xx = 1.0, yy = 2.0, xy = 0.0 }'


def exact(psi: str) -> str:
    return f'[loading]\nkind = "exact"\npsi = "{psi}"'


def both_refuse(path, *fragments) -> str:
    """check and run refuse with the same single line; that line."""
    line = refused(path, *fragments)
    assert refused(path, *fragments, command="run") == line
    return line


KINK = ("must be 2 times differentiable in the domain, but it has a kink or jump of abs, "
        "sign, heaviside, min or max near ")


@pytest.mark.parametrize("fxx, loading, key, where, derivative", [
    ("1 + 0.1*min(x, y)", UNIFORM, "[fabric] Fxx", "(0.0125, 0.0125)", "d2/dxdx"),
    ("1 + 0.1*abs(x - 0.5)", UNIFORM, "[fabric] Fxx", "(0.5, 0)", "d2/dxdx"),
    ("1 + 0.1*max(x, 1 - y)", UNIFORM, "[fabric] Fxx", "(0.0125, 0.9875)", "d2/dxdx"),
    ("1 + 0.1*heaviside(y - 0.3)", UNIFORM, "[fabric] Fxx", "(1, 0.300781)", "d1/dy"),
    ("1 + 0.1*sign(x - 0.5)", UNIFORM, "[fabric] Fxx", "(0.5, 0)", "d1/dx"),
    ("1 + 0.1*x**2*abs(x - 0.5)", UNIFORM, "[fabric] Fxx", "(0.5, 0)", "d2/dxdx"),  # 0.25 δ
    ("1.0", exact("abs(x - 0.5)*y**2"), "[loading] psi", "(0.5, 0)", "d2/dxdx"),
    ("1 + 0.1*x", exact("max(x, y)**3"), "[loading] psi", "(0.0125, 0.0125)", "d2/dxdx"),
])
def test_kinks_are_refused_by_check_and_run(tmp_path, fxx, loading, key, where, derivative):
    p = write(tmp_path, case_text(fxx=f'"{fxx}"', loading=loading))
    formula = fxx if key == "[fabric] Fxx" else loading.split('"')[-2]
    line = both_refuse(p)
    assert line == (f"error: {p}: {key}: {formula!r} {KINK}(x, y) = {where} (its derivative "
                    f"{derivative} has a delta there); use a smooth formula")
    assert not (tmp_path / "out").exists()   # refused before anything ran


@pytest.mark.parametrize("fxx, loading", [
    ("1 + 0.1*max(x, 2)", UNIFORM),           # the kink lies outside the domain: F = 1.2
    ("1 + 0.1*abs(x + 1)", UNIFORM),          # F = 1.1 + 0.1 x
    ("1 + 0.1*abs(x - 0.5)**2", UNIFORM),     # abs(u)**2 = u**2 is smooth
    ("1 + 0.1*abs(x - 0.5)**3", UNIFORM),     # twice differentiable: 6 u² δ(u) is zero
    ("1 + 0.1*abs(x*x + y*y - 0.25)**3", UNIFORM),   # ... along a circle too
    ("1.0", exact("abs(x + 1)*y**2")),        # ψ = (x + 1) y² in the domain
])
def test_switches_that_are_smooth_in_the_domain_run(tmp_path, fxx, loading):
    p = write(tmp_path, case_text(fxx=f'"{fxx}"', loading=loading))
    assert cli("check", p)[0] == 0
    status, _, err = cli("run", p)
    assert status == 0, err
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    if rep.get("errors"):   # an exact solution: uniform stress, or ψ quadratic in y
        assert rep["errors"]["sigma_l2_rel"] < 1e-8


@pytest.mark.parametrize("fxx, kind, fragment", [
    ("-1.0", "mixed", "negative eigenvalue on 100% of the domain"),
    ("x - 0.05", "mixed", "negative eigenvalue on 5% of the domain"),   # x < 0.05 of [0, 1]
    ("1e-12", "degenerate", "≤ 1e-09 on 100% of the domain"),
])
def test_check_refuses_a_solve_on_a_fabric_that_is_not_definite(tmp_path, fxx, kind, fragment):
    """The message of `check` is the one `run` gives after reporting the verdict."""
    p = write(tmp_path, case_text(fxx=f'"{fxx}"').replace("[case]", "[verdict]\n"
                                                          "grid_points = 40\n[case]"))
    line = refused(p, f"[solver] refused: type {kind}", fragment)
    assert refused(p, command="run") == line
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    assert rep["verdict"] == kind and rep["stage"] == "solve" and rep["exit_code"] == 2
    assert rep["classification"]["reasons"][0] in line   # the verdict's reason, verbatim
    # without a solve there is nothing to refuse: the verdict is the answer
    q = write(tmp_path, case_text(fxx=f'"{fxx}"').split("[solver]")[0], "verdict.toml")
    assert cli("check", q)[0] == 0


def test_a_fabric_degenerate_only_on_the_boundary_is_refused_by_check_too(tmp_path):
    """atan2(y, y) is π/4 inside the unit square and 0 on its side y = 0: the verdict's cell
    centres never see it, its boundary samples do (found by the fuzz test): the type is
    degenerate on that side, and the refusal says so."""
    p = write(tmp_path, case_text(fxx='"atan2(y, y)"'))
    line = both_refuse(p)
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    ps = rep["classification"]["principal_symbol"]
    assert rep["verdict"] == ps["type"] == "degenerate"
    assert ps["min_eigenvalue_ratio"] == 0.0 and ps["min_point"][1] == 0.0
    assert ps["where"]["bbox"][1] == ps["where"]["bbox"][3] == 0.0     # the side y = 0
    assert line == (f"error: {p}: [solver] refused: {rep['classification']['reasons'][0]} "
                    "(docs/theory.md §6); a run reports the verdict")


@pytest.mark.parametrize("loading, fxx, key, fragment", [
    (exact("-(x*1e300)"), "1.0", "[loading] psi",
     "'-(x*1e300)' is too large (-1.25e+298; at most 1e+100 in magnitude) at (x, y) = "
     "(0.0125, 0.0125)"),
    (UNIFORM, "1e200*(1 + x)", "[fabric] Fxx", "is too large (1.012e+200; at most 1e+100"),
])
def test_values_too_large_to_square_are_refused(tmp_path, loading, fxx, key, fragment):
    """ψ = -1e300 x is finite, but the solve squares it: the run reported σ ~ 1e287 against an
    exact 0, with NaN errors (found by the fuzz test)."""
    both_refuse(write(tmp_path, case_text(fxx=f'"{fxx}"', loading=loading)), key, fragment)


def test_the_fabric_is_sampled_once_for_validation_and_verdict(tmp_path, monkeypatch):
    """Validation's finite check, the definiteness test and the verdict share one
    evaluation of an analytic fabric on the sample points."""
    from workbench.case import values

    calls = []
    sample = values.sample_fabric
    monkeypatch.setattr(values, "sample_fabric", lambda f, pts: calls.append(len(pts))
                        or sample(f, pts))
    case = load_case(write(tmp_path, case_text(fxx='"1 + 0.2*x*y"')))
    res = run_case(case, write=False, cache=False)
    assert res.ok and res.classification.verdict == "elliptic"
    assert len(calls) == 1


# -- the meshing time limit ------------------------------------------------------------------

def test_work_past_the_limit_is_stopped_and_named():
    import os
    import time

    from workbench.errors import CaseError, SolverError
    from workbench.services.sizes import mesh_time_limit, within_mesh_time_limit

    parent = os.getpid()
    assert within_mesh_time_limit(os.getpid) == parent   # no limit set: in this process
    with mesh_time_limit(0.3, "c.toml"):
        assert within_mesh_time_limit(os.getpid) != parent   # a child did the work
        t0 = time.perf_counter()
        with pytest.raises(CaseError) as info:
            within_mesh_time_limit(lambda: time.sleep(30))
        assert time.perf_counter() - t0 < 5
        assert str(info.value) == ("c.toml: [solver] mesh_time_limit: meshing the domain took "
                                   "longer than 0.3 s and was stopped; use a coarser h (or "
                                   "fewer refine points), or raise mesh_time_limit")

        def fails():
            raise SolverError("mfem: no triangles")

        with pytest.raises(SolverError, match="no triangles"):   # the child's error, here
            within_mesh_time_limit(fails)


@pytest.mark.requires("mfem", "gmsh")
def test_meshing_longer_than_mesh_time_limit_is_refused(tmp_path):
    """A disk at h = 0.015 has about 33000 triangles (about 0.5 s of gmsh): a limit of 0.01 s
    stops it; the report is written, the run exits 2."""
    disk = 'shape = "disk"\ncenter = [0.0, 0.0]\nradius = 1.0'
    text = case_text(domain=disk, backend="mfem", h=0.015).replace(
        "h = 0.015", "h = 0.015\norder = 2\nmesh_time_limit = 0.01")
    p = write(tmp_path, text)
    assert cli("check", p)[0] == 0   # how long gmsh takes is known only by meshing
    line = refused(p, command="run")
    assert line == (f"error: {p}: [solver] mesh_time_limit: meshing the domain took longer "
                    "than 0.01 s and was stopped; use a coarser h (or fewer refine points), "
                    "or raise mesh_time_limit")
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    assert rep["status"] == "failed" and rep["stage"] == "solve" and rep["exit_code"] == 2
    assert rep["verdict"] == "elliptic"
    p.write_text(text.replace("mesh_time_limit = 0.01", "mesh_time_limit = 60.0")
                 .replace("h = 0.015", "h = 0.2").replace(disk, 'shape = "rectangle"\n'
                                                        'bounds = [0.0, 0.0, 1.0, 1.0]'))
    assert cli("run", p)[0] == 0   # a small mesh, made in this process
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    assert rep["errors"]["sigma_l2_rel"] < 1e-8   # uniform stress: ψ quadratic, exact for p = 2


@pytest.mark.parametrize("backend", ["fd", pytest.param("mfem", marks=pytest.mark.requires(
    "mfem", "gmsh"))])
def test_a_residual_that_overflowed_is_a_solver_error(backend):
    """Past validation (a Runner used directly), ψ ~ 1e300 overflows the residual's norms to
    NaN; the backend must not call that converged (fd returned σ ~ 1e290 as a success)."""
    from tests.conftest import read_case
    from workbench.errors import SolverError
    from workbench.run.runner import Runner

    case = read_case("aniso-mms.toml")
    case["loading"] = {"kind": "exact", "psi": "1e300*(x**2 + y**2)"}
    case["solver"] = {"backend": backend, "h": 0.1, **({"order": 2} if backend == "mfem"
                                                       else {})}
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = Runner(load_case(case), cache=False).run(write=False)
    assert isinstance(res.error, SolverError) and "residual" in str(res.error)
    assert res.error.exit_code == 1 and res.solution is None


@pytest.mark.requires("gmsh")
def test_a_domain_script_that_runs_too_long_is_stopped_by_check(tmp_path):
    """A .geo script the allow-list accepts can still be slow (a union of 3000 OpenCASCADE
    disks): reading it runs under the same limit, before the symbolic budget, so check
    names the script and the key, exit 2."""
    script = tmp_path / "slow.geo"
    script.write_text('SetFactory("OpenCASCADE");\nFor i In {1:3000}\n'
                      "  Disk(i) = {0.001*i, 0.0007*i, 0, 0.05};\nEndFor\n"
                      "BooleanUnion{ Surface{1}; Delete; }{ Surface{2:3000}; Delete; }\n")
    text = case_text(domain='shape = "file"\nfile = "slow.geo"', backend="mfem", h=0.25)
    p = write(tmp_path, text.replace("h = 0.25", "h = 0.25\nmesh_time_limit = 0.5"))
    line = refused(p)
    assert line == (f"error: {p}: [solver] mesh_time_limit: reading the domain script "
                    f"{str(script)!r} took longer than 0.5 s and was stopped; simplify the "
                    "script (its loops, its mesh sizes), or raise mesh_time_limit")
