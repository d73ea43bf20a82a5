"""The case page's numbers read from report.json: intervals rendered beside their values in
whatever spelling the report uses, the verdict read from a label or from a block, nested
blocks as dotted rows, records as tables, and never a Python dict or a per-sample map."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.requires("jinja2")


def _text(rows):
    return {k: v for k, v, _ in rows}


def test_intervals_are_rendered_beside_their_values_in_any_spelling():
    from stressgeo_plugins.reporters.html_numbers import rows_of

    block = {"sigma_l2_rel": 0.0684, "sigma_l2_rel_interval": [0.061, 0.075],
             "psi_l2_rel": 0.2, "psi_l2_rel_low": 0.1, "psi_l2_rel_high": 0.3,
             "skill": {"value": 0.5, "low": 0.4, "high": 0.6},
             "ci95": {"xx": [0.01, 0.03]}, "xx": 0.02, "plain": 3}
    got = _text(rows_of(block))
    assert got["sigma_l2_rel"] == "0.0684 [0.061, 0.075]"
    assert got["psi_l2_rel"] == "0.2 [0.1, 0.3]"
    assert got["skill"] == "0.5 [0.4, 0.6]"
    assert got["xx"] == "0.02 [0.01, 0.03]"
    assert got["plain"] == "3"
    assert not any(k.endswith(("_interval", "_low", "_high")) or k.startswith("ci95")
                   for k in got)


def test_verdict_from_a_label_or_from_a_block():
    from stressgeo_plugins.reporters.html_numbers import verdict_of

    label, reasons, blocks = verdict_of({"verdict": "elliptic",
                                         "classification": {"reasons": ["F definite"]}})
    assert (label, reasons, blocks) == ("elliptic", ["F definite"], [])
    label, reasons, blocks = verdict_of({"verdict": {
        "verdict": "hyperbolic", "reasons": ["rays under the load"],
        "type": {"type": "elliptic", "min_eigenvalue_ratio": 0.6},
        "grains": {"indicates": "hyperbolic", "tests": [{"test": "point_load", "z": 1.0}]},
        "solve_checks": [{"check": "residual", "passed": True}]}})
    assert label == "hyperbolic" and reasons == ["rays under the load"]
    titles = [b["title"] for b in blocks]
    assert titles == ["verdict: type", "verdict: grains", "verdict: solve checks"]
    assert _text(blocks[0]["rows"])["min_eigenvalue_ratio"] == "0.6"
    assert blocks[1]["tables"][0]["columns"] == ["test", "z"]


def test_sections_are_tables_without_dicts_maps_or_samples():
    from stressgeo_plugins.reporters.html_numbers import key_sections

    network = {"N": 10, "N_C": 14, "euler": {"N_C": 14, "ok": True}}
    report = {"verdict": "elliptic", "network": network,
              "fabric": {"estimator": "loop", "network": network,
                         "xi_f_detail": {"r": list(range(16)), "deep": {"a": 1}}},
              "classification": {"maps": {"x": [0.0] * 400}, "samples": 2400,
                                 "behaviour": {"tests": [{"test": "saint_venant",
                                                          "medium": "grains",
                                                          "indicates": "elliptic",
                                                          "label": "decays"}]}},
              "comparison": {"sigma_l2_rel": 0.08,
                             "baselines": {"uniform": {"sigma_l2_rel": 0.27},
                                           "isotropic": {"sigma_l2_rel": 0.08}}}}
    secs = {s["key"]: s for s in key_sections(report)}
    assert list(secs) == ["classification", "comparison", "network", "fabric"]
    for s in secs.values():
        for key, value, _ in s["rows"]:
            assert not value.startswith("{") and "maps" not in key
        for t in s["tables"]:
            assert all(not text.startswith("{") for row in t["rows"] for text, _ in row)
    assert "network.N" not in _text(secs["fabric"]["rows"])       # shown once, as its own
    assert "xi_f_detail.r" not in _text(secs["fabric"]["rows"])   # a sample: report.json
    assert _text(secs["network"]["rows"])["euler.N_C"] == "14"
    behaviour = secs["classification"]["tables"][0]
    assert behaviour["title"] == "behaviour tests"
    assert behaviour["rows"][0][0] == ("saint_venant", False)
    baselines = next(t for t in secs["comparison"]["tables"] if t["title"] == "baselines")
    assert [r[0][0] for r in baselines["rows"]] == ["uniform", "isotropic"]


def test_run_formats_flag_replaces_the_cases_formats(tmp_path, capsys):
    """`stressgeo run --formats json,html` writes those formats (not the case's json, vtu),
    keeps nothing of a dropped format's options, and names a bad format with exit 2."""
    from tests.conftest import CASES
    from workbench.cli.main import main

    out = tmp_path / "run"
    code = main(["run", str(CASES / "uniform-compression.toml"), "--out", str(out),
                 "--formats", "json,html", "-q"])
    assert code == 0
    assert (out / "index.html").is_file() and (out / "report.json").is_file()
    assert not (out / "solution.vtu").exists()
    page = (out / "index.html").read_text()
    assert "verdict: <strong>elliptic</strong>" in page and "report.json" in page
    code = main(["run", str(CASES / "uniform-compression.toml"), "--out",
                 str(tmp_path / "bad"), "--formats", "json,gif", "-q"])
    assert code == 2
    err = capsys.readouterr().err
    assert "uniform-compression.toml" in err and "gif" in err


def test_the_status_line_names_each_reporter(tmp_path):
    """The stage hook hears report:<format> while a reporter writes (not the last solve)."""
    from tests.conftest import read_case
    from workbench import load_case, run_case

    raw = read_case("uniform-compression.toml", pictures=True)
    raw["output"] = {"formats": ["json", "html"]}
    heard = []
    result = run_case(load_case(raw), out=tmp_path / "o", on_stage=heard.append)
    assert result.ok, result.error
    assert heard[-2:] == ["report:html", "report:json"]
    assert heard.index("solve") < heard.index("report:html")
