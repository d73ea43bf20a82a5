"""gmsh ``.geo`` scripts read through an allow-list before gmsh sees them.

A ``.geo`` file is a program: gmsh's language has ``SystemCall`` (a shell command),
``OnelabRun`` (any program), ``Include`` and ``Merge`` (other files), ``Save``, ``Print`` and
``Printf > "file"`` (file output), ``While``, macros and calls (loops without a bound). A domain
script received with a case must not act, so every statement is checked here first: only
geometry (points, curves, surfaces, physical groups, OpenCASCADE shapes and booleans,
transforms, mesh sizes, ``Geometry.*`` and ``Mesh.*`` options), variable assignments, ``If``
blocks and ``For`` loops whose ranges are numbers known before the script runs, within
:data:`MAX_LOOP_ITERATIONS` in all. gmsh then opens a private copy of the checked text (not
the file, which could change in between, nor the ``.opt`` file gmsh would read beside it).
"""

from __future__ import annotations

import math
import re
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from workbench.errors import CaseError, abbreviate

#: iterations of all of a script's For loops together (nested loops multiply)
MAX_LOOP_ITERATIONS = 10_000
#: values in one numeric range {a:b} of a script
MAX_RANGE = 100_000
#: bytes of a domain script
MAX_SCRIPT_BYTES = 2_000_000

#: statements a domain script may hold (the first word; two-word commands by their first)
ALLOWED = frozenset("""
    Point Line Circle Ellipse Spline BSpline Bezier Nurbs Polyline Curve Surface Plane Ruled
    Physical Rectangle Disk Wire Polygon Compound Characteristic MeshSize Transfinite Recombine
    Coherence SetFactory BooleanUnion BooleanDifference BooleanIntersection BooleanFragments
    Translate Rotate Symmetry Dilate Affine Extrude Delete Recursive Reverse Periodic
    DefineConstant Printf Field Background Fillet Chamfer
""".split())
#: words that act (run programs, read or write files, loop unboundedly, stop gmsh), and why
FORBIDDEN = {
    "SystemCall": "runs a shell command",
    "NonBlockingSystemCall": "runs a shell command",
    "OnelabRun": "runs a program",
    "Include": "reads another file",
    "Merge": "reads another file",
    "MergeWithBoundingBox": "reads another file",
    "ShapeFromFile": "reads another file",
    "Import": "reads another file",
    "Save": "writes a file",
    "Print": "writes a file",
    "CreateDir": "creates a folder",
    "While": "is a loop without a bound",
    "Macro": "defines a macro (a macro can call itself without end)",
    "Function": "defines a macro (a macro can call itself without end)",
    "Call": "calls a macro",
    "Return": "ends a macro",
    "Exit": "stops gmsh",
    "Abort": "stops gmsh",
    "Sleep": "waits",
    "Plugin": "runs a gmsh plugin",
    "Mesh": "meshes inside the script (stressgeo meshes the domain itself)",
    "RefineMesh": "meshes inside the script (stressgeo meshes the domain itself)",
    "OptimizeMesh": "meshes inside the script (stressgeo meshes the domain itself)",
    "SetNumber": "sets a ONELAB parameter",
    "SetString": "sets a ONELAB parameter",
    "View": "works on post-processing views",
    "Draw": "works on the graphical interface",
    "Solver": "sets up an external solver",
    "General": "sets gmsh's general options",
}
#: option namespaces a script may set (Geometry.Tolerance = ...; Mesh.MeshSizeMax = ...)
OPTIONS = frozenset({"Geometry", "Mesh"})
#: commands that may end with their last } instead of a ; (BooleanUnion{ ... }{ ... })
BLOCK_ENDED = frozenset({"BooleanUnion", "BooleanDifference", "BooleanIntersection",
                         "BooleanFragments", "Translate", "Rotate", "Symmetry", "Dilate",
                         "Affine", "Extrude", "Delete", "Recursive", "Reverse"})
CONTROL = frozenset({"For", "EndFor", "If", "ElseIf", "Else", "EndIf"})
#: gmsh's other reserved words: never a variable a statement may assign
RESERVED = ALLOWED | set(FORBIDDEN) | CONTROL | {"In", "Loop", "Length", "Options"}

_TOKEN = re.compile(r"""
    (?P<space>[ \t\r\f\v]+) | (?P<newline>\n) | (?P<comment>//[^\n]*|/\*.*?\*/)
  | (?P<string>"(?:[^"\\\n]|\\.)*")
  | (?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<name>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<op>\+=|-=|\*=|/=|\+\+|--|==|!=|<=|>=|&&|\|\||>>|[-+*/^%()\[\]{}=,;:.<>!?~#&|])
""", re.VERBOSE | re.DOTALL)


class _Token:
    __slots__ = ("kind", "text", "line")

    def __init__(self, kind: str, text: str, line: int):
        self.kind, self.text, self.line = kind, text, line

    def __repr__(self) -> str:   # pragma: no cover - debugging aid
        return f"{self.kind}:{self.text}@{self.line}"


def _refuse(path: Path, line: int | None, why: str) -> CaseError:
    where = f", line {line}" if line else ""
    return CaseError(f"the domain script {str(path)!r}{where}: {why}; a domain script may hold "
                     "geometry only (points, curves, surfaces, physical groups, mesh sizes, "
                     "variables, If blocks and For loops over number ranges)", key="domain.file")


def tokens(text: str, path: Path) -> list[_Token]:
    """The script's tokens without spaces and comments; an unknown character is refused."""
    out, line, pos = [], 1, 0
    while pos < len(text):
        if text.startswith("/*", pos) and text.find("*/", pos + 2) < 0:
            raise _refuse(path, line, "a /* comment is not closed")
        m = _TOKEN.match(text, pos)
        if m is None:
            if text.startswith("/*", pos):
                raise _refuse(path, line, "a /* comment is not closed")
            if text[pos] == '"':
                raise _refuse(path, line, "a string is not closed on its line")
            raise _refuse(path, line, f"unexpected character {text[pos]!r}")
        kind = m.lastgroup
        if kind in ("name", "number", "string", "op"):
            out.append(_Token(kind, m.group(), line))
        line += m.group().count("\n")
        pos = m.end()
    return out


def _value(toks: list[_Token], consts: dict[str, float]) -> float | None:
    """The number an arithmetic expression of numbers and known constants gives, or None."""
    expr = []
    for t in toks:
        if t.kind == "number":   # floats: an overflow raises at once, never a huge integer
            expr.append(repr(float(t.text)))
        elif t.kind == "name" and t.text in consts:
            expr.append(repr(consts[t.text]))
        elif t.kind == "name" and t.text == "Pi":
            expr.append(repr(math.pi))
        elif t.kind == "op" and t.text in "+-*/()^":
            expr.append("**" if t.text == "^" else t.text)
        else:
            return None
    text = " ".join(expr)
    if not text or len(text) > 400:
        return None
    try:   # only float numbers, + - * / ** and parentheses remain: plain arithmetic
        value = eval(text, {"__builtins__": {}}, {})  # noqa: S307
    except (ArithmeticError, SyntaxError, TypeError, ValueError, NameError, MemoryError):
        return None
    return float(value) if isinstance(value, int | float) and math.isfinite(value) else None


def _split(toks: list[_Token], sep: str) -> list[list[_Token]]:
    parts, depth, cur = [], 0, []
    for t in toks:
        if t.kind == "op" and t.text in "([{":
            depth += 1
        elif t.kind == "op" and t.text in ")]}":
            depth -= 1
        if depth == 0 and t.kind == "op" and t.text == sep:
            parts.append(cur)
            cur = []
        else:
            cur.append(t)
    parts.append(cur)
    return parts


def _count(rng: list[_Token], consts: dict[str, float]) -> float | None:
    """Values in a range a:b or a:b:step, or None when its ends are not known numbers."""
    parts = _split(rng, ":")
    if len(parts) not in (2, 3):
        return None
    nums = [_value(p, consts) for p in parts]
    if any(v is None for v in nums):
        return None
    a, b, step = (*nums, 1.0) if len(nums) == 2 else nums
    if step == 0:
        return math.inf
    return max(0.0, math.floor((b - a) / step + 1e-9) + 1)


def _closing(toks: list[_Token], i: int) -> int:
    """Index of the bracket closing the one at toks[i] (len(toks) if unclosed)."""
    pairs, depth = {"(": ")", "[": "]", "{": "}"}, 0
    open_ = toks[i].text
    for j in range(i, len(toks)):
        if toks[j].kind == "op" and toks[j].text == open_:
            depth += 1
        elif toks[j].kind == "op" and toks[j].text == pairs[open_]:
            depth -= 1
            if depth == 0:
                return j
    return len(toks)


def _is_assignment(stmt: list[_Token]) -> bool:
    """name[ ~{i}... ][ [..] | (..) ] (= | += | -= | *= | /= | ++ | --) ..."""
    if not stmt or stmt[0].kind != "name" or stmt[0].text in RESERVED:
        return False
    i = 1
    while i + 1 < len(stmt) and stmt[i].text == "~" and stmt[i + 1].text == "{":
        i = _closing(stmt, i + 1) + 1
    if i < len(stmt) and stmt[i].kind == "op" and stmt[i].text in "[(":
        i = _closing(stmt, i) + 1
    return i < len(stmt) and stmt[i].kind == "op" and \
        stmt[i].text in ("=", "+=", "-=", "*=", "/=", "++", "--")


def check_script(text: str, path: Path) -> None:
    """Refuse a script with anything but geometry, or with loops beyond the budget."""
    if len(text.encode("utf-8", "replace")) > MAX_SCRIPT_BYTES:
        raise _refuse(path, None, f"more than {MAX_SCRIPT_BYTES:,} bytes")
    toks = tokens(text, path)
    for k, t in enumerate(toks):   # an acting word anywhere (even inside a list) is refused
        if t.kind == "name" and t.text in FORBIDDEN:
            if t.text == "Mesh" and k + 1 < len(toks) and toks[k + 1].text == ".":
                continue   # Mesh.Option = value
            raise _refuse(path, t.line, f"{t.text} {FORBIDDEN[t.text]}")
    consts: dict[str, float] = {}
    loops: list[float] = []      # iterations of each open For loop
    total, i, n = 0.0, 0, len(toks)
    blocks: list[str] = []
    while i < n:
        t = toks[i]
        if t.kind == "name" and t.text in CONTROL:
            i = _control(toks, i, path, consts, loops, blocks)
            if t.text == "For":
                total += math.prod(loops)
                if total > MAX_LOOP_ITERATIONS:
                    raise _refuse(path, t.line, f"its For loops run more than "
                                                f"{MAX_LOOP_ITERATIONS:,} iterations in all")
            continue
        j, depth = i, 0
        while j < n and not (depth == 0 and toks[j].text == ";" and toks[j].kind == "op"):
            if toks[j].kind == "op" and toks[j].text in "([{":
                depth += 1
            elif toks[j].kind == "op" and toks[j].text in ")]}":
                depth -= 1
                if depth == 0 and toks[j].text == "}" and t.text in BLOCK_ENDED and \
                        (j + 1 == n or toks[j + 1].kind == "name"):
                    break   # a block-ended command: the next statement starts here
            j += 1
        if j < n and toks[j].text == "}":
            _statement(toks[i:j + 1], path, consts, in_block=bool(blocks))
            i = j + 1
            continue
        if j == n and depth > 0:
            raise _refuse(path, t.line, f"a bracket of the statement {_show(toks[i:j])!r} "
                                        "is not closed")
        if j == n:
            raise _refuse(path, t.line, f"the statement {_show(toks[i:j])!r} does not end "
                                        "with ;")
        _statement(toks[i:j], path, consts, in_block=bool(blocks))
        i = j + 1
    if blocks:
        raise _refuse(path, None, f"a {blocks[-1]} block is not closed")


def _show(stmt: list[_Token]) -> str:
    return abbreviate(" ".join(t.text for t in stmt), 60)


def _control(toks, i, path, consts, loops, blocks) -> int:
    """Check one For/EndFor/If/ElseIf/Else/EndIf at toks[i]; the index after it."""
    t, n = toks[i], len(toks)
    word = t.text
    if word in ("EndFor", "EndIf", "Else"):
        want = "For" if word == "EndFor" else "If"
        if not blocks or blocks[-1] != want:
            raise _refuse(path, t.line, f"{word} without {want}")
        if word != "Else":
            blocks.pop()
            if word == "EndFor":
                loops.pop()
        return i + 1
    if word in ("If", "ElseIf"):
        if i + 1 >= n or toks[i + 1].text != "(":
            raise _refuse(path, t.line, f"{word} needs a condition in parentheses")
        if word == "ElseIf" and (not blocks or blocks[-1] != "If"):
            raise _refuse(path, t.line, "ElseIf without If")
        if word == "If":
            blocks.append("If")
        return _closing(toks, i + 1) + 1
    # For (a:b[:c]) | For name In {a:b[:c]}
    if i + 1 < n and toks[i + 1].text == "(":
        end = _closing(toks, i + 1)
        rng = toks[i + 2:end]
    elif i + 3 < n and toks[i + 1].kind == "name" and toks[i + 2].text == "In" \
            and toks[i + 3].text == "{":
        end = _closing(toks, i + 3)
        rng = toks[i + 4:end]
    else:
        raise _refuse(path, t.line, "For needs a range: For (a:b) or For i In {a:b}")
    count = _count(rng, consts)
    if count is None:
        raise _refuse(path, t.line, f"the For loop's range {{{_show(rng)}}} is not known "
                                    "before the script runs (use numbers, or variables set "
                                    "to numbers earlier)")
    if count > MAX_LOOP_ITERATIONS:
        raise _refuse(path, t.line, f"the For loop runs {count:.3g} times, more than "
                                    f"{MAX_LOOP_ITERATIONS:,}")
    loops.append(count)
    blocks.append("For")
    return end + 1


def _statement(stmt: list[_Token], path: Path, consts: dict[str, float], in_block: bool):
    head = stmt[0] if stmt else None
    if head is None:
        return
    if head.kind != "name":
        raise _refuse(path, head.line, f"{_show(stmt)!r} is not a geometry statement")
    for k, t in enumerate(stmt):   # literal ranges {a:b} within the budget
        if t.kind == "op" and t.text == "{":
            inner = stmt[k + 1:_closing(stmt, k)]
            for part in _split(inner, ","):
                c = _count(part, consts) if any(x.text == ":" for x in part) else None
                if c is not None and c > MAX_RANGE:
                    raise _refuse(path, t.line, f"the range {{{_show(part)}}} has {c:.3g} "
                                                f"values, more than {MAX_RANGE:,}")
    word = head.text
    if len(stmt) > 1 and stmt[1].text == ".":
        if word not in OPTIONS:
            raise _refuse(path, head.line, f"{word}.* options are not geometry (only "
                                           "Geometry.* and Mesh.* options may be set)")
        return
    if word == "Printf":
        if any(t.kind == "op" and t.text in (">", ">>") for t in stmt):
            raise _refuse(path, head.line, "Printf > writes a file")
        return
    if word in ALLOWED:
        return
    if _is_assignment(stmt):
        eq = next(k for k, t in enumerate(stmt) if t.kind == "op" and t.text in
                  ("=", "+=", "-=", "*=", "/=", "++", "--"))
        value = _value(stmt[eq + 1:], consts) if stmt[eq].text == "=" and eq == 1 else None
        if value is not None and not in_block:
            consts[word] = value
        else:
            consts.pop(word, None)   # no longer a known number
        return
    raise _refuse(path, head.line, f"{_show(stmt)!r} is not a geometry statement")


def read_script(path: Path) -> str:
    """The text of a domain script, checked (a CaseError naming the file and line if not)."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise CaseError(f"cannot read the domain script {str(path)!r} ({exc.strerror})",
                        key="domain.file") from None
    if len(data) > MAX_SCRIPT_BYTES:
        raise _refuse(path, None, f"more than {MAX_SCRIPT_BYTES:,} bytes")
    if b"\0" in data:
        raise _refuse(path, None, "it is a binary file, not a script")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _refuse(path, None, f"byte {exc.start} is not UTF-8 text") from None
    check_script(text, path)
    return text


@contextmanager
def checked_copy(path: Path) -> Iterator[Path]:
    """A private copy of the checked script, for gmsh to open (removed afterwards)."""
    text = read_script(path)
    tmp = Path(tempfile.mkdtemp(prefix="stressgeo-geo-"))
    try:
        copy = tmp / "domain.geo"
        copy.write_text(text, encoding="utf-8")
        yield copy
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
