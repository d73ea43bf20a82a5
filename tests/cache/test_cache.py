"""Stage results are reused across runs in a process only while their inputs are unchanged."""

import shutil

from tests.conftest import CASES, ROOT
from workbench import load_case, run_case
from workbench.services.cache import stage_cache


def test_packing_and_fabric_are_reused_until_an_input_changes(tmp_path):
    stage_cache.clear()
    data = ROOT / "tests" / "data" / "lammps"
    for name in ("pack2d.atoms", "pack2d.contacts"):
        shutil.copy(data / name, tmp_path / name)
    text = (CASES / "dem-lammps.toml").read_text().replace("../tests/data/lammps/", "")
    (tmp_path / "c.toml").write_text(text)
    first = run_case(tmp_path / "c.toml", write=False)
    assert first.ok and "reused_stages" not in first.extra
    again = run_case(tmp_path / "c.toml", write=False)
    # ... and inside the solve, the factorisation of the unchanged matrix
    assert again.extra["reused_stages"] == ["packing", "fabric", "loading", "verdict",
                                            "fabric summary", "problem", "factorisation"]
    assert again.fabric is first.fabric
    # a changed fabric key re-estimates the fabric but keeps the packing
    case = load_case(tmp_path / "c.toml")
    raw = dict(case.raw, fabric={**case.raw["fabric"], "M": 100.0})
    changed = run_case(load_case(raw, base_dir=tmp_path), write=False)
    assert changed.extra.get("reused_stages") == ["packing"]
    # an edited file (same name) is a different input
    atoms = tmp_path / "pack2d.atoms"
    atoms.write_text(atoms.read_text().replace("35000", "35001", 1))
    edited = run_case(tmp_path / "c.toml", write=False)
    # (the edit leaves the grains as they were, so the solve's matrix is the same: its
    # factorisation, keyed by the matrix itself, is the one thing reused)
    assert edited.extra.get("reused_stages", []) in ([], ["factorisation"])
