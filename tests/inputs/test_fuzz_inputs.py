"""Property-based tests (Hypothesis): valid case files, expressions and DEM files mutated
byte- and token-wise never end in a traceback, a hang or an unexplained failure.

For every generated input: `stressgeo check` and `stressgeo run` exit 0, 2 (an input problem
named in one line) or 1 only for a solver failure; neither reports an unexpected exception;
each finishes within a time bound; and what `check` accepts `run` completes or refuses
cleanly, while what `check` refuses `run` refuses too. The default run is small enough for
CI; `pytest -m slow` runs ten times as many examples of each.
"""

from __future__ import annotations

import contextlib
import io
import re
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("hypothesis", reason="the fuzz tests need hypothesis (the test extra)")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from workbench.cli.main import main  # noqa: E402

#: seconds one check + run of a generated input may take (a hang would take forever)
TIME_LIMIT = 60.0

BASE_CASES = [
    """[case]
name = "fuzz"
[domain]
shape = "rectangle"
bounds = [0.0, 0.0, 1.0, 1.0]
[fabric]
estimator = "expression"
Fxx = "1.0 + 0.2*x"
Fxy = "0.1"
Fyy = "0.5"
[loading]
kind = "uniform"
stress = { xx = 1.0, yy = 2.0, xy = 0.3 }
[solver]
backend = "fd"
h = 0.2
[output]
formats = ["json"]
""",
    """[case]
name = "fuzz-traction"
[domain]
shape = "rectangle"
bounds = [0.0, 0.0, 2.0, 1.0]
[fabric]
estimator = "expression"
Fxx = "1.0"
Fyy = "0.5"
[loading]
kind = "traction"
[loading.top]
ty = "1 + 0.5*cos(pi*x)"
[loading.bottom]
ty = "-(1 + 0.5*cos(pi*x))"
[solver]
backend = "fd"
h = 0.25
""",
    """[case]
name = "fuzz-verdict"
[domain]
shape = "polygon"
vertices = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.5]]
[fabric]
estimator = "expression"
Fxx = "1 + 0.5*sin(3*x)"
Fyy = "1 - 0.4*cos(2*y)"
[verdict]
grid_points = 20
""",
]

NASTY_TOKENS = ['nan', 'inf', '-inf', '-1', '0', '0.0', '1e308', '1e-308', '1e400', 'true', '[]',
                '{}', '""', '"x"', '"sqrt(x-2)"', '"log(x)"', '"9**9**9"', '"1/0"', '"../.."',
                '"/dev/null"', '"mfem"', '"file"', '"polygon"', '"disk"', '"annulus"', '[1.0]',
                '[0.0, 0.0, 0.0, 0.0]', '"exact"', '"traction"', '"packing"', '"theta"',
                '-0.0', '1', '2', '12345678901234567890', '[nan, 1.0]', '"\\u0000"', '#', '=',
                '[', ']', '{', '}', ',', '\n', '"é"', '"min(x, y)"', '"abs(x - 0.5)"',
                '"1 - x"', '0.001', '"x*y"']

TOKEN = re.compile(r'\s+|[\[\]{}=,]|"[^"\n]*"|[^\s\[\]{}=,"]+')


def _cli(*argv) -> tuple[int, str, float]:
    out, err = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    return code, err.getvalue(), time.perf_counter() - t0


def _clean(code: int, err: str, seconds: float) -> None:
    assert code in (0, 1, 2), (code, err)
    assert "Traceback" not in err, err
    assert "a bug or an unsupported input" not in err, err   # an unexpected exception
    if code == 1:
        assert "SolverError" in err or "solve" in err, err
    if code != 0:
        lines = err.strip().splitlines()
        assert lines and lines[-1].startswith("error: "), err
    assert seconds < TIME_LIMIT, f"took {seconds:.1f} s"


def check_and_run(case_path: Path) -> tuple[int, int]:
    """check, then run into a fresh folder; both clean and consistent with each other."""
    code_c, err_c, t_c = _cli("check", case_path)
    _clean(code_c, err_c, t_c)
    code_r, err_r, t_r = _cli("run", case_path, "--out", case_path.parent / "out")
    _clean(code_r, err_r, t_r)
    if code_c == 2:
        assert code_r == 2, (err_c, err_r)   # what check refuses, run refuses
    if code_c == 0 and code_r != 0:   # accepted, then refused cleanly: it says why
        assert (case_path.parent / "out" / "report.json").is_file() or "output" in err_r
        # check classifies an analytic fabric as the run does: it predicts this refusal
        assert "[solver] refused: type" not in err_r or "[packing]" in \
            case_path.read_text(errors="replace"), (err_c, err_r)
    return code_c, code_r


def mutate_tokens(text: str, ops) -> str:
    """Token-wise edits; "value" replaces the value of a key (the TOML stays valid more often,
    so that validation, not the TOML parser, is what the example meets)."""
    tokens = TOKEN.findall(text)
    for kind, where, token in ops:
        k = where % max(len(tokens), 1)
        values = [i for i in range(1, len(tokens)) if tokens[i].strip()
                  and [t for t in tokens[:i] if t.strip()][-1:] == ["="]]
        if kind == "value" and values:
            tokens[values[where % len(values)]] = token
        elif kind == "replace" and tokens:
            tokens[k] = token
        elif kind == "delete" and tokens:
            del tokens[k]
        elif kind == "duplicate" and tokens:
            tokens.insert(k, tokens[k])
        elif kind == "insert":
            tokens.insert(k, token)
    return "".join(tokens)


def mutate_bytes(data: bytes, ops) -> bytes:
    b = bytearray(data)
    for kind, where, value in ops:
        k = where % max(len(b), 1)
        if kind == "flip" and b:
            b[k] ^= 1 << (value % 8)
        elif kind == "insert":
            b.insert(k, value)
        elif kind == "delete" and b:
            del b[k]
        elif kind == "truncate":
            del b[k:]
    return bytes(b)


token_ops = st.lists(st.tuples(st.sampled_from(["value", "value", "replace", "delete",
                                                "duplicate", "insert"]),
                               st.integers(0, 10**6), st.sampled_from(NASTY_TOKENS)),
                     min_size=1, max_size=3)
byte_ops = st.lists(st.tuples(st.sampled_from(["flip", "insert", "delete", "truncate"]),
                              st.integers(0, 10**6), st.integers(0, 255)),
                    min_size=1, max_size=3)

_NUMBERS = st.sampled_from(["0", "1", "2.5", "-1", "1e300", "1e-300", "pi", "e", "0.5", "10"])
_LEAVES = st.one_of(st.sampled_from(["x", "y", "x", "y"]), _NUMBERS)
_FUNCS = ["sin", "cos", "tan", "exp", "log", "sqrt", "abs", "asin", "acos", "atan", "sinh",
          "cosh", "tanh", "sign", "heaviside"]
expressions = st.recursive(
    _LEAVES,
    lambda inner: st.one_of(
        st.tuples(inner, st.sampled_from(["+", "-", "*", "/", "**"]), inner)
          .map(lambda t: f"({t[0]}{t[1]}{t[2]})"),
        st.tuples(st.sampled_from(_FUNCS), inner).map(lambda t: f"{t[0]}({t[1]})"),
        st.tuples(st.sampled_from(["atan2", "min", "max"]), inner, inner)
          .map(lambda t: f"{t[0]}({t[1]}, {t[2]})"),
        inner.map(lambda s: f"-{s}")),
    max_leaves=12)


def _lattice_atoms() -> str:
    """A small valid LAMMPS dump: 56 touching disks on a triangular lattice."""
    rows, k = [], 1
    for j in range(7):
        for i in range(8):
            rows.append(f"{k} 1 {0.5 + i + 0.5 * (j % 2):.6f} {0.5 + j * np.sqrt(3) / 2:.6f} "
                        "0.0 0.5")
            k += 1
    return ("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n56\nITEM: BOX BOUNDS ff ff pp\n0 9\n"
            "0 6.5\n-0.5 0.5\nITEM: ATOMS id type x y z radius\n" + "\n".join(rows) + "\n")


DEM_CASE = """[case]
name = "fuzz-dem"
[packing]
source = "lammps-dump"
atoms = "pack.atoms"
[fabric]
estimator = "contact"
M = 6.0
kernel = "lucy"
[domain]
shape = "packing"
region = "grains"
"""
DEM_NASTY = ["nan", "inf", "-1", "0", "1e30", "abc", "", "1.5", "-0.5", "ITEM:", "2", "99999"]


#: examples run per fuzz target in this process, and how they ended (printed with -s)
EXAMPLES: dict[str, dict[str, int]] = {}


def _count(target: str, codes: tuple[int, int]) -> None:
    tally = EXAMPLES.setdefault(target, {})
    tally[f"check {codes[0]} / run {codes[1]}"] = tally.get(f"check {codes[0]} / run {codes[1]}",
                                                            0) + 1


def _in_tmp(write) -> tuple[int, int]:
    with tempfile.TemporaryDirectory() as tmp:
        return check_and_run(write(Path(tmp)))


def _settings(n: int):
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def _case_files(base: int, ops, as_bytes: bool) -> None:
    text = BASE_CASES[base]

    def write(tmp: Path) -> Path:
        p = tmp / "case.toml"
        p.write_bytes(mutate_bytes(text.encode(), ops) if as_bytes else
                      mutate_tokens(text, ops).encode("utf-8", "surrogatepass"))
        return p
    _count("case bytes" if as_bytes else "case tokens", _in_tmp(write))


def _expression(slot: int, expr: str) -> None:
    text = BASE_CASES[0]
    if slot == 0:
        text = text.replace('Fxx = "1.0 + 0.2*x"', f'Fxx = "{expr}"')
    elif slot == 1:
        text = text.replace('kind = "uniform"\nstress = { xx = 1.0, yy = 2.0, xy = 0.3 }',
                            f'kind = "exact"\npsi = "{expr}"')
    else:
        text = BASE_CASES[1].replace('ty = "1 + 0.5*cos(pi*x)"', f'ty = "{expr}"')

    def write(tmp: Path) -> Path:
        (tmp / "case.toml").write_text(text)
        return tmp / "case.toml"
    _count("expressions", _in_tmp(write))


def _dem_file(ops, as_bytes: bool, line_ops) -> None:
    atoms = _lattice_atoms()
    if as_bytes:
        data = mutate_bytes(atoms.encode(), ops)
    else:
        lines = atoms.split("\n")
        for kind, where, token in line_ops:
            k = where % len(lines)
            fields = lines[k].split(" ")
            if kind == "field":
                fields[where % len(fields)] = token
                lines[k] = " ".join(fields)
            elif kind == "drop":
                del lines[k]
            elif kind == "dup":
                lines.insert(k, lines[k])
        data = "\n".join(lines).encode()

    def write(tmp: Path) -> Path:
        (tmp / "pack.atoms").write_bytes(data)
        (tmp / "case.toml").write_text(DEM_CASE)
        return tmp / "case.toml"
    _count("dem bytes" if as_bytes else "dem lines", _in_tmp(write))


line_ops = st.lists(st.tuples(st.sampled_from(["field", "drop", "dup"]), st.integers(0, 10**6),
                              st.sampled_from(DEM_NASTY)), min_size=1, max_size=3)

#: examples per test in the default (CI) run; the slow run takes SLOW_FACTOR times as many
FAST = {"case_tokens": 30, "case_bytes": 20, "expressions": 50, "dem": 15}
SLOW_FACTOR = 10


@pytest.mark.parametrize("factor", [pytest.param(1, id="ci"),
                                    pytest.param(SLOW_FACTOR, id="slow",
                                                 marks=pytest.mark.slow)])
def test_mutated_case_files(factor):
    @_settings(FAST["case_tokens"] * factor)
    @given(st.integers(0, len(BASE_CASES) - 1), token_ops)
    def tokens(base, ops):
        _case_files(base, ops, as_bytes=False)

    @_settings(FAST["case_bytes"] * factor)
    @given(st.integers(0, len(BASE_CASES) - 1), byte_ops)
    def raw_bytes(base, ops):
        _case_files(base, ops, as_bytes=True)

    tokens()
    raw_bytes()
    _report("case tokens", "case bytes")


def _report(*targets: str) -> None:
    for t in targets:
        tally = EXAMPLES.pop(t, {})
        print(f"\nfuzz {t}: {sum(tally.values())} examples: {tally}")
        assert sum(tally.values()) > 0


@pytest.mark.parametrize("factor", [pytest.param(1, id="ci"),
                                    pytest.param(SLOW_FACTOR, id="slow",
                                                 marks=pytest.mark.slow)])
def test_generated_expressions(factor):
    @_settings(FAST["expressions"] * factor)
    @given(st.integers(0, 2), expressions)
    def run(slot, expr):
        _expression(slot, expr)

    run()
    _report("expressions")


@pytest.mark.parametrize("factor", [pytest.param(1, id="ci"),
                                    pytest.param(SLOW_FACTOR, id="slow",
                                                 marks=pytest.mark.slow)])
def test_mutated_dem_files(factor):
    @_settings(FAST["dem"] * factor)
    @given(st.booleans(), byte_ops, line_ops)
    def run(as_bytes, ops, lops):
        _dem_file(ops, as_bytes, lops)

    run()
    _report("dem bytes", "dem lines")


def test_the_bases_are_valid():
    """The unmutated inputs run cleanly (so the mutations start from working cases)."""
    for k in range(len(BASE_CASES)):
        _case_files(k, [], as_bytes=False)

    def write(tmp: Path) -> Path:
        (tmp / "pack.atoms").write_text(_lattice_atoms())
        (tmp / "case.toml").write_text(DEM_CASE)
        return tmp / "case.toml"
    assert _in_tmp(write) == (0, 0)
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "case.toml"
        for text in BASE_CASES:
            p.write_text(text)
            assert check_and_run(p) == (0, 0)

