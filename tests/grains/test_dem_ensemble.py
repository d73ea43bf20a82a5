"""The DEM ensemble of studies/dem: LAMMPS packings of frictional disks and their load responses.

The stored packings (studies/dem/data/<kind>/seed-1) are checked against facts counted from
their raw files (grain count, area fraction, contact number, force balance of every grain with
its pair, wall and applied forces, repulsive normal forces) and read through the project's
LAMMPS importer, whose counts must agree. The slow test re-runs LAMMPS on every kind (the
command of studies/dem/README.md) and checks the same facts and that the regenerated files
equal the stored ones.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from stressgeo_plugins.sources.lammps import LammpsDumpSource

from tests.importers.test_importers import lammps_executable
from workbench import Context
from workbench.grains.contact_filter import real_contacts

STUDY = Path(__file__).resolve().parents[2] / "studies" / "dem"
DATA = STUDY / "data"
sys.path.insert(0, str(STUDY))

import dump_files  # noqa: E402
import make_packings  # noqa: E402

KINDS = list(make_packings.KINDS)
LOADS = ["point", "patch", "traction", "wave"]       # extra forces on the top grains
PLATEN = "platen"                                    # a rigid platen with a stepped profile
COLUMNS = {"id1": "id1", "id2": "id2", "fx": ["fnx", "ftx"], "fy": ["fny", "fty"]}


def stored(kind: str) -> Path:
    return DATA / kind / "seed-1"


def check_state(folder: Path, state: str, walled: bool) -> dict:
    """The facts of one relaxed state, asserted; returned for comparisons."""
    walls = folder / f"{state}.walls" if walled else None
    load = folder / f"{state}.load" if (folder / f"{state}.load").exists() else None
    assert (load is None) == (state in ("base", PLATEN))
    f = dump_files.grain_facts(folder / f"{state}.atoms", folder / f"{state}.contacts",
                               walls, load)
    assert f["grains"] == 2000
    assert 0.77 < f["area_fraction"] < 0.83, f
    assert 3.0 < f["z"] < 4.0, f                        # frictional: between 3 and 4
    assert f["rattlers"] < 0.2 * f["grains"], f
    assert f["balance_max"] < 1e-5, f                    # |net force| / mean contact force
    assert f["tensile_normal_forces"] == 0, f
    return f


def importer_counts(folder: Path, state: str, walled: bool) -> tuple[int, int]:
    """Grains and real contacts (pairs and wall contacts) as the project reads them."""
    params = {"atoms": f"{state}.atoms", "contacts": f"{state}.contacts", "mu": 0.5,
              "columns": COLUMNS}
    if walled:
        params["walls"] = f"{state}.walls"
    src = LammpsDumpSource()
    p = src.load(src.Params.model_validate(params), Context(folder))
    keep, info = real_contacts(p, p.periodic_box)
    assert info.gap_with_force == 0                       # every force is between touching grains
    return len(p.radii), int(keep.sum())


@pytest.mark.parametrize("kind", KINDS)
def test_stored_base_packing(kind):
    folder = stored(kind)
    walled = make_packings.KINDS[kind][0]
    f = check_state(folder, "base", walled)
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["facts"]["base"] == pytest.approx(f)
    assert summary["states"]["base"]["fres"] < summary["material"]["ftol"]
    grains, contacts = importer_counts(folder, "base", walled)
    _, w, _ = dump_files.read_dump(folder / "base.walls") if walled else (0, {}, 0)
    n_wall = int(sum((w[f"{fx}[1]"] != 0).sum() for fx in ("f_wbot", "f_wtop"))) if walled else 0
    assert (grains, contacts) == (2000, f["pair_contacts"] + n_wall)


def test_biaxial_compression_leaves_a_deviatoric_stress():
    """Biaxial compression leaves its mark on the pressure tensor (pyy > pxx), isotropic
    compression does not; the walled isotropic packing carries almost no shear on its wall."""
    st = {k: json.loads((stored(k) / "summary.json").read_text())["states"]["base"]
          for k in KINDS}
    dev = {k: (s["pyy"] - s["pxx"]) / (s["pxx"] + s["pyy"]) for k, s in st.items()}
    assert abs(dev["periodic-iso"]) < 0.05 and dev["periodic-biaxial"] > 0.1
    assert abs(st["walled-iso"]["wall_top_fx"] / st["walled-iso"]["wall_top_fy"]) < 0.05
    for k in ("walled-iso", "walled-shear"):              # the top wall carries P = 5 at rest
        assert -st[k]["wall_top_fy"] / st[k]["lx"] > 0.8 * make_packings.PRESSURE


@pytest.mark.parametrize("kind", [k for k in KINDS if make_packings.KINDS[k][0]])
@pytest.mark.parametrize("load", LOADS)
def test_stored_response_is_balanced_by_the_walls(kind, load):
    """A response (loaded minus reference forces) balances every grain with the applied load,
    and the walls take up the whole applied force: sum of wall-force changes = -sum of loads.
    The applied forces are the ones the load's definition gives at the grains' positions."""
    folder = stored(kind)
    summary = json.loads((folder / "summary.json").read_text())
    amp = summary["states"][load]["amplitude"]
    _, ld, _ = dump_files.read_dump(folder / f"{load}.load")
    _, at, bounds = dump_files.read_dump(folder / "base.atoms")
    x = at["x"][np.searchsorted(at["id"], ld["id"])]
    xc, lx = sum(bounds[0]) / 2, bounds[0][1] - bounds[0][0]
    n = len(ld["id"])
    expected = {"point": (0.0, -amp / n), "patch": (0.0, -amp / n),
                "traction": (amp / n, 0.0), "wave": (0.0, -amp * np.cos(2 * np.pi * (x - xc) / lx))}
    assert np.allclose(ld["fx"], expected[load][0], atol=1e-6 * amp)
    # wave: evaluated where the grains rest under the load, a few 1e-3 of a diameter from the
    # base positions, except a grain that slipped (walled-shear: one, by 0.28)
    off = ~np.isclose(ld["fy"], expected[load][1], atol=1e-2 * amp)
    assert off.sum() <= (1 if load == "wave" else 0) and np.all(np.abs(ld["fy"]) <= amp)
    assert (n == 1) == (load == "point") and (load != "wave" or n > 20)
    assert np.all(np.abs(x - xc) < 2.0) or load == "wave"
    applied = np.array([ld["fx"].sum(), ld["fy"].sum()])
    f = dump_files.grain_facts(folder / "base.atoms", folder / f"response-{load}.contacts",
                               folder / f"response-{load}.walls", folder / f"{load}.load")
    base_force = summary["facts"]["base"]["mean_force"]
    assert f["balance_max"] * f["mean_force"] < 1e-5 * base_force, f
    _, w, _ = dump_files.read_dump(folder / f"response-{load}.walls")
    dwall = np.array([sum(w[f"{fx}[{k}]"].sum() for fx in ("f_wbot", "f_wtop")) for k in (2, 3)])
    assert np.allclose(dwall, -applied, atol=1e-4 * base_force)


def platen_forces(walls: Path) -> tuple[np.ndarray, np.ndarray]:
    """The platen's resultant force on the grains and the sum of the plane walls' forces."""
    _, w, _ = dump_files.read_dump(walls)
    on = w["f_wplat[1]"] != 0
    platen = np.array([w["f_wplat[2]"][on].sum(), w["f_wplat[3]"][on].sum()])
    plane = np.array([sum(w[f"{fx}[{k}]"].sum() for fx in ("f_wbot", "f_wtop")) for k in (2, 3)])
    return platen, plane


@pytest.mark.parametrize("kind", [k for k in KINDS if make_packings.KINDS[k][0]])
def test_stored_platen_response_is_balanced(kind):
    """The platen's response balances every grain with pair and wall forces alone (no applied
    force), so the platen's resultant on the grains is taken up by the plane walls: their
    changes sum to minus it. It is LAMMPS's own sum of the platen's forces, it pushes down,
    and the project's importer reads every platen contact as a profiled-wall contact."""
    folder = stored(kind)
    summary = json.loads((folder / "summary.json").read_text())
    st = summary["states"][PLATEN]
    base_force = summary["facts"]["base"]["mean_force"]
    f = dump_files.grain_facts(folder / "base.atoms", folder / "response-platen.contacts",
                               folder / "response-platen.walls")
    assert f["balance_max"] * f["mean_force"] < 1e-5 * base_force, f
    platen, plane = platen_forces(folder / "response-platen.walls")
    np.testing.assert_allclose(platen, [st["platen_fx"], st["platen_fy"]], rtol=1e-6,
                               atol=1e-6 * base_force)    # the reference has no platen
    assert platen[1] < -base_force and abs(platen[0]) < 0.1 * abs(platen[1])
    np.testing.assert_allclose(plane, -platen, atol=1e-4 * base_force)
    assert st["platen_depth"] == summary["states"][PLATEN]["amplitude"]
    src = LammpsDumpSource()
    params = {"atoms": "base.atoms", "contacts": "response-platen.contacts", "mu": 0.5,
              "walls": "response-platen.walls", "columns": COLUMNS,
              "profiled_walls": ["wplat"]}
    p = src.load(src.Params.model_validate(params), Context(folder))
    k = next(i for i, w in enumerate(p.walls) if w.profiled)
    on = p.contacts[:, 1] == -1 - k
    _, w, _ = dump_files.read_dump(folder / "response-platen.walls")
    assert on.sum() == (w["f_wplat[1]"] != 0).sum() > 3
    np.testing.assert_allclose(p.forces[on].sum(0), platen, rtol=1e-6)


def assert_step_carries_its_grains(folder: Path) -> None:
    """In the loaded state the grains under the platen's step touch the step, not the plane
    top wall, and the loaded grains balance with the platen (grain_facts, check_state)."""
    summary = json.loads((folder / "summary.json").read_text())
    st = summary["states"][PLATEN]
    _, w, bounds = dump_files.read_dump(folder / "platen.walls")
    xc = sum(bounds[0]) / 2
    top = w["f_wtop[1]"] != 0
    assert not np.any(np.abs(w["f_wtop[5]"][top] - xc) < st["platen_width"] / 2)
    assert (w["f_wplat[1]"] != 0).sum() > 3


@pytest.mark.slow
def test_platen_case_compares_with_intervals():
    """cases/dem-walled-iso-platen.toml: the stored platen response read with its profiled
    wall, the grains balanced by the forces from the file, and every baseline's skill reported
    with its 95 % interval."""
    from workbench import load_case, run_case

    cases = STUDY.parents[1] / "cases"
    res = run_case(load_case(cases / "dem-walled-iso-platen.toml"), write=False)
    assert res.ok, res.error
    rep = res.report()
    assert "fix wplat (profiled)" in rep["packing"]["walls"]
    assert rep["discrete"]["method"] == "from file"
    c = rep["comparison"]
    print("platen comparison:", c["sigma_l2_rel"],
          {n: (b["skill"]["sigma_l2_rel"], b["skill"]["ci95"]["sigma_l2_rel"])
           for n, b in c["baselines"].items()})
    for b in c["baselines"].values():
        s = b["skill"]
        lo, hi = s["ci95"]["sigma_l2_rel"]
        assert lo <= s["sigma_l2_rel"] <= hi and lo < hi
        assert s["resolved"] == ("beats" if lo > 0 else "loses" if hi < 0 else "not resolved")
    # the numbers studies/dem/README.md states: the theory beats the uniform stress, and not
    # the isotropic or mean-fabric baselines
    assert c["sigma_l2_rel"] == pytest.approx(0.179, abs=0.002)
    b = c["baselines"]
    assert b["uniform"]["skill"]["sigma_l2_rel"] == pytest.approx(0.73, abs=0.005)
    assert b["uniform"]["skill"]["resolved"] == "beats"
    assert b["isotropic"]["skill"]["resolved"] == b["mean_fabric"]["skill"]["resolved"] \
        == "not resolved"


@pytest.mark.slow
def test_regenerate_one_packing_of_each_kind(tmp_path):
    """LAMMPS re-makes seed 1 of every kind with every load (studies/dem/README.md gives the
    full-ensemble command); the files pass the same checks and equal the stored ones."""
    lmp = lammps_executable()
    assert make_packings.main([str(tmp_path), "--seeds", "1", "--lmp", lmp]) == 0
    for kind in KINDS:
        walled = make_packings.KINDS[kind][0]
        new, old = tmp_path / kind / "seed-1", stored(kind)
        states = ["base", *(LOADS + [PLATEN] if walled else [])]
        for state in states:
            check_state(new, state, walled)
        if walled:
            assert_step_carries_its_grains(new)
        for name in sorted(p.name for p in old.iterdir() if p.suffix != ".json"):
            _, a, _ = dump_files.read_dump(new / name)
            _, b, _ = dump_files.read_dump(old / name)
            assert a.keys() == b.keys(), name
            for c in a:
                assert np.allclose(a[c], b[c], rtol=1e-6, atol=1e-9), (name, c)
