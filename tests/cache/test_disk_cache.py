"""The on-disk stage cache: results survive the process, damaged or foreign entries are never
used, --no-cache neither reads nor writes, and the location follows the environment."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from workbench import load_case, run_case
from workbench.services import cache as cache_mod
from workbench.services.cache import DiskCache, cache_dir, content_key, stage_cache

CASE = {
    "case": {"name": "disk-cache"},
    "packing": {"source": "synthetic", "size": [40.0, 40.0], "seed": 3},
    "fabric": {"estimator": "loop", "M": 20.0},
    "domain": {"shape": "packing", "region": "box"},
    "output": {"formats": ["json"]},
}


@pytest.fixture
def cache_in(tmp_path, monkeypatch):
    d = tmp_path / "cache"
    monkeypatch.setenv("STRESSGEO_CACHE_DIR", str(d))
    stage_cache.clear(disk=False)
    yield d
    stage_cache.clear(disk=False)


def _entries(d: Path) -> list[Path]:
    return sorted(d.glob(f"v{cache_mod.FORMAT}/*/*.pickle"))


def _run(tmp_path, **kw):
    return run_case(load_case(CASE, base_dir=tmp_path), write=False, **kw)


def test_stages_come_back_from_disk_with_the_same_results(tmp_path, cache_in):
    first = _run(tmp_path)
    assert "reused_stages" not in first.extra
    assert len(_entries(cache_in)) == 4   # packing, fabric, verdict, fabric summary
    stage_cache.clear(disk=False)          # a new process: nothing in memory
    again = _run(tmp_path)
    assert again.extra["cached_on_disk"] == ["packing", "fabric", "verdict", "fabric summary"]
    assert again.fabric is not first.fabric
    pts = np.array([[15.0, 15.0], [20.0, 22.0], [25.0, 18.0]])
    a, b = first.fabric.evaluate(pts), again.fabric.evaluate(pts)
    np.testing.assert_array_equal(a.F, b.F)
    np.testing.assert_array_equal(a.lap, b.lap)
    np.testing.assert_array_equal(first.packing.centers, again.packing.centers)
    assert again.classification == first.classification
    assert json.dumps(again.report()["fabric"], sort_keys=True) == \
        json.dumps(first.report()["fabric"], sort_keys=True)


def test_no_cache_neither_reads_nor_writes(tmp_path, cache_in):
    res = _run(tmp_path, cache=False)
    assert res.ok and not _entries(cache_in)
    _run(tmp_path)
    stage_cache.clear(disk=False)
    again = _run(tmp_path, cache=False)
    assert "reused_stages" not in again.extra and "cached_on_disk" not in again.extra


def test_cli_no_cache(tmp_path, cache_in):
    case = tmp_path / "c.toml"
    case.write_text('[case]\nname = "c"\n[domain]\nshape = "rectangle"\nbounds = [0, 0, 1, 1]\n'
                    '[fabric]\nestimator = "expression"\nFxx = "1"\nFyy = "2"\n'
                    f'[output]\ndir = "{tmp_path / "out"}"\nformats = ["json"]\n')
    env = {**os.environ, "STRESSGEO_CACHE_DIR": str(cache_in)}
    run = [sys.executable, "-m", "workbench.cli.main", "run", str(case)]
    subprocess.run([*run, "--no-cache"], check=True, capture_output=True, env=env)
    assert not _entries(cache_in)
    subprocess.run(run, check=True, capture_output=True, env=env)
    assert _entries(cache_in)   # the constant fabric, verdict and summary
    subprocess.run(run, check=True, capture_output=True, env=env)
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["cached_on_disk"] == ["fabric", "verdict", "validation", "fabric summary"]


@pytest.mark.parametrize("damage", ["truncate", "flip", "garbage"])
def test_a_damaged_entry_is_recomputed_not_used(tmp_path, cache_in, damage):
    first = _run(tmp_path)
    for p in _entries(cache_in):
        blob = bytearray(p.read_bytes())
        if damage == "truncate":
            blob = blob[: len(blob) // 2]
        elif damage == "flip":
            blob[-10] ^= 0xFF
        else:
            blob = bytearray(b"not a cache entry")
        p.write_bytes(bytes(blob))
    stage_cache.clear(disk=False)
    again = _run(tmp_path)
    assert "cached_on_disk" not in again.extra
    assert again.classification == first.classification
    assert len(_entries(cache_in)) == 4   # rewritten whole
    stage_cache.clear(disk=False)
    assert _run(tmp_path).extra["cached_on_disk"][0] == "packing"


def test_entries_are_keyed_by_code_and_format(tmp_path, cache_in, monkeypatch):
    k = content_key("fabric", {"a": 1}, base_dir=tmp_path, versions=("v1",))
    assert k != content_key("fabric", {"a": 1}, base_dir=tmp_path, versions=("v2",))
    assert k != content_key("fabric", {"a": 2}, base_dir=tmp_path, versions=("v1",))
    monkeypatch.setattr(cache_mod, "FORMAT", cache_mod.FORMAT + 1)
    assert k != content_key("fabric", {"a": 1}, base_dir=tmp_path, versions=("v1",))
    # another format's directory is never read
    monkeypatch.undo()
    monkeypatch.setenv("STRESSGEO_CACHE_DIR", str(cache_in))
    DiskCache().put(k, {"x": 1})
    assert DiskCache().get(k) == {"x": 1}
    monkeypatch.setattr(cache_mod, "FORMAT", cache_mod.FORMAT + 1)
    assert DiskCache().get(k) is None


def test_an_edited_plugin_module_misses(tmp_path, cache_in, monkeypatch):
    _run(tmp_path)
    stage_cache.clear(disk=False)
    real = cache_mod.code_fingerprint

    def edited(*modules):
        return real(*modules) + ("-edited" if "stressgeo_plugins.fabric.loop" in modules
                                 else "")

    monkeypatch.setattr("workbench.run.runner.code_fingerprint", edited)
    again = _run(tmp_path)
    assert again.extra["cached_on_disk"] == ["packing"]   # the source is unchanged


def test_unpicklable_results_stay_in_memory(tmp_path, cache_in):
    assert DiskCache().put("0" * 64, lambda: 1) is False
    assert not _entries(cache_in)


def test_location_follows_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("STRESSGEO_CACHE_DIR", str(tmp_path / "a"))
    assert cache_dir() == tmp_path / "a"
    monkeypatch.delenv("STRESSGEO_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir() == tmp_path / "xdg" / "stressgeo"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache_dir() == tmp_path / "home" / ".cache" / "stressgeo"


def test_prune_keeps_the_most_recent(tmp_path, cache_in):
    d = DiskCache()
    for n in range(4):
        d.put(f"{n:064d}", np.zeros(2**17))   # 1 MiB each
    d.prune(max_bytes=int(2.5 * 2**20))
    left = _entries(cache_in)
    assert len(left) == 2 and left[-1].name.startswith("0" * 63 + "3")


def test_an_edited_core_module_misses_by_content(tmp_path, cache_in, monkeypatch):
    """The colleague's stale slope: a stage cache written by older code. Every cached stage
    keys on the bytes of the whole core (not a file's size and time): a core module that a
    stage calls (here the contact network, which the packing stage never imports by name)
    edited in place recomputes every stage; the same source again reads them all back."""
    code_fingerprint = cache_mod.code_fingerprint
    code_fingerprint.cache_clear()
    first = _run(tmp_path)
    assert "reused_stages" not in first.extra
    stage_cache.clear(disk=False)                  # a new process...
    code_fingerprint.cache_clear()
    again = _run(tmp_path)                         # ... with the same code: all read back
    assert again.extra["cached_on_disk"] == ["packing", "fabric", "verdict", "fabric summary"]

    real = cache_mod._source_digest
    network = Path(sys.modules["workbench.grains.network"].__file__)

    def edited(path):   # network.py's bytes changed, its size and mtime not
        return real(path) + ("-edited" if path == network else "")

    monkeypatch.setattr(cache_mod, "_source_digest", edited)
    stage_cache.clear(disk=False)                  # a new process with edited code
    code_fingerprint.cache_clear()
    edited_run = _run(tmp_path)
    assert "reused_stages" not in edited_run.extra   # nothing served from older code
    assert len(_entries(cache_in)) == 8
    stage_cache.clear(disk=False)                  # the edited code again: read back
    code_fingerprint.cache_clear()
    assert _run(tmp_path).extra["cached_on_disk"] == ["packing", "fabric", "verdict",
                                                      "fabric summary"]
    code_fingerprint.cache_clear()


def test_a_plugin_component_keys_on_its_package(tmp_path, cache_in, monkeypatch):
    """An edited helper of a component (a sibling module of its package, as the contact
    fabric imports the loop fabric's) misses too; the packing source's stage still hits."""
    cache_mod.code_fingerprint.cache_clear()
    _run(tmp_path)
    stage_cache.clear(disk=False)
    real = cache_mod._source_digest

    def edited(path):
        return real(path) + ("-edited" if path.name == "contact.py" else "")

    monkeypatch.setattr(cache_mod, "_source_digest", edited)
    cache_mod.code_fingerprint.cache_clear()
    assert _run(tmp_path).extra["cached_on_disk"] == ["packing"]
    cache_mod.code_fingerprint.cache_clear()
