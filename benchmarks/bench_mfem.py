"""Error against seconds for the mfem backend, and the comparison with the accuracy bar.

    /work/main/.venv/bin/python benchmarks/bench_mfem.py [--quick]

Two problems, both manufactured (ψ = exp(0.5x) cos y + x²y, source derived symbolically):

* ``iso-square``: isotropic F = δ on the unit square, on the bar's mesh (a structured n×n grid,
  each square split into two triangles; n = 8 is the bar's 8×8 grid);
* ``aniso-rect``: the variable anisotropic fabric of cases/aniso-mms.toml on the 2×1 rectangle,
  unstructured gmsh meshes.

Default backend settings (direct sparse LU after static condensation of the bubble dofs; the
dofs column counts the uncondensed unknowns w + interior ψ, as the bar does). Every row is
the best of three runs after a warm-up (first-import costs excluded). Columns:
mesh + space setup, assembly, linear solve (factorisation + triangular solves), total solve
stage, σ relative L2 error. The bar: σ error 9e-8 with p = 6 on the 8×8 grid, 4610
unknowns, 0.07 s; the fastest peer: σ error 1e-6 in 0.007 s. The bar's ψ is not stated, so
its error column is not strictly comparable; the unknown count is.
"""

from __future__ import annotations

import argparse
import time

import pytest

from workbench import load_case, run_case

PSI = "exp(0.5*x)*cos(y) + x**2*y"
ISO = {"estimator": "expression", "Fxx": "1", "Fxy": "0", "Fyy": "1"}
ANISO = {"estimator": "expression", "Fxx": "1 + 0.3*x", "Fxy": "0.1*sin(y)", "Fyy": "0.6"}


def case(bounds, fabric, h, p, **solver) -> dict:
    return {"case": {"name": "bench"}, "domain": {"shape": "rectangle", "bounds": bounds},
            "fabric": fabric, "loading": {"kind": "exact", "psi": PSI},
            "solver": {"backend": "mfem", "h": h, "order": p, **solver}}


def measure(c: dict, repeat: int = 3) -> dict:
    best = None
    loaded = load_case(c)
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = run_case(loaded, write=False, cache=False)   # timed: nothing reused
        wall = time.perf_counter() - t0
        if not res.ok:
            raise SystemExit(f"benchmark case failed: {res.error}")
        i = res.solution.info
        row = {"dofs": res.solution.dofs, "elements": i["elements"],
               "setup": i["mesh_seconds"] + i["space_seconds"],
               "assembly": i["assembly_seconds"], "solve": i["solve_seconds"],
               "stage": res.stages["solve"], "wall": wall,
               "psi": res.errors["psi_l2_rel"], "sigma": res.errors["sigma_l2_rel"]}
        if best is None or row["stage"] < best["stage"]:
            best = row
    return best


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer rows")
    args = ap.parse_args(argv)
    measure(case([0, 0, 1, 1], ISO, 0.25, 2), repeat=1)  # warm-up: imports, MFEM init
    head = (f"{'problem':<11} {'p':>2} {'h':>7} {'elems':>6} {'dofs':>7} {'setup s':>8} "
            f"{'asm s':>7} {'solve s':>8} {'stage s':>8} {'psi err':>9} {'sigma err':>9}")
    print(head)
    print("-" * len(head))
    iso_rows = [(6, 8), (4, 8), (8, 4), (6, 4), (5, 4), (3, 16), (4, 16), (6, 16)]
    aniso_rows = [(3, 0.1), (4, 0.1), (6, 0.25), (6, 0.125), (8, 0.25), (4, 0.05)]
    if args.quick:
        iso_rows, aniso_rows = iso_rows[:4], aniso_rows[:3]
    results = {}
    for p, n in iso_rows:
        r = measure(case([0, 0, 1, 1], ISO, 1.0 / n, p, structured=True))
        results[("iso", p, n)] = r
        _print("iso-square", p, f"1/{n}", r)
    for p, h in aniso_rows:
        r = measure(case([0, 0, 2, 1], ANISO, h, p))
        _print("aniso-rect", p, f"{h:g}", r)
    bar = results.get(("iso", 6, 8))
    if bar is not None:
        print()
        print("bar: p = 6, 8x8 grid, 4610 unknowns, sigma err 9e-08, 0.07 s; "
              "fastest peer: sigma err 1e-06 in 0.007 s")
        print(f"this backend, same mesh and p: {bar['dofs']} unknowns, sigma err "
              f"{bar['sigma']:.2e}, assembly {bar['assembly']:.4f} s + solve "
              f"{bar['solve']:.4f} s = {bar['assembly'] + bar['solve']:.4f} s "
              f"(whole solve stage incl. meshing {bar['stage']:.4f} s)")
    return results


def _print(name, p, h, r) -> None:
    print(f"{name:<11} {p:>2} {h:>7} {r['elements']:>6} {r['dofs']:>7} {r['setup']:>8.4f} "
          f"{r['assembly']:>7.4f} {r['solve']:>8.4f} {r['stage']:>8.4f} {r['psi']:>9.2e} "
          f"{r['sigma']:>9.2e}")


if __name__ == "__main__":
    main()


@pytest.mark.slow
def test_mfem_error_versus_time():
    results = main([])
    # p = 6 on the 8x8 grid reaches the accuracy the README states (sigma error < 1e-8),
    # and on the 4x4 grid the error falls with every order from 5 to 8 (p-convergence)
    assert results[("iso", 6, 8)]["sigma"] < 1e-8
    errs = [results[("iso", p, 4)]["sigma"] for p in (5, 6, 8)]
    assert errs[0] > errs[1] > errs[2]
