"""Every bad input answered with one message naming the file and the key, exit status 2 (1 for
a failed computation), no traceback unless --debug; checked through `stressgeo` itself."""

from __future__ import annotations

import contextlib
import io
import json
import os
from pathlib import Path

import pytest

from workbench.cli.main import main

CASE = """[case]
name = "small"
[domain]
{domain}
[fabric]
estimator = "expression"
Fxx = {fxx}
Fyy = "1.0"
{loading}
[solver]
backend = "{backend}"
h = {h}
[output]
dir = "out"
formats = {formats}
"""
RECT = 'shape = "rectangle"\nbounds = [0.0, 0.0, 1.0, 1.0]'
UNIFORM = '[loading]\nkind = "uniform"\nstress = { xx = 1.0, yy = 2.0, xy = 0.0 }'


def case_text(domain=RECT, fxx='"1.0"', loading=UNIFORM, backend="fd", h=0.25,
              formats='["json"]') -> str:
    return CASE.format(domain=domain, fxx=fxx, loading=loading, backend=backend, h=h,
                       formats=formats)


def cli(*argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


def refused(path: Path, *fragments: str, code: int = 2, command: str = "check") -> str:
    """Run check (or run) and assert exit status, one error line, the fragments in it."""
    status, _, err = cli(command, path)
    assert status == code, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for f in fragments:
        assert f in lines[0], lines[0]
    return lines[0]


def write(tmp_path: Path, text: str | bytes, name: str = "case.toml") -> Path:
    p = tmp_path / name
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    return p


# -- encodings and special files ----------------------------------------------------------

def test_utf8_bom_is_accepted(tmp_path):
    p = write(tmp_path, b"\xef\xbb\xbf" + case_text().encode())
    assert cli("check", p)[0] == 0


@pytest.mark.parametrize("data, fragment", [
    (case_text().encode("utf-16"), "UTF-16 encoded; save it as UTF-8"),
    (("# caf\xe9\n" + case_text()).encode("latin-1"), "line 1, column 6: byte 0xe9 is not UTF-8"),
    (bytes(range(256)) * 4, "is a binary file"),
    (b"   \n", "the case file is empty"),
])
def test_encodings(tmp_path, data, fragment):
    refused(write(tmp_path, data), str(tmp_path / "case.toml"), fragment)


def test_special_case_files(tmp_path):
    refused(Path("/dev/null"), "/dev/null", "is a device, not a regular case file")
    refused(tmp_path, "is a folder, expected a case file")
    refused(tmp_path / "nope.toml", "no such case file")


# -- expressions ----------------------------------------------------------------------------

@pytest.mark.parametrize("fxx, fragments", [
    ('"' + "+".join(["x"] * 16001) + '"', ["[fabric] Fxx", "longer than MAX_LENGTH = 32,000 "
                                         "characters", "(32001 characters)"]),
    ('"' + "+".join("(" + "+".join(["x*y"] * 1000) + ")" for _ in range(6)) + '"',
     ["[fabric] Fxx", "more than MAX_NODES = 40,000 syntax-tree nodes"]),
    ('"' + "sin(" * 12 + "x" + ")" * 12 + '"', ["[fabric] Fxx", "more than 8 nested function"]),
    ('"9**9**9**9"', ["[fabric] Fxx", "'9 ** 9 ** 9' is too large", "10^3.7e+08"]),
    ('"x**(10**10)"', ["[fabric] Fxx", "exponent 1e+10", "at most 1000"]),
    ('"1' + "0" * 400 + '"', ["[fabric] Fxx", "a number is too large"]),
    ('"0/0"', ["[fabric] Fxx", "not finite"]),
    ("nan", ["[fabric] Fxx", "expected a finite number"]),
    ('"sqrt(x - 2)"', ["[fabric] Fxx", "'sqrt(x - 2)' is NaN at (x, y) = ("]),
    ('"log(x)"', ["[fabric] Fxx", "'log(x)' is infinite (-inf) at (x, y) = (0, 0)"]),
    ('"1/(x - 0.5)**2"', ["[fabric] Fxx", "is infinite (inf) at (x, y) = (0.5, "]),
    ('"(-8)**(1/3)"', ["[fabric] Fxx", "is complex ("]),
    ('"sqrt(x)"', ["[fabric]: the divergence of the fabric", "twice differentiable"]),
])
def test_expression_limits_and_values(tmp_path, fxx, fragments):
    refused(write(tmp_path, case_text(fxx=fxx)), *fragments)


def test_symbolic_work_has_a_time_budget():
    from workbench.errors import ExpressionError
    from workbench.fields.expressions import symbolic_budget

    with pytest.raises(ExpressionError, match="took longer than 0.2 s"):
        with symbolic_budget("expression 'x'", 0.2):
            while True:
                pass


@pytest.mark.parametrize("loading, fragments", [
    ('[loading]\nkind = "exact"\npsi = "sqrt(x - 3)"', ["[loading] psi", "is NaN at"]),
    ('[loading]\nkind = "exact"\npsi = "x**2"\nrhs = "log(x - 0.5)"',
     ["[loading] rhs", "is NaN at"]),
    ('[loading]\nkind = "exact"\npsi = "x**1.5"',
     ["[loading] psi", "psi_xx", "is infinite"]),
    ('[loading]\nkind = "traction"\n[loading.top]\nty = "1/(x - 0.3)"\n[loading.bottom]\n'
     'ty = "-1/(x - 0.3)"', ["[loading.top] ty", "cannot be integrated along part 'top'",
                             "singular near (x, y) = (0.29"]),
    ('[loading]\nkind = "traction"\n[loading.top]\nty = "log(x)"\n[loading.bottom]\n'
     'ty = "-log(x)"', ["[loading.top] ty", "is infinite (-inf) at (x, y) = (0, 1)"]),
    ('[loading]\nkind = "uniform"\nstress = { xx = 1.0, yy = 2.0 }',
     ["[loading.stress] xy: missing required key"]),
    ('[loading]\nkind = "uniform"\nstress = { xx = inf, yy = 2.0, xy = 0.0 }',
     ["[loading.stress] xx: Input should be a finite number"]),
])
def test_load_values(tmp_path, loading, fragments):
    refused(write(tmp_path, case_text(loading=loading)), *fragments)


# -- numbers, geometry, sizes ----------------------------------------------------------------

@pytest.mark.parametrize("kw, fragments", [
    ({"domain": 'shape = "rectangle"\nbounds = [0.0, 0.0, nan, 1.0]'},
     ["[domain] bounds[2]: Input should be a finite number"]),
    ({"h": "inf"}, ["[solver] h: Input should be a finite number"]),
    ({"h": 2.0}, ["[solver] h", "h = 2 is coarser than the domain (its shorter side is 1)"]),
    ({"h": 1e-4}, ["[solver]", "about 1e+08 unknowns, more than max_unknowns = 2e+06"]),
    ({"domain": 'shape = "polygon"\nvertices = [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]',
      "backend": "mfem"}, ["[domain]", "edge 0", "crosses edge 2", "must not intersect"]),
    ({"domain": 'shape = "polygon"\nvertices = [[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]',
      "backend": "mfem"}, ["[domain]", "vertex 2 [1.0, 0.0] repeats vertex 1"]),
    ({"domain": 'shape = "polygon"\nvertices = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]',
      "backend": "mfem"}, ["[domain]", "zero area (its vertices lie on one line)"]),
    ({"domain": 'shape = "polygon"\nvertices = [[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [0.0, 1.0]]',
      "backend": "mfem"}, ["[domain]", "vertex 1 [0.5, 0.0] lies on the line", "collinear"]),
])
def test_numbers_geometry_sizes(tmp_path, kw, fragments):
    refused(write(tmp_path, case_text(**kw)), *fragments)


def test_max_unknowns_is_a_case_key(tmp_path):
    text = case_text(h=0.05).replace('h = 0.05', 'h = 0.05\nmax_unknowns = 100')
    refused(write(tmp_path, text), "about 529 unknowns, more than max_unknowns = 100")


def test_synthetic_packing_size_is_checked(tmp_path):
    text = ('[packing]\nsource = "synthetic"\nsize = [100000.0, 100000.0]\n[fabric]\n'
            'estimator = "loop"\nM = 10.0\n[domain]\nshape = "packing"\n')
    refused(write(tmp_path, text), "[packing] size asks for about 7.81e+09 grains",
            "more than the 5e+06")


GEO_CLOSED = ("Point(1) = {0,0,0};\nPoint(2) = {1,0,0};\nPoint(3) = {1,1,0};\n"
              "Line(1) = {1,2};\nLine(2) = {2,3};\nLine(3) = {3,1};\n")


@pytest.mark.parametrize("name, content, fragments", [
    ("bad.geo", "Point(1) = {0,0,0};\nLine(1) = {1,2;\n", ["bad.geo', line 2", "not closed"]),
    ("bad2.geo", "Point(1) = {0,0,0};\nLine(1) = {1,2,};\n", ["gmsh rejects the script"]),
    ("open.geo", GEO_CLOSED.replace("Line(3) = {3,1};\n", ""),
     ["the boundary is not a set of closed curves", "ends a boundary curve"]),
    ("empty.geo", "// nothing\n", ["defines no curves"]),
    ("junk.msh", "hello\nworld\n", ["meshio cannot read the domain file", "junk.msh"]),
    ("folder.msh", None, ["is a folder, expected a mesh file"]),
])
@pytest.mark.requires("mfem", "gmsh")
def test_domain_files(tmp_path, name, content, fragments):
    if content is None:
        (tmp_path / name).mkdir()
    else:
        (tmp_path / name).write_text(content)
    domain = f'shape = "file"\nfile = "{name}"'
    refused(write(tmp_path, case_text(domain=domain, backend="mfem")), "[domain] file",
            *fragments)


@pytest.mark.requires("mfem", "gmsh")
def test_closed_geo_domain_is_accepted(tmp_path):
    (tmp_path / "tri.geo").write_text(GEO_CLOSED)
    text = case_text(domain='shape = "file"\nfile = "tri.geo"', backend="mfem", h=0.2)
    assert cli("check", write(tmp_path, text))[0] == 0


# -- packing files ----------------------------------------------------------------------------

ATOMS = ("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS pp ff pp\n0 4\n0 4\n"
         "-0.5 0.5\nITEM: ATOMS id type x y z radius\n{rows}")


@pytest.mark.parametrize("content, fragments", [
    (None, ["[packing] atoms", "is a folder, expected a packing file"]),
    ("/dev/null", ["[packing] atoms", "'/dev/null' is not a regular file (a device"]),
    (ATOMS.format(n=2, rows="1e30 1 1 1 0 0.5\n2 1 2 1 0 0.5\n"),
     ["line 10", "must hold integer ids (below 2^53", "1e+30"]),
    (ATOMS.format(n=2, rows="1 1 1 1 0 0.5\n1 1 2 1 0 0.5\n"), ["atom id 1 appears twice"]),
    (ATOMS.format(n=2, rows="1 1 1 1 0 0.5\n2 1 abc 1 0 0.5\n"), ["line 11", "'abc'"]),
    (ATOMS.format(n=0, rows=""), ["none of the 1 frames has atoms"]),
    (ATOMS.format(n=3, rows="1 1 1 1 0 0.5\n2 1 2 1 0 0.5\n"), ["pack.atoms"]),
    ("", ["empty file"]),
])
def test_packing_files(tmp_path, content, fragments):
    atoms = tmp_path / "pack.atoms"
    if content is None:
        atoms.mkdir()
        where = "pack.atoms"
    elif content == "/dev/null":
        where = "/dev/null"
    else:
        atoms.write_text(content)
        where = "pack.atoms"
    text = (f'[packing]\nsource = "lammps-dump"\natoms = "{where}"\n[fabric]\n'
            'estimator = "loop"\nM = 10.0\n[domain]\nshape = "packing"\n')
    line = refused(write(tmp_path, text), *fragments)
    assert str(tmp_path / "case.toml") in line or "pack.atoms" in line


# -- the error path: report.json, exit status, --debug ----------------------------------------

def test_failed_stage_leaves_a_complete_report_and_exit_1(tmp_path, monkeypatch):
    from stressgeo_plugins.backends import fd

    def broken(self, problem, params):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(fd.FiniteDifferenceBackend, "solve", broken)
    p = write(tmp_path, case_text())
    status, _, err = cli("run", p)
    assert status == 1 and "Traceback" not in err
    assert "stage 'solve' failed: ZeroDivisionError: division by zero" in err
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    assert rep["status"] == "failed" and rep["stage"] == "solve"
    assert rep["exit_code"] == 1 and rep["error_type"] == "ComputationError"
    assert "ZeroDivisionError" in rep["error"] and rep["verdict"] == "elliptic"
    status, _, err = cli("run", p, "--debug")
    assert status == 1 and "Traceback" in err and "ZeroDivisionError" in err


def test_input_failure_in_a_stage_exits_2_with_report(tmp_path):
    loading = ('[loading]\nkind = "traction"\n[loading.top]\nty = 1.0')
    p = write(tmp_path, case_text(loading=loading))
    line = refused(p, "net force", command="run")
    assert str(p) in line
    assert not (tmp_path / "out").exists()  # refused by validation: nothing was computed


def test_reporter_failure_is_reported(tmp_path, monkeypatch):
    from stressgeo_plugins.reporters import vtu_report

    def broken(self, result, outdir, params):
        raise OSError("disk full")

    monkeypatch.setattr(vtu_report.VTUReporter, "write", broken)
    status, _, err = cli("run", write(tmp_path, case_text(formats='["json", "vtu"]')))
    assert status == 1 and "stage 'report:vtu' failed: OSError: disk full" in err
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    assert rep["status"] == "failed" and rep["stage"] == "report:vtu"
    assert rep["files"] == ["report.json"]
    assert sorted(os.listdir(tmp_path / "out")) == ["report.json"]


# -- outputs -----------------------------------------------------------------------------------

def test_output_folder_problems_before_computing(tmp_path):
    p = write(tmp_path, case_text())
    (tmp_path / "afile").write_text("x")
    for out, fragment in [(tmp_path / "afile", "is a file, not a folder"),
                          (Path("/proc/stressgeo-out"), "cannot be created or replaced"),
                          (tmp_path, "holds files that are not from a stressgeo run")]:
        status, _, err = cli("run", p, "--out", out)
        assert status == 2 and fragment in err and "(--out)" in err, err
    (tmp_path / "rep" / "report.json").mkdir(parents=True)
    status, _, err = cli("run", p, "--out", tmp_path / "rep")
    assert status == 2 and "report.json in it is not a file" in err


def test_case_name_cannot_leave_the_output_folder(tmp_path):
    text = case_text().replace('name = "small"', 'name = "../../escape"')
    refused(write(tmp_path, text), "[case] name", "is not a plain name")


def test_run_replaces_previous_files_as_a_set_with_normal_modes(tmp_path):
    old = os.umask(0o022)
    try:
        p = write(tmp_path, case_text(formats='["json", "vtu"]'))
        assert cli("run", p)[0] == 0
        out = tmp_path / "out"
        assert sorted(os.listdir(out)) == ["report.json", "solution.vtu"]
        assert {oct(os.stat(out / f).st_mode & 0o777) for f in os.listdir(out)} == {"0o644"}
        assert oct(os.stat(out).st_mode & 0o777) == "0o755"
        # the same case made to fail at the solve: no stale solution.vtu beside its report
        p.write_text(case_text(fxx='"-1.0"'))
        status, _, err = cli("run", p)
        assert status == 2 and "[solver] refused: type mixed: F has a negative eigenvalue on " \
            "100% of the domain" in err
        assert sorted(os.listdir(out)) == ["report.json"]
        rep = json.loads((out / "report.json").read_text())
        assert rep["status"] == "failed" and rep["stage"] == "solve"
        assert rep["verdict"] == "mixed" and rep["exit_code"] == 2
        assert rep["classification"]["reasons"][0] in rep["error"]
        assert not [f for f in os.listdir(tmp_path) if f.startswith(".")]  # no staging left
    finally:
        os.umask(old)
