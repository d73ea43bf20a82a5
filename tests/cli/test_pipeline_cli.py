"""The pipeline's stage skipping, failure reports and the command line."""

import json
import os
import subprocess
import sys

import pytest

from tests.conftest import CASES, read_case, requires_for
from workbench.cli.main import main

HEAVY = ("mfem", "gmsh", "matplotlib", "jinja2", "selenium", "pyvista", "vtk")


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "workbench.cli.main", *args], capture_output=True,
                          text=True, cwd=cwd)


def test_json_only_run_never_imports_heavy_libraries(tmp_path):
    code = (
        "import sys, json\n"
        "from workbench import run_case\n"
        f"res = run_case({str(CASES / 'aniso-mms.toml')!r}, out={str(tmp_path)!r})\n"
        "assert res.ok\n"
        f"print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in {HEAVY!r})))\n"
    )
    # aniso-mms asks for json and vtu; vtu needs meshio only
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []
    assert (tmp_path / "report.json").exists() and (tmp_path / "solution.vtu").exists()


def test_verdict_only_case_stops_after_verdict(tmp_path):
    assert main(["run", str(CASES / "verdict-homogeneous.toml"), "--out", str(tmp_path)]) == 0
    rep = json.loads((tmp_path / "report.json").read_text())
    assert set(rep["stages"]) == {"validate", "domain", "fabric", "verdict", "fabric summary"}
    assert rep["verdict"] == "elliptic" and "solver" not in rep


def test_report_fields_and_stage_seconds(tmp_path):
    assert main(["run", str(CASES / "aniso-mms.toml"), "--out", str(tmp_path)]) == 0
    rep = json.loads((tmp_path / "report.json").read_text())
    assert rep["status"] == "ok" and rep["verdict"] == "elliptic"
    assert rep["solver"]["backend"] == "fd" and rep["solver"]["dofs"] > 1000
    assert rep["solver"]["seconds"] > 0
    assert {"loading", "fabric", "verdict", "problem", "solve", "errors"} <= set(rep["stages"])
    assert rep["errors"]["sigma_l2_rel"] < 1e-3 and rep["errors"]["psi_l2_rel"] < 1e-4
    assert "principal_symbol" in rep["classification"] and "dispersion" in rep["classification"]


def test_vtu_holds_the_promised_arrays(tmp_path):
    import meshio

    assert main(["run", str(CASES / "aniso-mms.toml"), "--out", str(tmp_path)]) == 0
    mesh = meshio.read(tmp_path / "solution.vtu")
    assert {"psi", "sigma_xx", "sigma_yy", "sigma_xy", "Fxx", "Fxy", "Fyy"} <= set(mesh.point_data)
    # F at the points is the expression: Fxx = 1 + 0.3 x
    x = mesh.points[:, 0]
    assert abs(mesh.point_data["Fxx"] - (1 + 0.3 * x)).max() < 1e-12


def test_ill_posed_solve_is_refused_but_reported(tmp_path):
    case = read_case("verdict-negative.toml")
    text = (CASES / "verdict-negative.toml").read_text()
    text = text.replace('[output]', '[loading]\nkind = "uniform"\n'
                        'stress = { xx = 1.0, yy = 0.0, xy = 0.0 }\n'
                        '[solver]\nbackend = "fd"\nh = 0.1\n[output]')
    text = text.replace('dir = "../out/verdict-negative"', f'dir = "{tmp_path / "out"}"')
    p = tmp_path / "bad.toml"
    p.write_text(text)
    out = run_cli("run", str(p))
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    assert "[solver] refused: type mixed" in out.stderr
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    assert rep["status"] == "failed" and rep["verdict"] == "mixed"
    assert rep["classification"]["reasons"][0] in rep["error"]
    assert "ill-posed" in rep["error"]
    assert case["case"]["name"] == rep["case"]["name"]
    assert not [f for f in tmp_path.iterdir() if f.name.startswith(".")]  # no temp files left


def test_user_error_is_one_line_without_traceback(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text('[domain]\nshape = "rectangle"\nbounds = [0, 0, 1, 1]\n'
                 '[fabric]\nestimator = "nope"\n')
    out = run_cli("run", str(p))
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr
    assert "unknown fabric estimator 'nope'; available: " in out.stderr
    assert str(p) in out.stderr


@requires_for("demo.toml")
def test_check_validates_without_running(tmp_path):
    out = run_cli("check", str(CASES / "demo.toml"))
    assert out.returncode == 0 and "ok" in out.stdout
    assert not (tmp_path / "report.json").exists()


def test_plugins_lists_kind_name_distribution_parameters():
    out = run_cli("plugins", "--json")
    assert out.returncode == 0
    entries = {(e["kind"], e["name"]): e for e in json.loads(out.stdout)}
    for key in [("fabric", "expression"), ("backend", "fd"), ("reporter", "json"),
                ("reporter", "vtu"), ("reporter", "png")]:
        assert key in entries
        assert entries[key]["distribution"].startswith("stressgeo ")
    assert "h" in entries[("backend", "fd")]["parameters"]
    text = run_cli("plugins").stdout
    assert "fabric estimator" in text and "expression" in text


def test_relative_output_dir_is_relative_to_the_case_file(tmp_path):
    text = (CASES / "verdict-homogeneous.toml").read_text().replace(
        'dir = "../out/verdict-homogeneous"', 'dir = "results"')
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "c.toml").write_text(text)
    out = run_cli("run", str(sub / "c.toml"), cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert (sub / "results" / "report.json").exists()


SHIPPED = [pytest.param(p.name, marks=requires_for(p.name))
           for p in sorted(CASES.glob("*.toml"))]


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_case_validates(name):
    out = run_cli("check", str(CASES / name))
    assert out.returncode == 0, out.stderr


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_case_runs(name, tmp_path):
    out = run_cli("run", str(CASES / name), "--out", str(tmp_path))
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "report.json").exists()


@pytest.mark.parametrize("source, key", [("lammps-dump", "atoms"), ("auto", "file")])
def test_check_finds_a_missing_packing_file(tmp_path, source, key):
    p = tmp_path / "c.toml"
    p.write_text(f'[packing]\nsource = "{source}"\n{key} = "nowhere.dump"\n'
                 '[fabric]\nestimator = "loop"\n[domain]\nshape = "packing"\n')
    out = run_cli("check", str(p))
    assert out.returncode == 2
    assert f"[packing] {key}: no such file" in out.stderr and "nowhere.dump" in out.stderr


@pytest.mark.parametrize("given, expected", [(None, "4"), ("20", "20")])
def test_the_program_lets_blas_threads_sleep_unless_told_otherwise(given, expected):
    """The `stressgeo` program sets OPENBLAS_THREAD_TIMEOUT (unless the user did) before
    numpy loads; importing the Python API leaves the environment alone."""
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_THREAD_TIMEOUT"}
    if given is not None:
        env["OPENBLAS_THREAD_TIMEOUT"] = given
    code = ("import os, sys; sys.argv = ['stressgeo', '--version']; "
            "from workbench.cli.console import main\n"
            "try:\n    main()\nexcept SystemExit:\n    pass\n"   # --version exits
            "print(os.environ['OPENBLAS_THREAD_TIMEOUT'])")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True).stdout.split()
    assert out[-1] == expected
    api = subprocess.run([sys.executable, "-c", "import os, workbench.cli.main, numpy; "
                          "print(os.environ.get('OPENBLAS_THREAD_TIMEOUT'))"],
                         env=env, capture_output=True, text=True, check=True).stdout.strip()
    assert api == str(given)


def test_the_program_leaves_unused_numpy_submodules_unexecuted_until_used(tmp_path):
    """scipy's array-API layer touches numpy.f2py and numpy.testing at import; the program
    binds them lazily: a run never executes them, and they work when something uses them."""
    case = CASES / "uniform-compression.toml"
    code = ("import sys; from workbench.cli.console import main; "
            f"sys.argv = ['stressgeo', 'run', {str(case)!r}, '-q', '--no-cache', '--out', "
            f"{str(tmp_path / 'out')!r}]; rc = main(); "
            "ran = [m for m in ('numpy.f2py.crackfortran', 'numpy.testing._private.utils') "
            "if m in sys.modules]; "
            "import numpy as np; np.testing.assert_allclose(1.0, 1.0); "
            "from numpy.f2py import crackfortran; "
            "print(rc, ran, 'numpy.testing._private.utils' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["0", "[]", "True"]
