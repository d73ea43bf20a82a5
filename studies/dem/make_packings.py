"""Make the DEM ensemble: static frictional disk packings and their responses to extra loads.

    python studies/dem/make_packings.py OUT [--kinds K,K] [--seeds 1-10] [--n 2000] [--prune]
        [--loads point,patch,traction,wave,platen] [--jobs 2] [--lmp PATH]

Each packing goes to ``OUT/<kind>/seed-<s>/``: the LAMMPS input it ran (``in.base``; one run
makes the base state and, walled, every load), the relaxed states (``<state>.atoms``,
``.contacts``, ``.walls``, ``<load>.load``, see ``lammps_inputs``), for every load
``response-<load>.contacts`` and ``.walls`` (the loaded minus the unloaded forces,
``dump_files.response_contacts``), and ``summary.json``: the protocol, the ``STATE`` numbers
LAMMPS printed for each state (kinetic energy, largest net force over the mean contact force,
pressure tensor, wall forces), the wall-clock and CPU seconds of the run, and facts counted
from the files with numpy (grains, area fraction, z, force balance per grain, tensile normal
forces). Kinds (``KINDS``): ``periodic-iso``, ``periodic-biaxial``,
``walled-iso``, ``walled-shear``; the loads act on the walled kinds only (they need a top wall).
The ``platen`` load is a rigid stepped platen (``lammps_inputs.platen``): its block is a wall
fix of its own, ``f_wplat`` in the ``.walls`` dumps, whose contact points the response moves
with their grains (``PROFILED``); its step and force are in the summary (``platen_*``).
A packing whose ``summary.json`` exists is skipped (delete the folder to redo it).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import dump_files  # noqa: E402
import lammps_inputs as decks  # noqa: E402

PRESSURE = 5.0
#: kind -> (walls?, the protocol's one parameter: biaxial y strain or simple-shear strain)
KINDS = {
    "periodic-iso": (False, 0.0),
    "periodic-biaxial": (False, 0.05),
    "periodic-shear": (False, 0.10),      # a tilted (triclinic) cell: lammps_inputs.periodic_shear
    "walled-iso": (True, 0.0),
    "walled-shear": (True, 0.10),
}
#: load size: a fraction of the top wall's force P L (point, patch, traction; L the width of
#: the jammed box at area fraction 0.8), of P per grain (wave), or the depth of the platen's
#: step in mean diameters (platen)
LOAD_SIZE = {"point": 0.02, "patch": 0.05, "traction": 0.03, "wave": 0.3, "platen": 0.01}
#: wall fixes whose surface has a profile (their contact points move with the grains)
PROFILED = ("f_wplat",)


def lammps_seed(seed: int) -> int:
    """The LAMMPS random seed of packing seed ``seed`` (positive, distinct per seed)."""
    return 20261 + 7919 * seed


def find_lmp(given: str | None) -> str:
    if given:
        return given
    here = Path(sys.executable).parent / "lmp"
    found = str(here) if here.exists() else shutil.which("lmp")
    if not found:
        raise SystemExit("no lmp executable: pip install 'stressgeo[dem]' or pass --lmp PATH")
    return found


def run_deck(lmp: str, folder: Path, name: str, text: str) -> tuple[list[str], float]:
    """Run one LAMMPS input in ``folder``; its STATE/WALL lines and the wall-clock seconds.
    A run whose log already holds its STATE line, for the same input, is not repeated."""
    deck, log_file, sec_file = (folder / f"in.{name}", folder / f"log.{name}",
                                folder / f"seconds.{name}")
    if (deck.exists() and deck.read_text() == text and sec_file.exists()
            and "STATE " in log_file.read_text()):
        seconds = float(sec_file.read_text())
    else:
        deck.write_text(text)
        t0 = time.perf_counter()
        proc = subprocess.run([lmp, "-in", deck.name, "-log", log_file.name, "-screen",
                               "none", "-nocite"], cwd=folder, capture_output=True, text=True)
        seconds = time.perf_counter() - t0
        log = log_file.read_text() if log_file.exists() else ""
        if proc.returncode != 0 or "ERROR" in log:
            err = [s for s in log.splitlines() if "ERROR" in s] or [proc.stderr[-500:]]
            raise RuntimeError(f"{deck}: LAMMPS failed: {err[0]}")
        sec_file.write_text(f"{seconds:.1f}\n")
    keep = [s for s in log_file.read_text().splitlines()
            if s.startswith(("STATE ", "WALL ", "PLATEN ", "NOLOAD "))]
    return keep, seconds


def cpu_seconds(folder: Path, name: str) -> float:
    """CPU seconds of one LAMMPS run from its log: each run's loop time times its CPU use."""
    lines = (folder / f"log.{name}").read_text().splitlines()
    total = 0.0
    for k, s in enumerate(lines):
        if s.startswith("Loop time of "):
            use = next((x for x in lines[k + 1:k + 4] if "% CPU use" in x), "100% CPU")
            total += float(s.split()[3]) * float(use.split("%")[0]) / 100
    return round(total, 1)


def state_numbers(lines: list[str]) -> dict:
    line = next(s for s in lines if s.startswith("STATE "))
    vals = [float(v) for v in line.split()[2:]]
    return dict(zip(decks.THERMO, vals, strict=True))


def make_packing(lmp: str, out: Path, kind: str, seed: int, n: int, loads: list[str],
                 mat: decks.Material) -> dict:
    folder = out / kind / f"seed-{seed}"
    if (folder / "summary.json").exists():
        return json.loads((folder / "summary.json").read_text())
    folder.mkdir(parents=True, exist_ok=True)
    walls, param = KINDS[kind]
    s = lammps_seed(seed)
    area = np.pi / 4 * n * mat.mean_d2
    width = (area / 0.80) ** 0.5                  # the load scale: about the jammed width
    scale = {"wave": PRESSURE, "platen": 1.0}
    amps = {ld: LOAD_SIZE[ld] * scale.get(ld, PRESSURE * width) for ld in loads}
    deck = (decks.walled(n, s, PRESSURE, param, mat, decks.loads(loads, amps, mat)) if walls
            else decks.periodic(n, s, PRESSURE, param, mat))
    if kind == "periodic-shear":
        deck = decks.periodic_shear(n, s, PRESSURE, param, mat)
    lines, sec = run_deck(lmp, folder, "base", deck)
    found = {ln.split()[1]: ln for ln in lines if ln.startswith("STATE ")}
    states = {name: state_numbers([ln]) for name, ln in found.items()}
    states["base"] |= {"seconds": round(sec, 1), "cpu_seconds": cpu_seconds(folder, "base")}
    wall_file = (lambda st: folder / f"{st}.walls") if walls else (lambda st: None)
    facts = {"base": dump_files.grain_facts(folder / "base.atoms", folder / "base.contacts",
                                            wall_file("base"))}
    ref = "base"
    for k, load in enumerate(loads if walls else []):
        if load not in states:       # the run stopped before it (lammps_inputs.loads)
            why = next((" ".join(ln.split()[2:]) for ln in lines
                        if ln.startswith("NOLOAD ")), "LAMMPS did not reach it")
            why = f"the run stopped at the {load} load after {ref}: {why}"
            states |= {ld: {"made": False, "why": why} for ld in loads[k:]}
            break
        states[load]["amplitude"] = amps[load]
        applied = folder / f"{load}.load"
        facts[load] = dump_files.grain_facts(folder / f"{load}.atoms",
                                             folder / f"{load}.contacts",
                                             folder / f"{load}.walls",
                                             applied if applied.exists() else None)
        dump_files.response_contacts(folder / f"{ref}.contacts", folder / f"{load}.contacts",
                                     folder / f"response-{load}.contacts",
                                     folder / "base.contacts")
        dump_files.response_walls(folder / f"{ref}.walls", folder / f"{load}.walls",
                                  folder / f"response-{load}.walls", folder / "base.walls",
                                  folder / "base.atoms", PROFILED,
                                  (folder / f"{ref}.atoms", folder / f"{load}.atoms"))
        if load == "platen":
            states[load] |= platen_numbers(lines)
        states[load]["reference"] = ref
        states[load]["reference_shift_max"] = dump_files.max_shift(folder / "base.atoms",
                                                                   folder / f"{ref}.atoms")
        ref = f"rest-{load}"
    summary = {"kind": kind, "seed": seed, "lammps_seed": s, "grains": n,
               "pressure": PRESSURE, "protocol_parameter": param, "walls": walls,
               "material": mat.__dict__, "states": states, "facts": facts}
    tmp = folder / "summary.json.tmp"
    tmp.write_text(json.dumps(summary, indent=1) + "\n")
    tmp.replace(folder / "summary.json")
    return summary


def platen_numbers(lines: list[str]) -> dict:
    """The platen's step (depth, width) and its force on the grains, from the PLATEN line."""
    line = next(s for s in lines if s.startswith("PLATEN "))
    keys = ("platen_depth", "platen_width", "platen_fx", "platen_fy")
    return dict(zip(keys, (float(v) for v in line.split()[1:]), strict=True))


def stored(name: str) -> bool:
    """Whether a packing's file is one that studies/dem/data keeps (``--prune``): the base
    state, the responses, the applied loads and the summary."""
    return (name.startswith(("base.", "response-")) or name.endswith(".load")
            or name == "summary.json")


def prune(folder: Path) -> None:
    for f in folder.iterdir():
        if not stored(f.name):
            f.unlink()


def seeds_of(text: str) -> list[int]:
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(v) for v in text.split(",")]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--kinds", default=",".join(KINDS))
    ap.add_argument("--seeds", default="1-10", help="e.g. 1-10 or 1,4")
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--loads", default=",".join(decks.LOADS))
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--lmp", default=None)
    ap.add_argument("--prune", action="store_true",
                    help="keep only the files studies/dem/data stores (base state, responses, "
                         "loads, summary)")
    args = ap.parse_args(argv)
    kinds = [k for k in args.kinds.split(",") if k]
    bad = [k for k in kinds if k not in KINDS]
    if bad:
        ap.error(f"--kinds: unknown {', '.join(bad)}; expected {', '.join(KINDS)}")
    loads = [x for x in args.loads.split(",") if x]
    lmp = find_lmp(args.lmp)
    jobs = [(k, s) for s in seeds_of(args.seeds) for k in kinds]
    with ThreadPoolExecutor(args.jobs) as pool:
        done = pool.map(lambda ks: make_packing(lmp, args.out, ks[0], ks[1], args.n, loads,
                                                decks.Material()), jobs)
        for summary in done:
            if args.prune:
                prune(args.out / summary["kind"] / f"seed-{summary['seed']}")
            f = summary["facts"]["base"]
            secs = sum(st.get("cpu_seconds", 0.0) for st in summary["states"].values())
            print(f"{summary['kind']} seed {summary['seed']}: {f['grains']} grains, "
                  f"phi {f['area_fraction']:.4f}, z {f['z']:.3f}, "
                  f"balance max {f['balance_max']:.1e}, {secs:.0f} CPU s", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
