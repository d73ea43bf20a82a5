"""Stability stress tests of the mfem backend: one row per case with the σ error (where the
exact solution is known), the residual, the condition estimate and the warnings.

Rows: anisotropy λmax/λmin from 1 to 1e6 and nearly degenerate fabrics (1e10 and 1e17:
refused, the verdict calls λmin = 1e-10 degenerate and 1e-17 is lost to rounding); p = 8 on a fine
mesh; a thin 1 × 0.01 strip and a skewed parallelogram (distorted unstructured elements);
loads ψ × 1e-12 … 1e12 (the solution must scale exactly); a rotated fabric, ψ and disk (σ
must rotate with them); loop fabrics of a synthetic packing at small M (noisy F)."""

from __future__ import annotations

import math

import numpy as np

from .problems import PSI

ROT = 30.0


def fabric(kappa: float, angle: float = ROT) -> dict:
    """F = R diag(1, 1/κ) Rᵀ with R the rotation by ``angle`` degrees."""
    c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
    lo = 1.0 / kappa
    return {"Fxx": repr(c * c + lo * s * s), "Fxy": repr(c * s * (1 - lo)),
            "Fyy": repr(s * s + lo * c * c)}


def _case(domain: dict, fab: dict, psi: str = PSI, **solver) -> dict:
    return {"case": {"name": "stability"}, "domain": domain,
            "fabric": {"estimator": "expression", **fab},
            "loading": {"kind": "exact", "psi": psi},
            "solver": {"backend": "mfem", **solver}}


SQUARE = {"shape": "rectangle", "bounds": [0.0, 0.0, 1.0, 1.0]}


def _row(name: str, res, allowed: bool = False, **extra) -> dict:
    sol = res.solution
    info = sol.info if sol is not None else {}
    return {"case": name, "ok": res.ok, "error": str(res.error) if res.error else None,
            "sigma_error": (res.errors or {}).get("sigma_l2_rel"),
            "residual": None if sol is None else sol.residual,
            "condition": info.get("condition_estimate"),
            "warnings": info.get("warnings", []), "allowed": allowed, **extra}


def cheap_cases() -> list[tuple[str, dict, bool]]:
    """(name, case, failure allowed) of the rows the fast suite runs."""
    rows = [(f"anisotropy 1e{k}", _case(SQUARE, fabric(10.0 ** k), h=0.25, order=6,
                                        structured=True), False) for k in (0, 2, 4, 6)]
    rows.append(("nearly degenerate 1e10", _case(SQUARE, fabric(1e10), h=0.25, order=6,
                                                 structured=True), True))
    rows.append(("degenerate 1e17 (refused)", _case(SQUARE, fabric(1e17), h=0.25, order=6,
                                                    structured=True), True))
    rows.append(("thin strip 1 x 0.01", _case({"shape": "rectangle",
                                                "bounds": [0.0, 0.0, 1.0, 0.01]},
                                               fabric(4.0), h=0.01, order=4,
                                               structured=True), False))
    rows.append(("skewed parallelogram", _case({"shape": "polygon", "vertices": [
        [0.0, 0.0], [1.0, 0.0], [1.9, 0.45], [0.9, 0.45]]}, fabric(4.0), h=0.15, order=5),
        False))
    return rows


def slow_cases() -> list[tuple[str, dict, bool]]:
    return [("p = 8, 16 x 16", _case(SQUARE, fabric(4.0), h=1 / 16, order=8,
                                     structured=True), False),
            ("anisotropy 1e6, p = 8, 8 x 8", _case(SQUARE, fabric(1e6), h=1 / 8, order=8,
                                                   structured=True), False)]


def load_scaling(scales=(1.0, 1e-12, 1e-6, 1e6, 1e12)) -> list[dict]:
    """ψ × s for each s: the dofs must be s times those of s = 1 to rounding."""
    from workbench import load_case, run_case

    base = None
    rows = []
    for s in scales:
        res = run_case(load_case(_case(SQUARE, fabric(4.0), psi=f"{s!r}*({PSI})", h=0.5,
                                       order=6, structured=True)), write=False)
        psi = res.solution.psi_coef / s
        base = psi if base is None else base
        dev = float(np.abs(psi - base).max() / np.abs(base).max())
        rows.append(_row(f"load x {s:g}", res, scale_deviation=dev))
    return rows


def rotation(angle: float = 40.0, order: int = 6) -> dict:
    """The disk problem with F and ψ rotated by ``angle``: σ_rot(Rx) = R σ(x) Rᵀ, compared at
    points inside, relative to the size of σ (and the discretisation error)."""
    import sympy as sp

    from workbench import load_case, run_case
    from workbench.fields.expressions import X, Y

    disk = {"shape": "disk", "center": [0.0, 0.0], "radius": 1.0}
    c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
    psi = sp.sympify(PSI, locals={"x": X, "y": Y})
    rpsi = str(psi.subs({X: c * X + s * Y, Y: -s * X + c * Y}, simultaneous=True))  # ψ(Rᵀx)
    a = run_case(load_case(_case(disk, fabric(4.0, ROT), h=0.25, order=order)), write=False)
    b = run_case(load_case(_case(disk, fabric(4.0, ROT + angle), psi=rpsi, h=0.25,
                                 order=order)),
                 write=False)
    rng = np.random.default_rng(1)
    r, t = 0.9 * np.sqrt(rng.random(200)), 2 * np.pi * rng.random(200)
    x = np.column_stack([r * np.cos(t), r * np.sin(t)])
    R = np.array([[c, -s], [s, c]])
    sa = a.solution.stress(x)
    sb = b.solution.stress(x @ R.T)
    Sa = np.stack([np.stack([sa[:, 0], sa[:, 2]], -1), np.stack([sa[:, 2], sa[:, 1]], -1)], -2)
    Sr = R @ Sa @ R.T
    Sb = np.stack([np.stack([sb[:, 0], sb[:, 2]], -1), np.stack([sb[:, 2], sb[:, 1]], -1)], -2)
    dev = float(np.linalg.norm(Sb - Sr) / np.linalg.norm(Sr))
    row = _row(f"rotated by {angle:g} deg", b, rotation_deviation=dev)
    row["sigma_error_unrotated"] = a.errors["sigma_l2_rel"]
    return row


def noisy_fabric(Ms=(10.0, 20.0, 40.0)) -> list[dict]:
    """Loop fabrics of a synthetic packing at small M, uniform compression, mfem p = 4."""
    from workbench import load_case, run_case

    rows = []
    for M in Ms:
        case = {"case": {"name": "stability-noisy"},
                "packing": {"source": "synthetic", "size": [60.0, 60.0], "seed": 3},
                "fabric": {"estimator": "loop", "M": M},
                "domain": {"shape": "packing", "region": "box"},
                "loading": {"kind": "uniform", "stress": {"xx": 1.0, "yy": 1.0, "xy": 0.0}},
                "solver": {"backend": "mfem", "h": 8.0, "order": 4}}
        res = run_case(load_case(case), write=False)
        rows.append(_row(f"loop fabric M = {M:g}", res, allowed=True))
    return rows


def run_rows(slow: bool = False) -> list[dict]:
    from workbench import load_case, run_case

    rows = []
    for name, case, allowed in cheap_cases() + (slow_cases() if slow else []):
        rows.append(_row(name, run_case(load_case(case), write=False), allowed))
    rows += load_scaling()
    rows.append(rotation())
    if slow:
        rows += noisy_fabric()
    return rows


def table(rows: list[dict]) -> str:
    def f(v):
        return "-" if v is None else f"{v:.2e}"

    lines = ["| case | ok | σ error | residual | condition | notes |", "|---|---|---|---|---|---|"]
    for r in rows:
        notes = "; ".join(r["warnings"])
        for k in ("scale_deviation", "rotation_deviation"):
            if k in r:
                notes += f"{k.replace('_', ' ')} {r[k]:.1e}"
        if r["error"]:
            notes += ("refused: " if r["allowed"] else "FAILED: ") + r["error"][:90]
        lines.append(f"| {r['case']} | {'yes' if r['ok'] else 'no'} | {f(r['sigma_error'])} | "
                     f"{f(r['residual'])} | {f(r['condition'])} | {notes} |")
    return "\n".join(lines)
