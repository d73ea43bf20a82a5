"""Property-based tests (Hypothesis), continued: gmsh domain scripts, mesh files, sweep files
and what plugins return. Scripts are generated from geometry and acting statements (the
allow-list accepts nothing that could act), a square's .msh and a sweep file are mutated
(exit 0 or 2, one clean line), and fabric samples and solutions are generated for the plugin
contract (accepted exactly when of the declared shapes, finite and symmetric)."""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("hypothesis", reason="the fuzz tests need hypothesis (the test extra)")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from tests.inputs.test_fuzz_inputs import (  # noqa: E402
    BASE_CASES,
    _clean,
    _cli,
    byte_ops,
    mutate_bytes,
    mutate_tokens,
)

GEO_STATEMENTS = [
    "Point(1) = {0, 0, 0, lc};", "Point(2) = {1, 0, 0, lc};", "Point(3) = {1, 1, 0, lc};",
    "Line(1) = {1, 2};", "Line(2) = {2, 3};", "Line(3) = {3, 1};", "lc = 0.1;", "lc = 1e-9;",
    "Curve Loop(1) = {1, 2, 3};", "Plane Surface(1) = {1};", 'Physical Curve("top") = {2};',
    "For i In {1:3}", "EndFor", "If (lc > 0)", "EndIf", "Else", "n = 5;", "For (1:n)",
    "x[] = {1:4};", "Mesh.MeshSizeMax = 0.2;", "Geometry.Tolerance = 1e-6;",
    'SystemCall "touch PWNED";', 'Include "x.geo";', "While (1)", "Mesh 2;",
    'Printf("a") > "PWNED";', 'OnelabRun("a", "touch PWNED");', "Exit;", "General.Terminal = 1;",
    "x = {1:1e9};", "For i In {1:1e9}", "/*", "*/", "//", '"', "{", "}", ";", "(", ")",
    "Macro M", "Return", "Call M;", "Delete { Point{1}; }", "a~{1} = 2;", "p = newp;",
]
FORBIDDEN_IN_GEO = re.compile(r"\b(SystemCall|Include|OnelabRun|While|Exit|Macro|Call|"
                              r"General)\b|^\s*Mesh\s+\d|>\s*\"")


def _geo_script(picks) -> str:
    return "\n".join(GEO_STATEMENTS[k % len(GEO_STATEMENTS)] for k in picks) + "\n"


@settings(max_examples=300, deadline=None, derandomize=True, database=None)
@given(st.lists(st.integers(0, 10**6), max_size=25))
def test_generated_geo_scripts_are_checked_or_refused(picks):
    """The allow-list answers every script with acceptance or one CaseError naming the file
    and a line, and accepts nothing that could act (a command or a file write outside a
    comment or a string)."""
    from stressgeo_plugins.meshing.geo_script import check_script

    from workbench.errors import CaseError

    text = _geo_script(picks)
    try:
        check_script(text, Path("d.geo"))
    except CaseError as exc:
        assert "the domain script 'd.geo'" in str(exc) and exc.key == "domain.file"
        return
    code = re.sub(r'//[^\n]*|/\*.*?\*/|"(?:[^"\\\n]|\\.)*"', " ", text, flags=re.S)
    assert not FORBIDDEN_IN_GEO.search(code), text


@pytest.mark.requires("gmsh", "mfem")
@settings(max_examples=8, deadline=None, derandomize=True, database=None)
@given(st.lists(st.integers(0, 10**6), min_size=1, max_size=12))
def test_generated_geo_domains_through_check(picks):
    """A script ahead of a closed triangle, through `stressgeo check`: exit 0 or 2, one clean
    line, and nothing run (no PWNED file)."""
    text = (_geo_script(picks) + "lc = 0.2;\nPoint(91) = {0,0,0,lc};\nPoint(92) = {1,0,0,lc};\n"
            "Point(93) = {1,1,0,lc};\nLine(91) = {91,92};\nLine(92) = {92,93};\n"
            "Line(93) = {93,91};\n")
    case = BASE_CASES[0].replace('shape = "rectangle"\nbounds = [0.0, 0.0, 1.0, 1.0]',
                                 'shape = "file"\nfile = "d.geo"').replace(
        'backend = "fd"\nh = 0.2', 'backend = "mfem"\nh = 0.25\nmesh_time_limit = 20.0')
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "d.geo").write_text(text)
        (Path(tmp) / "case.toml").write_text(case)
        code, err, seconds = _cli("check", Path(tmp) / "case.toml")
        assert not (Path(tmp) / "PWNED").exists() and not Path("PWNED").exists()
    assert code in (0, 2), err
    _clean(code, err, seconds)


def _small_msh() -> bytes:
    import meshio

    pts = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    mesh = meshio.Mesh(pts, [("triangle", np.array([[0, 1, 2], [0, 2, 3]]))])
    with tempfile.TemporaryDirectory() as tmp:
        meshio.write(Path(tmp) / "m.msh", mesh, file_format="gmsh22", binary=False)
        return (Path(tmp) / "m.msh").read_bytes()


@pytest.mark.requires("meshio")
@settings(max_examples=25, deadline=None, derandomize=True, database=None)
@given(byte_ops)
def test_mutated_mesh_files(ops):
    """A square's .msh, mutated byte-wise, as a domain file: `check` exits 0 or 2 cleanly."""
    case = BASE_CASES[0].replace('shape = "rectangle"\nbounds = [0.0, 0.0, 1.0, 1.0]',
                                 'shape = "file"\nfile = "m.msh"').replace(
        'backend = "fd"', 'backend = "mfem"')
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "m.msh").write_bytes(mutate_bytes(_small_msh(), ops))
        (Path(tmp) / "case.toml").write_text(case)
        code, err, seconds = _cli("check", Path(tmp) / "case.toml")
    assert code in (0, 2), err
    _clean(code, err, seconds)


SWEEP = '[sweep]\nbase = "base.toml"\nmode = "product"\nworkers = 1\n"solver.h" = [0.2, 0.25]\n'
SWEEP_NASTY = ['"zip"', "1000000", "0", "-1", "[]", "[0.2, 0.2]", "[" + "0.1, " * 50 + "0.2]",
               '"nope.toml"', '"../base.toml"', "true", "nan", '"solver.h.x"', '"fabric.Fxx"',
               '["log(x)"]', "{}", "[sweep]", '"verdict.grid_points"', "[1e9]", '"é"']


@settings(max_examples=40, deadline=None, derandomize=True, database=None)
@given(st.lists(st.tuples(st.sampled_from(["value", "replace", "delete", "insert"]),
                          st.integers(0, 10**6), st.sampled_from(SWEEP_NASTY)),
                min_size=1, max_size=3))
def test_mutated_sweep_files(ops):
    """A sweep file mutated token-wise: `sweep --check` exits 0 or 2 with one clean line, and
    never starts more processes than cores (workers are bounded before use)."""
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "base.toml").write_text(BASE_CASES[0])
        (Path(tmp) / "s.toml").write_bytes(mutate_tokens(SWEEP, ops).encode("utf-8",
                                                                           "surrogatepass"))
        code, err, seconds = _cli("sweep", "--check", Path(tmp) / "s.toml")
    assert code in (0, 2), err
    _clean(code, err, seconds)


_floats = st.one_of(st.floats(-10, 10), st.sampled_from([np.nan, np.inf, -np.inf, 0.0]))


@settings(max_examples=150, deadline=None, derandomize=True, database=None)
@given(st.integers(1, 6), st.sampled_from([(2, 2), (2,), (3, 3), (2, 2)]),
       st.lists(_floats, min_size=4, max_size=4), st.floats(0, 1))
def test_plugin_fabric_samples_at_the_contract(n, shape, entries, skew):
    """What a fabric estimator returns passes the contract exactly when it has the shapes a
    FabricSample declares and is symmetric; a failure is a PluginError naming the plugin."""
    from workbench.continuum.fabric import FabricSample
    from workbench.errors import PluginError
    from workbench.run.contract import check_fabric_sample

    base = np.resize(np.asarray(entries, dtype=float), shape)
    F = np.broadcast_to(base, (n, *shape)).copy()
    if shape == (2, 2):
        F[:, 1, 0] = F[:, 0, 1] + skew
    sample = FabricSample(F, np.zeros((n, 2)), np.zeros((n, 2, 2)))
    with np.errstate(invalid="ignore"):
        finite = F[np.isfinite(F)]
        scale = float(np.abs(finite).max()) if finite.size else 0.0
        gap = float(np.nan_to_num(np.abs(F[:, 0, 1] - F[:, 1, 0])).max()) \
            if shape == (2, 2) else 0.0
    good = shape == (2, 2) and not (scale > 0 and gap > 1e-9 * scale)
    try:
        check_fabric_sample(sample, n, "fabric estimator 'fuzz'")
    except PluginError as exc:
        assert not good and "fabric estimator 'fuzz'" in str(exc)
    else:
        assert good


@settings(max_examples=150, deadline=None, derandomize=True, database=None)
@given(_floats, st.integers(-2, 5), st.integers(1, 5), st.sampled_from([3, 2, 4]), _floats)
def test_plugin_solutions_at_the_contract(residual, dofs, n, width, value):
    """A backend's solution passes exactly when its residual is finite and ≥ 0, its unknowns
    positive and its quadrature values finite of the declared shapes."""
    from workbench.continuum.solution import QuadratureSample, Solution
    from workbench.errors import PluginError
    from workbench.run.contract import check_solution

    q = QuadratureSample(np.zeros((n, 2)), np.ones(n), np.zeros(n), np.full((n, width), value))

    class Fuzzed(Solution):
        def psi(self, points):
            return np.zeros(len(points))

        def stress(self, points):
            return np.zeros((len(points), 3))

        def quadrature(self):
            return q

        def sample_mesh(self):   # pragma: no cover - not read by the contract
            raise NotImplementedError

    good = np.isfinite(residual) and residual >= 0 and dofs >= 1 and width == 3 and \
        np.isfinite(value)
    try:
        check_solution(Fuzzed("fuzz", dofs, residual), "backend 'fuzz'")
    except PluginError as exc:
        assert not good and "backend 'fuzz'" in str(exc)
    else:
        assert good
