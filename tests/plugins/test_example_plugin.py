"""The example third-party plugin (examples/stressgeo-example-plugin), installed as its own
distribution by the README's test command, is discovered through the entry-point group and
used from a case file."""

import json
import tomllib
from importlib.metadata import PackageNotFoundError, distribution

import numpy as np
import pytest

from tests.conftest import ROOT
from workbench import load_case, run_case
from workbench.errors import CaseError
from workbench.plugin.registry import default_registry

EXAMPLE = ROOT / "examples" / "stressgeo-example-plugin"


def test_example_plugin_is_installed_as_its_own_distribution():
    try:
        dist = distribution("stressgeo-example-plugin")
    except PackageNotFoundError:
        pytest.fail("install it first: pip install -e examples/stressgeo-example-plugin "
                    "(the README's test command does)")
    groups = {ep.group for ep in dist.entry_points}
    assert "stressgeo" in groups
    assert [ep.name for ep in dist.entry_points if ep.group == "stressgeo"] == ["example"]
    entries = default_registry().entries
    for kind, name in (("fabric", "principal"), ("packing", "lattice"),
                       ("backend", "richardson")):
        assert entries[kind][name].distribution.startswith("stressgeo-example-plugin "), name


def test_example_case_runs_and_reproduces_uniform_stress(tmp_path):
    res = run_case(EXAMPLE / "example.toml", out=tmp_path)
    assert res.ok, res.error
    F = res.fabric.evaluate(np.zeros((1, 2))).F[0]
    a = np.radians(30.0)
    major_axis = np.array([np.cos(a), np.sin(a)])
    assert major_axis @ F @ major_axis == pytest.approx(1.0)
    assert np.linalg.eigvalsh(F) == pytest.approx([0.1, 1.0])
    assert res.errors["sigma_l2_rel"] < 1e-10
    rep = json.loads((tmp_path / "report.json").read_text())
    assert rep["fabric"]["estimator"] == "principal"


def test_example_plugin_params_are_validated_with_the_case():
    case = {"domain": {"shape": "rectangle", "bounds": [0, 0, 1, 1]},
            "fabric": {"estimator": "principal", "major": 1.0, "minor": 2.0}}
    with pytest.raises(CaseError, match=r"minor = 2.0 must not exceed major = 1.0"):
        load_case(case)
    case["fabric"] = {"estimator": "principal", "major": 1.0, "minr": 0.5}
    with pytest.raises(CaseError, match=r"\[fabric\] minr: unknown key"):
        load_case(case)


def test_lattice_source_gives_the_lattice_counts(tmp_path):
    """nx disks in each of ny rows: nx-1 contacts along a row, 2 nx - 1 between two rows,
    and every bounded face a triangle (2 (nx-1)(ny-1) of them)."""
    res = run_case(EXAMPLE / "lattice.toml", out=tmp_path)
    assert res.ok, res.error
    net = json.loads((tmp_path / "report.json").read_text())["network"]
    nx, ny = 30, 20
    assert net["N"] == nx * ny
    assert net["N_C"] == ny * (nx - 1) + (ny - 1) * (2 * nx - 1)
    assert net["N_L"] == 2 * (nx - 1) * (ny - 1)
    assert net["loop_size_histogram"] == {"3": net["N_L"]}


def test_richardson_backend_beats_its_base_on_the_fine_grid(tmp_path):
    """fd's stress error shrinks by about 4 when h halves; the extrapolation removes the h^2
    term, so its stress error is well below the fine solve's alone (ψ is the fine one's)."""
    case = load_case(EXAMPLE / "richardson.toml")
    res = run_case(case, out=tmp_path / "r")
    assert res.ok, res.error
    raw = tomllib.loads((EXAMPLE / "richardson.toml").read_text())
    raw["solver"] = {"backend": "fd", "h": 0.05}
    raw["output"] = {"dir": str(tmp_path / "fd"), "formats": ["json"]}
    fine = run_case(load_case(raw), out=tmp_path / "fd")
    assert fine.ok, fine.error
    assert res.errors["psi_l2_rel"] == pytest.approx(fine.errors["psi_l2_rel"], rel=1e-9)
    assert res.errors["sigma_l2_rel"] < fine.errors["sigma_l2_rel"] / 3


def test_csv_reporter_writes_the_sample_mesh(tmp_path):
    raw = tomllib.loads((EXAMPLE / "example.toml").read_text())
    raw["output"] = {"dir": str(tmp_path), "formats": ["json", "csv"]}
    res = run_case(load_case(raw), out=tmp_path)
    assert res.ok, res.error
    table = np.loadtxt(tmp_path / "stress.csv", delimiter=",", skiprows=1)
    m = res.solution.sample_mesh()
    np.testing.assert_array_equal(table[:, :2], m.points[:, :2])
    np.testing.assert_array_equal(table[:, 2], m.psi)
    np.testing.assert_array_equal(table[:, 3:], m.stress)
    # the uniform stress of the case, exactly
    np.testing.assert_allclose(table[:, 3:], np.tile([0.5, 1.0, 0.0], (len(table), 1)),
                               atol=1e-9)
    listed = json.loads((tmp_path / "report.json").read_text())["files"]
    assert "stress.csv" in listed


def test_outline_reader_gives_the_polygon_and_names_a_bad_line(tmp_path):
    case = {"domain": {"shape": "file", "file": str(EXAMPLE / "square.outline")},
            "fabric": {"estimator": "principal", "major": 1.0, "minor": 0.5}}
    dom = load_case(case).domain()
    assert dom.shape == "polygon" and dom.parts == ["edge0", "edge1", "edge2", "edge3"]
    assert dom.bbox == (0.0, 0.0, 1.0, 1.0)
    bad = tmp_path / "bad.outline"
    bad.write_text("0 0\n1 0\n1 one\n")
    case["domain"]["file"] = str(bad)
    with pytest.raises(CaseError, match=r"bad.outline: line 3: expected two numbers"):
        load_case(case).domain()
