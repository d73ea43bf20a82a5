"""The case's formulas evaluated where they will be used, before anything runs.

A formula can be valid arithmetic and still useless: ``sqrt(x - 2)`` is complex on a unit
square, ``log(x)`` is infinite on its left side, ``1/(x - 0.3)`` as a traction cannot be
integrated along the boundary. Each formula of the case (analytic fabric, ψ, the right-hand
side, tractions) is evaluated on the domain's sample points (a grid inside, dense points on
the boundary) and the first point where it is complex, infinite or NaN is named with the key.
Tractions must also be integrable along each loaded part (docs/theory.md §5 integrates them).
The fabric and ψ are differentiated twice by the equation (docs/theory.md §4), so a kink or jump
of abs, sign, heaviside, min or max inside the domain is refused: a derivative would hold a
delta. Formulas are evaluated by their numeric form (workbench.fields.expressions.numeric), and
sympy is asked only when a switching function's argument changes sign in the domain, so
checking a case without symbolic work needs no sympy.
"""

from __future__ import annotations

import warnings

import numpy as np

from workbench.continuum.boundary_data import ExpressionTraction
from workbench.errors import CaseError, abbreviate
from workbench.fields.expressions import NUMPY_MODULES, NumericExpression, numeric
from workbench.geometry.domain import Arc, Domain, Piece

#: boundary samples per piece; interior grid points along the longer side
BOUNDARY_SAMPLES = 257
INTERIOR_SAMPLES = 40
#: relative change of ∫|t| under refinement beyond which a traction is called singular
SINGULAR_CHANGE = 1e-2
#: largest magnitude of a formula's value: a solve squares values (norms, errors, ψ/h²), so
#: 1e300 is finite but overflows there
MAX_VALUE = 1e100


def check_points(domain: Domain) -> tuple[np.ndarray, np.ndarray]:
    """Where formulas are checked: interior grid points and boundary points (piece ends
    included) of the domain."""
    from workbench.continuum.verdict import sample_points as grid

    inside, _ = grid(domain, INTERIOR_SAMPLES)
    return inside, domain.boundary_points(BOUNDARY_SAMPLES)


def first_bad(values, points: np.ndarray) -> str | None:
    """'nan at (x, y) = (..)' (or infinite, complex) for the first bad value, or None."""
    v = np.broadcast_to(np.asarray(values), (len(points),) + np.shape(values)[1:])
    v = v.reshape(len(points), -1)
    imag = np.abs(v.imag) > 1e-12 * np.maximum(1.0, np.abs(v.real)) if np.iscomplexobj(v) \
        else np.zeros(v.shape, dtype=bool)
    real = v.real if np.iscomplexobj(v) else v.astype(float)
    with np.errstate(invalid="ignore"):
        wrong = ~(np.abs(real) <= MAX_VALUE) | imag
    bad = wrong.any(axis=1)
    if not bad.any():
        return None
    k = int(np.argmax(bad))
    row = v[k]
    j = int(np.argmax(wrong[k]))
    what = (f"complex ({complex(row[j]):.4g})" if imag[k, j] else
            "NaN" if np.isnan(real[k, j]) else f"infinite ({float(real[k, j])})"
            if not np.isfinite(real[k, j]) else
            f"too large ({float(real[k, j]):.4g}; at most {MAX_VALUE:g} in magnitude)")
    x, y = points[k]
    return f"{what} at (x, y) = ({x:.6g}, {y:.6g})"


def evaluate(form: NumericExpression, points: np.ndarray, theta: np.ndarray | None = None):
    """Values of the formula at points, complex where it is complex (a complex constant
    part); NaN where it cannot be evaluated (an error inside numpy)."""
    env = {"x": points[:, 0], "y": points[:, 1],
           "theta": np.zeros(len(points)) if theta is None else theta}
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            out = np.asarray(form.value(env) if callable(form.value) else form.value)
        except (ArithmeticError, TypeError, ValueError):
            out = np.full(len(points), np.nan)
    return np.broadcast_to(out, (len(points),))


#: function classes that expressions derived from a case's expressions may hold (a DiracDelta
#: only where its argument keeps one sign in the domain: it is zero there)
_DERIVED_OK = {"sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh",
               "exp", "log", "Abs", "sign", "Heaviside", "Min", "Max", "DiracDelta"}
_KINK = "a kink or jump of abs, sign, heaviside, min or max"


def _changes_sign(values: np.ndarray) -> bool:
    v = np.real(np.asarray(values, dtype=complex))
    v = v[np.isfinite(v)]
    return bool((v < 0).any() and (v > 0).any())


def _near_zero(values: np.ndarray, points: np.ndarray) -> str:
    v = np.abs(np.real(np.asarray(values, dtype=complex)))
    x, y = points[int(np.nanargmin(np.where(np.isfinite(v), v, np.inf)))]
    return f"(x, y) = ({x:.6g}, {y:.6g})"


def _values(expr, points: np.ndarray) -> np.ndarray:
    from workbench.fields.expressions import lambdify_xy

    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return np.real(np.asarray(lambdify_xy(expr)(points[:, 0], points[:, 1]),
                                  dtype=complex))


def _zero_set(arg, points: np.ndarray, a: np.ndarray, pairs: int = 400) -> np.ndarray:
    """Points where arg = 0, by bisection between sample points of opposite sign and their
    nearest neighbour of the other sign."""
    from scipy.spatial import cKDTree

    neg, pos = points[a < 0], points[a > 0]
    neg = neg[:: max(len(neg) // pairs, 1)]
    lo, hi = neg, pos[cKDTree(pos).query(neg)[1]]
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        below = _values(arg, mid) < 0
        lo, hi = np.where(below[:, None], mid, lo), np.where(below[:, None], hi, mid)
    return 0.5 * (lo + hi)


def _vanishes(expr, delta, points: np.ndarray, a: np.ndarray) -> bool:
    """Whether c·δ(a), the delta's term in expr, is zero: c vanishes where a does (|u|³ is
    twice differentiable though sympy writes 6u²δ(u) in its second derivative). A derivative
    of a delta (δ'(a), from a jump) is never taken as zero."""
    import sympy as sp

    if len(delta.args) > 1 and delta.args[1] != 0:
        return False
    c = sp.expand(expr).coeff(delta)
    if c.has(sp.DiracDelta):
        return False
    scale = max(1.0, float(np.nanmax(np.abs(_values(c, points)), initial=0.0)))
    on = np.abs(_values(c, _zero_set(delta.args[0], points, a)))
    return bool(np.all(np.isfinite(on)) and on.max(initial=0.0) <= 1e-8 * scale)


def delta_in_domain(expr, points: np.ndarray):
    """The first term c·δ(a) of a sympy expression that is not zero in the domain (a changes
    sign on the points and c does not vanish where a does), with the point nearest to it;
    None when there is none."""
    import sympy as sp

    for delta in sorted(expr.atoms(sp.DiracDelta), key=str):
        a = _values(delta.args[0], points)
        if _changes_sign(a) and not _vanishes(expr, delta, points, a):
            return delta, _near_zero(a, points)
    return None


def check_smooth(text, points: np.ndarray, key: str, file: str, order: int = 2) -> None:
    """Require the formula to have ``order`` derivatives in the domain that are functions:
    no kink or jump (a derivative with a delta) where a switching argument changes sign on
    the points. Formulas without such a sign change need no sympy."""
    form = numeric(text)
    if not any(_changes_sign(evaluate(s, points)) for s in form.switches):
        return
    import sympy as sp

    from workbench.fields.expressions import parse, symbols

    layer = [((), parse(text))]
    for _ in range(order):
        layer = [(wrt + (v,), sp.diff(e, symbols()[v])) for wrt, e in layer for v in "xy"]
        for wrt, e in layer:
            found = delta_in_domain(e, points)
            if found:
                name = f"d{len(wrt)}/{''.join('d' + v for v in wrt)}"
                raise CaseError(f"{abbreviate(str(text))!r} must be {order} times "
                                f"differentiable in the domain, but it has {_KINK} near "
                                f"{found[1]} (its derivative {name} has a delta there); "
                                "use a smooth formula", file=file, key=key)


def check_formula(text, variables, points: np.ndarray, key: str, file: str,
                  what: str = "", theta: np.ndarray | None = None) -> None:
    """Require a finite real value of the formula at every point (CaseError otherwise). A
    case-file formula is evaluated by its numeric form; an expression derived from the
    case's expressions by symbolic work (a sympy expression, which the input size limits do
    not apply to) by sympy."""
    if isinstance(text, str | int | float):
        values = evaluate(numeric(text, variables), points, theta)
    else:
        values = _evaluate_derived(text, points, theta, what, key, file)
    problem = first_bad(values, points)
    if problem:
        raise CaseError(f"{what or repr(abbreviate(str(text)))} is {problem}; expected a "
                        f"finite real value (at most {MAX_VALUE:g} in magnitude) everywhere in "
                        "the domain", file=file, key=key)


def _evaluate_derived(expr, points: np.ndarray, theta, what: str, key: str, file: str):
    import sympy as sp

    from workbench.fields.expressions import symbols

    # a derivative of abs, sign, min, max or heaviside brings functions (DiracDelta,
    # Derivative) that no case expression may use and numpy cannot evaluate
    foreign = sorted({type(f).__name__ for f in expr.atoms(sp.Function, sp.Derivative)}
                     - _DERIVED_OK)
    if foreign:
        raise CaseError(f"{what or repr(abbreviate(str(expr)))} involves "
                        f"{', '.join(foreign)}, which cannot be evaluated; expected an "
                        "expression that is twice differentiable", file=file, key=key)
    found = delta_in_domain(expr, points)
    if found:
        raise CaseError(f"{what or repr(abbreviate(str(expr)))} has a delta near {found[1]} "
                        f"(from {_KINK}); expected a formula smooth enough for the equation",
                        file=file, key=key)
    s = symbols()
    f = sp.lambdify((s["x"], s["y"], s["theta"]), expr, modules=NUMPY_MODULES, cse=True)
    th = np.zeros(len(points)) if theta is None else theta
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            out = np.asarray(f(points[:, 0], points[:, 1], th))
        except (ArithmeticError, TypeError, ValueError):
            out = np.full(len(points), np.nan)
    return np.broadcast_to(out, (len(points),))


def expression_keys(params) -> dict[str, object]:
    """The plugin parameters that are case-file expressions in x, y (key -> value)."""
    from workbench.case.schema import Expression

    marker = Expression.__metadata__[0]
    return {k: getattr(params, k) for k, f in type(params).model_fields.items()
            if any(m is marker for m in f.metadata) and getattr(params, k) is not None}


def sample_fabric(fabric, points: np.ndarray):
    """The fabric's FabricSample at the points (numpy's warnings silenced: checked after)."""
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fabric.evaluate(points)


def check_fabric(fabric, points: np.ndarray, file: str, params=None, sample=None) -> None:
    """F, ∇·F and ΔF finite at every point (never a verdict on NaN); ``sample``: the fabric
    already evaluated at the points."""
    if sample is None:
        sample = sample_fabric(fabric, points)
    names = {"F": ("Fxx", "Fxy", "Fxy", "Fyy"), "div": ("(div F)_x", "(div F)_y"),
             "lap": ("ΔFxx", "ΔFxy", "ΔFxy", "ΔFyy")}
    for attr, labels in names.items():
        values = np.asarray(getattr(sample, attr)).reshape(len(points), -1)
        problem = first_bad(values, points)
        if problem is None:
            continue
        with np.errstate(invalid="ignore"):
            bad = ~(np.abs(values) <= MAX_VALUE)
        comp = labels[int(np.argmax(bad.any(axis=0)))]
        leaf = comp.lstrip("Δ")
        key = f"fabric.{leaf}" if params is not None and leaf in type(params).model_fields \
            else "fabric"
        desc = {"F": "the fabric", "div": "the divergence of the fabric",
                "lap": "the Laplacian of the fabric"}[attr]
        raise CaseError(f"{desc} ({comp}) is {problem}; the fabric must be finite and twice "
                        "differentiable everywhere in the domain", file=file, key=key)


def check_traction(tx, ty, domain: Domain, part: str, file: str) -> None:
    """Finite at dense points of every piece of the part, and integrable along it."""
    pieces = [p for p in domain.pieces if p.part == part]
    curved = any(isinstance(p, Arc) for p in pieces)
    variables = ("x", "y", "theta") if curved else ("x", "y")
    u = np.linspace(0.0, 1.0, 4 * BOUNDARY_SAMPLES + 1)
    for key, text in (("tx", tx), ("ty", ty)):
        form = numeric(text, variables)
        for piece in pieces:
            pts = piece.point(u)
            theta = piece.angle(u) if isinstance(piece, Arc) else None
            problem = first_bad(evaluate(form, pts, theta), pts)
            if problem:
                raise CaseError(f"{abbreviate(str(text))!r} is {problem} on part {part!r}; "
                                "expected a finite real traction along the whole part",
                                file=file, key=f"loading.{part}.{key}")
            cuts = ExpressionTraction(tx, ty, curved).breakpoints(piece)
            where = _singular_point(form, piece, cuts)
            if where is not None:
                raise CaseError(f"{abbreviate(str(text))!r} cannot be integrated along part "
                                f"{part!r}: it is singular near (x, y) = ({where[0]:.6g}, "
                                f"{where[1]:.6g}); tractions are integrated along the "
                                "boundary (docs/theory.md §5)", file=file,
                                key=f"loading.{part}.{key}")


def _singular_point(form: NumericExpression, piece: Piece, cuts=()) -> np.ndarray | None:
    """Where |t| is singular on the piece (∫|t| ds does not settle as the composite Gauss
    rule, split at the load's breakpoints, is refined 4× and 16×), or None."""
    g, w = np.polynomial.legendre.leggauss(5)
    ends = np.unique(np.clip(np.concatenate([[0.0, 1.0], np.asarray(cuts, float)]), 0, 1))
    totals, peak = [], None
    for n in (256, 1024, 4096):
        edges = np.unique(np.concatenate([np.linspace(a, b, max(int(np.ceil(n * (b - a))), 1)
                                                      + 1) for a, b in zip(ends[:-1], ends[1:],
                                                                           strict=True)]))
        lo, width = edges[:-1], np.diff(edges)
        u = (lo[:, None] + width[:, None] * (g[None, :] + 1) / 2).ravel()
        theta = piece.angle(u) if isinstance(piece, Arc) else None
        v = np.abs(evaluate(form, piece.point(u), theta))
        if not np.isfinite(v).all():
            return piece.point(u[~np.isfinite(v)][:1])[0]
        totals.append(float((v.reshape(-1, 5) * w * width[:, None]).sum()) / 2)
        peak = u[int(np.argmax(v))]
    scale = max(abs(totals[-1]), 1e-300)
    if max(abs(totals[1] - totals[0]), abs(totals[2] - totals[1])) > SINGULAR_CHANGE * scale:
        return piece.point(np.array([peak]))[0]
    return None


def check_no_pole(text, inside: np.ndarray, key: str, file: str) -> None:
    """Refuse a formula that divides by something vanishing inside the domain between sample
    points (1/(x - sqrt(2)/2) is finite on every grid point, yet infinite on a line): each
    denominator (a negative power's base) that takes both signs on the interior points has a
    zero between them (the domain is connected), so the formula has a pole there."""
    if not isinstance(text, str) or not ("/" in text or "**-" in text.replace(" ", "")
                                         or "**(-" in text.replace(" ", "")):
        return
    import sympy as sp

    from workbench.fields.expressions import parse, symbols

    expr = parse(text)
    sym = symbols()
    x, y = sym["x"], sym["y"]
    bases = {p.base for p in expr.atoms(sp.Pow) if p.exp.is_negative and p.base.free_symbols}
    for base in sorted(bases, key=sp.default_sort_key):
        f = sp.lambdify((x, y), base, modules="numpy")
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            v = np.broadcast_to(np.asarray(f(inside[:, 0], inside[:, 1])), (len(inside),))
        if np.iscomplexobj(v):
            continue
        v = v.astype(float)
        ok = np.isfinite(v)
        if ok.any() and v[ok].min() < 0 < v[ok].max():
            lo, hi = inside[ok][np.argmin(v[ok])], inside[ok][np.argmax(v[ok])]
            raise CaseError(f"{abbreviate(text)!r} divides by {abbreviate(str(base), 40)}, "
                            f"which changes sign inside the domain (negative at ({lo[0]:.4g}, "
                            f"{lo[1]:.4g}), positive at ({hi[0]:.4g}, {hi[1]:.4g})), so it is "
                            "infinite on a curve between them; expected a formula finite "
                            "everywhere in the domain", file=file, key=key)
