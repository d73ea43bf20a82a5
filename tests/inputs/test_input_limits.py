"""The pieces behind the hostile corpus, against independent references: hull diameters and
point-in-polygon against all pairs, polygon checks against the all-pairs edge test, the gmsh
script allow-list, and the output folder never deleting what the project did not write."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from workbench.errors import CaseError, OutputError
from workbench.geometry import domain as D
from workbench.geometry.polygons import _first_crossing, _orient


def _all_pairs_crossing(v: np.ndarray, tol: float):
    a, b = v, np.roll(v, -1, axis=0)
    A, B, C, E = a[:, None], b[:, None], a[None, :], b[None, :]
    crosses = (_orient(A, B, C) * _orient(A, B, E) <= 0) & (_orient(C, E, A) * _orient(C, E, B)
                                                          <= 0)
    boxes = np.all((np.minimum(A, B) <= np.maximum(C, E) + tol)
                   & (np.minimum(C, E) <= np.maximum(A, B) + tol), axis=2)
    k = np.arange(len(v))
    gap = np.abs(k[:, None] - k[None, :])
    hits = crosses & boxes & (gap > 1) & (gap != len(v) - 1) & (k[:, None] < k[None, :])
    return tuple(map(int, np.argwhere(hits)[0])) if hits.any() else None


def test_sweep_and_prune_finds_the_first_crossing_all_pairs_finds():
    rng = np.random.default_rng(3)
    for trial in range(200):
        v = rng.normal(size=(int(rng.integers(4, 25)), 2))
        if trial % 3 == 0:
            v = np.round(v * 2) / 2   # touching and collinear edges
        tol = 1e-12 * np.abs(v).max()
        want = _all_pairs_crossing(v, tol)
        assert _first_crossing(v, np.roll(v, -1, axis=0), tol) == want
        assert _first_crossing(v, np.roll(v, -1, axis=0), tol, budget=5) == want


def test_hull_diameter_is_the_largest_pairwise_distance():
    rng = np.random.default_rng(4)
    for n in (3, 4, 7, 50, 800):
        pts = rng.normal(size=(n, 2)) * [3.0, 0.5]
        d = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1)).max()
        assert D.hull_diameter(pts) == pytest.approx(d, rel=1e-14)
    assert D.hull_diameter(np.array([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]])) == 3.0
    t = np.linspace(0, 2 * np.pi, 10_000, endpoint=False)
    assert D.polygon(np.c_[np.cos(t), np.sin(t)]).diameter == pytest.approx(2.0, abs=1e-12)


def test_point_in_polygon_matches_the_brute_force_count():
    rng = np.random.default_rng(5)
    t = np.linspace(0, 2 * np.pi, 41, endpoint=False)
    poly = np.c_[np.cos(t), np.sin(t)] * (1 + 0.4 * rng.random(41))[:, None]
    pts = np.concatenate([rng.uniform(-1.5, 1.5, (5000, 2)), poly,
                          np.c_[rng.uniform(-1.5, 1.5, 41), poly[:, 1]]])   # vertex heights
    x0, y0 = poly[:, 0][None], poly[:, 1][None]
    x1, y1 = np.roll(poly[:, 0], -1)[None], np.roll(poly[:, 1], -1)[None]
    x, y = pts[:, :1], pts[:, 1:]
    dy = np.where(y1 == y0, 1.0, y1 - y0)
    brute = ((((y0 > y) != (y1 > y)) & (x < (x1 - x0) * (y - y0) / dy + x0)).sum(1) % 2) == 1
    assert (D._inside_polygon(pts, poly) == brute).all()
    assert (D._inside_polygon(pts, poly, budget=3) == brute).all()


@pytest.mark.parametrize("script, fragment", [
    ('SystemCall "touch PWNED";', "line 1: SystemCall runs a shell command"),
    ('lc = 1;\n\nInclude "x.geo";', "line 3: Include reads another file"),
    ("For i In {1:20000}\nEndFor", "runs 2e+04 times, more than 10,000"),
    ("n = 10;\nm = n*n*n*n*n;\nFor i In {1:m}\nEndFor", "runs 1e+05 times"),
    ("n = 9**9**9;\nFor i In {1:n}\nEndFor", "is not known before the script runs"),
    ("For i In {1:k}\nEndFor", "is not known before the script runs"),
])
def test_the_script_allow_list(script, fragment):
    from stressgeo_plugins.meshing.geo_script import check_script

    with pytest.raises(CaseError) as info:
        check_script(script + "\n", Path("d.geo"))
    assert fragment in str(info.value) and info.value.key == "domain.file"


@pytest.mark.requires("gmsh")
def test_gmsh_never_sees_a_refused_script(tmp_path, monkeypatch):
    import gmsh
    from stressgeo_plugins.meshing.domain_files import GmshScriptReader

    opened = []
    monkeypatch.setattr(gmsh, "open", lambda p: opened.append(p))
    script = tmp_path / "d.geo"
    script.write_text('Point(1) = {0,0,0};\nSystemCall "touch PWNED";\n')
    monkeypatch.chdir(tmp_path)
    with pytest.raises(CaseError, match="SystemCall runs a shell command"):
        GmshScriptReader().read(script)
    assert opened == [] and not (tmp_path / "PWNED").exists()


def test_a_file_appearing_during_a_run_is_kept(tmp_path):
    """The staging swap moves a file the previous report does not list into the new folder
    (never deletes it); a name clash refuses the swap and leaves both folders as they were."""
    from workbench.services.outputs import StagedOutput

    out = tmp_path / "out"
    out.mkdir()
    (out / "report.json").write_text(json.dumps({"stressgeo": "1", "files": ["report.json"]}))
    staged = StagedOutput(out)
    (staged.path / "report.json").write_text("{}")
    (out / "notes.txt").write_text("mine")   # the user writes while the run computes
    staged.commit()
    assert (out / "notes.txt").read_text() == "mine"
    assert sorted(os.listdir(out)) == ["notes.txt", "report.json"]
    staged = StagedOutput(out)
    (staged.path / "report.json").write_text("{}")
    (staged.path / "notes.txt").write_text("ours")
    with pytest.raises(OutputError, match="'notes.txt' appeared in it during the run"):
        staged.commit()
    assert (out / "notes.txt").read_text() == "mine"
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".")]


def test_keep_only_removes_what_no_reporter_returned(tmp_path):
    from workbench.services.outputs import StagedOutput

    staged = StagedOutput(tmp_path / "out")
    keep = staged.path / "report.json"
    keep.write_text("{}")
    (staged.path / "half.vtu").write_text("<VTK")
    (staged.path / "pics").mkdir()
    (staged.path / "pics" / "a.png").write_text("x")
    staged.keep_only([keep])
    assert sorted(os.listdir(staged.path)) == ["report.json"]
    staged.discard()


def test_a_forged_cache_entry_is_recomputed_not_used(tmp_path, monkeypatch):
    """A verdict entry of the on-disk stage cache replaced by a dict (checksum made to match)
    is not handed to the run ('dict' object has no attribute 'verdict'): it is recomputed."""
    import hashlib
    import pickle

    from workbench.cli.main import main
    from workbench.continuum.verdict import Classification
    from workbench.services import cache

    monkeypatch.setenv("STRESSGEO_CACHE_DIR", str(tmp_path / "cache"))
    case = tmp_path / "case.toml"
    case.write_text('[domain]\nshape = "rectangle"\nbounds = [0.0, 0.0, 1.0, 1.0]\n[fabric]\n'
                    'estimator = "expression"\nFxx = "1.0 + 0.1*x"\nFyy = "1.0"\n')
    assert main(["run", str(case), "-q", "--out", str(tmp_path / "a")]) == 0
    forged = 0
    head = len(cache._MAGIC) + 64 + 1 + 64 + 1
    for path in (tmp_path / "cache").rglob("*.pickle"):
        blob = path.read_bytes()
        if isinstance(pickle.loads(blob[head:]), Classification):
            payload = pickle.dumps({"verdict": "hyperbolic"})
            path.write_bytes(blob[:len(cache._MAGIC) + 65]
                             + hashlib.sha256(payload).hexdigest().encode()
                             + blob[head - 1:head] + payload)
            forged += 1
    assert forged == 1
    cache.stage_cache._store.clear()   # a new process: only the disk remains
    assert main(["run", str(case), "-q", "--out", str(tmp_path / "b")]) == 0
    assert json.loads((tmp_path / "b" / "report.json").read_text())["verdict"] == "elliptic"
