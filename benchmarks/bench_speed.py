"""Benchmark: nothing done twice, and the cost of a small run (docs/performance.md, "Speed").

Prints
1. `stressgeo run cases/uniform-compression.toml --no-cache` as a whole process (the small fd
   case): median wall and CPU seconds of 5 runs after a warm-up, and the heavy modules it
   loads (no sympy: the fabric is constant and the load uniform, so nothing is symbolic);
2. the symbolic set-up of the manufactured case (cases/aniso-mms.toml: parse, derivatives,
   manufactured source, numpy forms), first time and again in the same process;
3. for a case run twice with only its backend changed (fd, then mfem), each run in a fresh
   process sharing one on-disk stage cache: the seconds outside the solve, first run and
   second run, for a synthetic packing with the loop fabric and for the manufactured case
   (both orders: mfem's error evaluation, outside the solve, is itself a second or so).

4. reuse inside the solve: the fd factorisation when only the loads change (same process),
   the mfem mesh when only the loads change (a new process, the mesh read from disk).

The whole-process runs remove PYTHONDONTWRITEBYTECODE from their environment, so that, as in
a plain Python, the warm-up run leaves the project's bytecode cached (without it every run
compiles about 0.5 MB of project source first).

Run: .venv/bin/python benchmarks/bench_speed.py
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
HEAVY = ("sympy", "scipy.spatial", "scipy.interpolate", "scipy.special", "scipy.optimize",
         "mfem", "gmsh", "pyvista", "matplotlib")

PACKING_CASE = """
[case]
name = "speed-packing"
[packing]
source = "synthetic"
size = [80.0, 80.0]
seed = 1
[fabric]
estimator = "loop"
M = 80.0
[domain]
shape = "rectangle"
bounds = [25.0, 25.0, 55.0, 55.0]
[loading]
kind = "uniform"
stress = { xx = 1.0, yy = 2.0, xy = 0.0 }
[solver]
backend = "BACKEND"
h = 1.0
[output]
formats = ["json"]
"""


def _child(code: str, env: dict) -> tuple[float, float, str]:
    """Run python code in a fresh process: (wall s, CPU s, its stdout)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run([PY, "-c", code], check=True, capture_output=True, text=True,
                         env=env, cwd=ROOT).stdout
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, out


def small_fd_run(runs: int = 5) -> dict:
    """Whole-process figures of `stressgeo run` on the small fd case."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    with tempfile.TemporaryDirectory() as out:
        # the program as a user runs it (workbench.cli.console: its BLAS settings first)
        code = ("import sys; from workbench.cli.console import main; "
                f"sys.argv = ['stressgeo', 'run', 'cases/uniform-compression.toml', '--out', "
                f"{out!r}, '--no-cache']; rc = main(); "
                f"print(sorted(m for m in {HEAVY!r} if m in sys.modules)); sys.exit(rc)")
        _child(code, env)   # warm-up (file system cache, .pyc)
        rows = [_child(code, env) for _ in range(runs)]
    return {"wall_s": statistics.median(r[0] for r in rows),
            "cpu_s": statistics.median(r[1] for r in rows),
            "cpu_min_s": min(r[1] for r in rows),
            "heavy_modules": rows[-1][2].strip().splitlines()[-1]}


def symbolic_setup() -> dict:
    """Seconds to build the manufactured case's symbolic problem, then again (cached)."""
    code = """
import json, time
from workbench import load_case
from workbench.continuum.problem import Problem
from workbench.run import stages
from workbench.run.runner import Runner
import sympy  # noqa: F401  (the import is not the set-up)
case = load_case("cases/aniso-mms.toml")
out = []
for _ in range(2):
    t0 = time.perf_counter()
    r = Runner(case, cache=False)
    dom = case.domain()
    b = r.loads.boundary(dom)
    fab = stages.estimate_fabric(case, r.registry, r.context)
    Problem(dom, fab, b, *stages.problem_parts(r.loads, dom, fab))
    out.append(time.perf_counter() - t0)
print(json.dumps(out))
"""
    _, _, text = _child(code, {**os.environ})
    first, again = json.loads(text.strip().splitlines()[-1])
    return {"first_s": first, "again_s": again}


def _outside_solve(stages: dict) -> float:
    return sum(v for k, v in stages.items() if k != "solve" and not k.startswith("report"))


def backend_change(text: str, backends=("fd", "mfem")) -> dict:
    """Seconds outside the solve in a first run (empty cache) and a second run in a new
    process with only the backend changed."""
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "STRESSGEO_CACHE_DIR": str(Path(tmp) / "cache")}
        rows = []
        for backend in backends:
            case = Path(tmp) / f"{backend}.toml"
            case.write_text(text.replace("BACKEND", backend))
            code = ("import json; from workbench import run_case; "
                    f"r = run_case({str(case)!r}, write=False); assert r.ok, r.error; "
                    "print(json.dumps([r.stages, r.extra.get('cached_on_disk', [])]))")
            wall, cpu, out = _child(code, env)
            st, disk = json.loads(out.strip().splitlines()[-1])
            rows.append({"backend": backend, "outside_solve_s": _outside_solve(st),
                         "outside_stages": {k: v for k, v in st.items() if k != "solve"
                                            and not k.startswith("report")},
                         "solve_s": st.get("solve", 0.0), "process_wall_s": wall,
                         "process_cpu_s": cpu, "from_disk": disk})
    first, second = rows
    return {"first": first, "second": second,
            "ratio": second["outside_solve_s"] / first["outside_solve_s"]}


def factor_reuse() -> dict:
    """The fd solve of aniso-mms, then the same case with other boundary values (the same
    matrix) in the same process: solve-stage seconds, the factorisation reused or not."""
    code = """
import json, time, tomllib, copy
from workbench import load_case, run_case
raw = tomllib.loads(open("cases/aniso-mms.toml").read())
raw["output"] = {"formats": ["json"]}
other = copy.deepcopy(raw)
other["loading"]["psi"] = "exp(0.5*x)*sin(y) + x*y**2"
out = []
for cache in (False, True):
    a = run_case(load_case(copy.deepcopy(raw)), write=False, cache=cache)
    b = run_case(load_case(copy.deepcopy(other)), write=False, cache=cache)
    out.append([a.stages["solve"], b.stages["solve"], b.extra.get("reused_stages", []),
                b.errors["sigma_l2_rel"]])
print(json.dumps(out))
"""
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "STRESSGEO_CACHE_DIR": str(Path(tmp) / "cache")}
        _, _, text = _child(code, env)
    (a0, b0, _, e0), (a1, b1, reused, e1) = json.loads(text.strip().splitlines()[-1])
    return {"no_cache": [a0, b0], "cache": [a1, b1], "reused": reused,
            "same_error": e0 == e1}


def mesh_reuse() -> dict:
    """mfem (h = 0.05, p = 3) on aniso-mms twice, each in a new process sharing one on-disk
    cache, the second with other boundary values: the mesh seconds of each, and what the
    second read from disk."""
    text = mms_case_text().replace('backend = "BACKEND"\nh = 0.02',
                                   'backend = "mfem"\nh = 0.05\norder = 3')
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "STRESSGEO_CACHE_DIR": str(Path(tmp) / "cache")}
        for k, psi in enumerate(("exp(0.5*x)*cos(y) + x**2*y", "exp(0.5*x)*sin(y) + x*y**2")):
            case = Path(tmp) / f"m{k}.toml"
            case.write_text(text.replace('psi = "exp(0.5*x)*cos(y) + x**2*y"', f'psi = "{psi}"'))
            code = ("import json; from workbench import run_case; "
                    f"r = run_case({str(case)!r}, write=False); assert r.ok, r.error; "
                    "print(json.dumps([r.solution.info['mesh_seconds'], "
                    "r.extra.get('cached_on_disk', [])]))")
            _, _, out = _child(code, env)
            rows.append(json.loads(out.strip().splitlines()[-1]))
    return {"mesh_s": [rows[0][0], rows[1][0]], "from_disk": rows[1][1]}


def mms_case_text() -> str:
    text = (ROOT / "cases" / "aniso-mms.toml").read_text()
    text = text.replace('backend = "fd"', 'backend = "BACKEND"')
    return text.replace('formats = ["json", "vtu"]', 'formats = ["json"]')


def _largest(stages: dict, n: int = 2) -> str:
    top = sorted(stages.items(), key=lambda kv: -kv[1])[:n]
    return ", ".join(f"{k} {v:.3f} s" for k, v in top)


def main() -> dict:
    fd = small_fd_run()
    print(f"small fd case, whole process (median of 5): wall {fd['wall_s']:.3f} s, "
          f"CPU {fd['cpu_s']:.3f} s (least {fd['cpu_min_s']:.3f} s); heavy modules loaded: "
          f"{fd['heavy_modules']}")
    sym = symbolic_setup()
    print(f"symbolic set-up of aniso-mms: first {sym['first_s']:.4f} s, again in the same "
          f"process {sym['again_s']:.4f} s")
    out = {"small_fd": fd, "symbolic": sym}
    for label, text, order in (
            ("packing (synthetic 80x80, loop fabric)", PACKING_CASE, ("fd", "mfem")),
            ("manufactured (aniso-mms)", mms_case_text(), ("fd", "mfem")),
            ("manufactured (aniso-mms), mfem first", mms_case_text(), ("mfem", "fd"))):
        b = backend_change(text, order)
        f, s = b["first"], b["second"]
        print(f"{label}: outside the solve, first run ({f['backend']}) "
              f"{f['outside_solve_s']:.3f} s, second run ({s['backend']}) "
              f"{s['outside_solve_s']:.3f} s = {100 * b['ratio']:.1f} % "
              f"(from disk: {', '.join(s['from_disk']) or 'nothing'}); largest outside the "
              f"solve: {_largest(s['outside_stages'])}")
        out[label] = b
    fr = factor_reuse()
    print(f"fd aniso-mms, then other boundary values in the same process: solve stage "
          f"{fr['no_cache'][0]:.3f} s then {fr['no_cache'][1]:.3f} s without the cache, "
          f"{fr['cache'][0]:.3f} s then {fr['cache'][1]:.3f} s with it (reused: "
          f"{', '.join(fr['reused'])}; same error: {fr['same_error']})")
    mr = mesh_reuse()
    print(f"mfem aniso-mms (h = 0.05, p = 3), then other boundary values in a new process: mesh "
          f"{mr['mesh_s'][0]:.3f} s, then {mr['mesh_s'][1]:.4f} s (from disk: "
          f"{', '.join(mr['from_disk'])})")
    out.update(factor_reuse=fr, mesh_reuse=mr)
    return out


if __name__ == "__main__":
    main()


@pytest.mark.slow
def test_speed_claims():
    r = main()
    # CPU, not wall: on a shared machine wall time measures the other tenants (the README
    # gives both). 1.3 s of CPU before the light imports; now medians of 0.64-0.95 s and
    # least-of-five 0.6-0.85 s at load averages 7-10 (contention inflates CPU time too)
    assert r["small_fd"]["cpu_min_s"] < 0.9 and r["small_fd"]["cpu_s"] < 1.0
    assert "sympy" not in r["small_fd"]["heavy_modules"]
    assert r["symbolic"]["again_s"] < 0.2 * r["symbolic"]["first_s"]
    # the second run reads the fabric, verdict, validation, loading and problem back and
    # does only what the new solution needs (mfem's error evaluation, about 0.06 s): 1.7 %,
    # 9.6 % and 1.6 % measured on a quiet machine (README)
    for label in ("packing (synthetic 80x80, loop fabric)", "manufactured (aniso-mms)",
                  "manufactured (aniso-mms), mfem first"):
        assert r[label]["ratio"] < 0.2, label
    # nothing symbolic is redone, validation included: the second run does not even
    # import sympy
    assert r["manufactured (aniso-mms)"]["second"]["from_disk"] == [
        "fabric", "verdict", "validation", "loading", "fabric summary", "problem"]
    fr = r["factor_reuse"]
    assert fr["reused"][-1] == "factorisation" and fr["same_error"]
    assert fr["cache"][1] < 0.7 * fr["no_cache"][1]
    mr = r["mesh_reuse"]
    assert "mesh" in mr["from_disk"] and mr["mesh_s"][1] < 0.2 * mr["mesh_s"][0]
