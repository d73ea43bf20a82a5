"""Shared helpers for the tests: build case dicts and run them without writing files; skip
tests whose optional packages are not installed (a base install), saying which."""

from __future__ import annotations

import copy
import tomllib
from importlib.util import find_spec
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"

#: optional package -> the extra that installs it
EXTRAS = {"mfem": "mfem", "gmsh": "mfem", "matplotlib": "images", "pyvista": "images",
          "jinja2": "report",
          "selenium": "test", "pandas": "study", "dask": "study", "distributed": "study"}


@pytest.fixture(autouse=True, scope="session")
def _private_stage_cache(tmp_path_factory):
    """Every test session gets its own, empty on-disk stage cache (not the user's)."""
    mp = pytest.MonkeyPatch()
    mp.setenv("STRESSGEO_CACHE_DIR", str(tmp_path_factory.mktemp("stage-cache")))
    yield
    mp.undo()


def read_case(name: str, pictures: bool = False) -> dict:
    """A shipped case as a dict; without ``pictures`` its png and html output is dropped
    (tests that do not look at pictures then run on a base install too)."""
    with open(CASES / name, "rb") as fh:
        case = tomllib.load(fh)
    out = case.get("output")
    if not pictures and out:
        out["formats"] = [f for f in out.get("formats", []) if f not in ("png", "html")]
        for fmt in ("png", "html"):
            out.pop(fmt, None)   # their option tables go with them
    return case


def case_needs(case: dict) -> tuple[str, ...]:
    """The optional packages a case dict uses (mfem backend, png pictures, html pages, .geo
    domains)."""
    need = []
    if (case.get("solver") or {}).get("backend") == "mfem":
        need += ["mfem", "gmsh"]
    formats = (case.get("output") or {}).get("formats", [])
    if "png" in formats:
        need += ["matplotlib", "pyvista"]
    if "html" in formats:
        need.append("jinja2")
    if str((case.get("domain") or {}).get("file", "")).endswith(".geo"):
        need.append("gmsh")
    return tuple(need)


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "requires(*packages): needs these optional packages; skipped, with the "
        "reason, where one is not installed")


def pytest_runtest_setup(item):
    for mark in item.iter_markers("requires"):
        missing = [m for m in mark.args if find_spec(m) is None]
        if missing:
            extras = sorted({EXTRAS.get(m, m) for m in missing})
            pytest.skip(f"needs {', '.join(missing)}, not installed "
                        f"(pip install -e '.[{','.join(extras)}]')")


def requires_for(*case_names: str):
    """The requires mark for tests that run these shipped cases."""
    need = sorted({m for n in case_names for m in case_needs(read_case(n, pictures=True))})
    return pytest.mark.requires(*need)


@pytest.fixture
def mms_case() -> dict:
    return copy.deepcopy(read_case("aniso-mms.toml"))


CHROMIUM, CHROMEDRIVER = Path("/usr/bin/chromium"), Path("/usr/bin/chromedriver")


@pytest.fixture(scope="session")
def chromium_driver_paths() -> tuple[Path, Path]:
    """Debian's chromium and chromium-driver (the HTML reports are checked in a real
    browser); the test skips, saying how to install them, where they are missing. They are
    installed by .ci/run, never by the tests."""
    missing = [str(p) for p in (CHROMIUM, CHROMEDRIVER) if not p.exists()]
    if missing:
        pytest.skip(f"needs Debian's chromium and chromium-driver ({', '.join(missing)} "
                    "missing): apt-get install chromium chromium-driver")
    return CHROMIUM, CHROMEDRIVER
