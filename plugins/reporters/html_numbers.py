"""The numbers of a run's HTML page, read from report.json: the verdict and its reasons, and
the key numbers as small formatted tables (solve, errors, network, comparison skills with
their intervals when the report has them, baselines, bands, behaviour tests, seconds).

Keys are read defensively: a block another part of the workbench adds or renames shows up as
a table of its own scalars, never as a printed Python dict; per-sample maps and long lists are
left to report.json, which the page links.
"""

from __future__ import annotations

import math

#: sections in page order: key -> title
SECTIONS = {
    "classification": "verdict numbers", "solver": "solve",
    "errors": "errors against the known solution", "comparison": "continuum against grains",
    "discrete": "grain-scale forces", "floquet": "Floquet", "network": "network",
    "fabric": "fabric", "validity": "validity of the continuum premises",
    "coulomb": "Coulomb inequalities", "boundary_loads": "boundary loads", "domain": "domain",
    "stages": "seconds per stage",
}
#: never a table row: shown elsewhere, per-sample maps, or not numbers
SKIP_KEYS = {"maps", "reasons", "stressgeo", "case", "status", "error", "figures", "files",
             "tracks", "depths"}
MAX_INLINE = 6
MAX_ROWS = 40
#: how interval bounds are spelled (a pair under one of these keys, or two siblings)
INTERVAL_KEYS = ("interval", "ci", "ci95", "confidence_interval", "bounds")
PAIRS = (("low", "high"), ("lo", "hi"), ("lower", "upper"), ("min", "max"))


def fmt(v) -> tuple[str, bool]:
    """A value as table text, and whether it is a number (right-aligned)."""
    if v is None:
        return "—", False
    if isinstance(v, bool):
        return ("yes" if v else "no"), False
    if isinstance(v, int):
        return str(v), True
    if isinstance(v, float):
        if v == 0 or not math.isfinite(v):
            return f"{v:g}", True
        return (f"{v:.4g}" if 1e-3 <= abs(v) < 1e6 else f"{v:.3e}"), True
    if isinstance(v, list | tuple):
        if all(_number(e) for e in v):
            if len(v) <= MAX_INLINE:
                return "[" + ", ".join(fmt(e)[0] for e in v) + "]", True
            finite = [e for e in v if e is not None]
            return (f"{len(v)} values, {fmt(min(finite))[0]} … {fmt(max(finite))[0]}"
                    if finite else f"{len(v)} values"), True
        if all(isinstance(e, str) for e in v):
            return "; ".join(v), False
        return f"{len(v)} entries (report.json)", False
    if isinstance(v, dict):
        return f"{len(v)} numbers (report.json)", False
    return str(v), False


def _number(v) -> bool:
    return v is None or (isinstance(v, int | float) and not isinstance(v, bool))


def interval(block: dict, key: str):
    """The interval the report gives for ``block[key]``, as (low, high), or None: a pair
    under ``<key>_<interval key>``, under ``<interval key>[key]``, or ``<key>_low`` and
    ``<key>_high`` (and the other spellings in :data:`PAIRS`)."""
    def pair(v):
        if isinstance(v, list | tuple) and len(v) == 2 and all(_number(e) for e in v):
            return tuple(v)
        if isinstance(v, dict):
            for lo, hi in PAIRS:
                if lo in v and hi in v and _number(v[lo]) and _number(v[hi]):
                    return v[lo], v[hi]
        return None

    for name in INTERVAL_KEYS:
        for candidate in (block.get(f"{key}_{name}"),
                          (block.get(name) or {}).get(key) if isinstance(block.get(name),
                                                                         dict) else None):
            got = pair(candidate)
            if got is not None:
                return got
    for lo, hi in PAIRS:
        if _number(block.get(f"{key}_{lo}")) and _number(block.get(f"{key}_{hi}")) \
                and f"{key}_{lo}" in block:
            return block[f"{key}_{lo}"], block[f"{key}_{hi}"]
    return None


def _is_interval_key(key: str, block: dict) -> bool:
    """A key that only carries another key's interval (shown beside that value)."""
    for name in INTERVAL_KEYS:
        if key == name and isinstance(block.get(key), dict):
            return True
        if key.endswith(f"_{name}") and key[: -len(name) - 1] in block:
            return True
    for lo, hi in PAIRS:
        for end in (lo, hi):
            if key.endswith(f"_{end}") and key[: -len(end) - 1] in block:
                return True
    return False


def _value_with_interval(v, block: dict, key: str) -> tuple[str, bool]:
    """A value dict {value/estimate, low/high...} or a scalar with an interval sibling."""
    if isinstance(v, dict):
        centre = next((v[k] for k in ("value", "estimate", "mean", "median") if k in v), None)
        for lo, hi in PAIRS:
            if lo in v and hi in v and _number(centre):
                return f"{fmt(centre)[0]} [{fmt(v[lo])[0]}, {fmt(v[hi])[0]}]", True
        for name in INTERVAL_KEYS:
            if name in v and _number(centre):
                lo_hi = v[name]
                if isinstance(lo_hi, list | tuple) and len(lo_hi) == 2:
                    return f"{fmt(centre)[0]} [{fmt(lo_hi[0])[0]}, {fmt(lo_hi[1])[0]}]", True
        return None, False
    iv = interval(block, key)
    if iv is not None and _number(v):
        return f"{fmt(v)[0]} [{fmt(iv[0])[0]}, {fmt(iv[1])[0]}]", True
    return None, False


def rows_of(block: dict, prefix: str = "", depth: int = 0) -> list[tuple[str, str, bool]]:
    """(key, text, numeric) rows of a block's scalars and short lists, a nested dict
    flattened with dotted keys (one level); lists of records get tables; maps, samples and
    deeper blocks stay in report.json."""
    rows = []
    for k, v in block.items():
        if k in SKIP_KEYS or _is_interval_key(k, block):
            continue
        key = f"{prefix}{k}"
        text, num = _value_with_interval(v, block, k)
        if text is not None:
            rows.append((key, text, num))
        elif isinstance(v, dict):
            # one level of nesting reads as a key; deeper blocks stay in report.json
            if depth < 1 and not _records_dict(v):
                rows += rows_of(v, key + ".", depth + 1)
        elif isinstance(v, list) and v and all(isinstance(e, dict) for e in v):
            continue
        elif isinstance(v, list) and len(v) > MAX_INLINE:
            continue          # a sample, not a key number: report.json has it
        else:
            text, num = fmt(v)
            rows.append((key, text, num))
    return rows


def _records_dict(v: dict) -> bool:
    """{name: {numbers}} with several names: a table, rows by name (baselines)."""
    return len(v) >= 2 and all(isinstance(e, dict) for e in v.values()) and \
        all(any(_number(x) and not isinstance(x, list) for x in e.values()) for e in v.values())


def record_table(title: str, items, key_name: str = "") -> dict | None:
    """Records (a list of flat dicts, or {name: dict}) as a table of their scalar columns."""
    if isinstance(items, dict):
        items = [{key_name or "name": name, **{k: x for k, x in rec.items()
                                                if not isinstance(x, dict | list)}}
                 for name, rec in items.items()]
    if not items or not all(isinstance(e, dict) for e in items):
        return None
    cols: list[str] = []
    for e in items:
        for c, x in e.items():
            if c not in cols and c not in SKIP_KEYS and not isinstance(x, dict) and not (
                    isinstance(x, list) and len(x) > MAX_INLINE):
                cols.append(c)
    cols = cols[:10]
    rows = [[fmt(e.get(c)) for c in cols] for e in items[:MAX_ROWS]]
    more = len(items) - MAX_ROWS
    return {"title": title, "columns": cols, "rows": rows,
            "note": f"{more} more rows in report.json" if more > 0 else None}


def _tables_in(block: dict, prefix: str, depth: int = 0) -> list[dict]:
    out = []
    for k, v in block.items():
        if k in SKIP_KEYS:
            continue
        key = f"{prefix}{k}"
        if isinstance(v, list) and v and all(isinstance(e, dict) for e in v):
            t = record_table(key, v)
            if t:
                out.append(t)
        elif isinstance(v, dict) and _records_dict(v):
            t = record_table(key, v, "name")
            if t:
                out.append(t)
        elif isinstance(v, dict) and depth < 1:
            out += _tables_in(v, key + ".", depth + 1)
    return out


def verdict_of(report: dict) -> tuple[str | None, list[str], list[dict]]:
    """The verdict's label, its reasons, and its sub-blocks as tables. The report's
    ``verdict`` is either a label or a block (type, prediction, solve checks, grains, ...)
    with its own label; the reasons are the classification's or the verdict block's."""
    v = report.get("verdict")
    cls = report.get("classification") if isinstance(report.get("classification"),
                                                       dict) else {}
    reasons = list(cls.get("reasons") or [])
    blocks = []
    label = v if isinstance(v, str) else None
    if isinstance(v, dict):
        label = next((v[k] for k in ("verdict", "label", "value", "result")
                      if isinstance(v.get(k), str)), None)
        reasons = reasons or [r for r in v.get("reasons", []) if isinstance(r, str)]
        for name, sub in v.items():
            if isinstance(sub, dict):
                rows = rows_of(sub)
                if isinstance(sub.get("verdict") or sub.get("label"), str) and label is None:
                    label = sub.get("verdict") or sub.get("label")
                if rows:
                    blocks.append({"title": f"verdict: {name.replace('_', ' ')}",
                                   "rows": rows, "tables": _tables_in(sub, "")})
            elif isinstance(sub, list) and sub and all(isinstance(e, dict) for e in sub):
                t = record_table(f"verdict: {name.replace('_', ' ')}", sub)
                if t:
                    blocks.append({"title": t["title"], "rows": [], "tables": [t]})
    return label, [str(r) for r in reasons], blocks


def behaviour_table(report: dict) -> dict | None:
    """The behaviour tests the verdict ran: test, medium, what each indicates, its label."""
    cls = report.get("classification") or {}
    beh = cls.get("behaviour") if isinstance(cls, dict) else None
    tests = beh.get("tests") if isinstance(beh, dict) else None
    if not tests:
        return None
    items = [{"test": t.get("test"), "medium": t.get("medium"), "indicates": t.get("indicates"),
              "label": t.get("label"), "seconds": t.get("seconds")}
             for t in tests if isinstance(t, dict)]
    return record_table("behaviour tests", items)


def key_sections(report: dict) -> list[dict]:
    """The sections shown as tables, in :data:`SECTIONS` order, then any other block."""
    seen: list[dict] = []
    out = []
    names = [k for k in SECTIONS if k in report] + \
        [k for k in report if k not in SECTIONS and k not in SKIP_KEYS and k != "verdict"]
    for name in names:
        block = report.get(name)
        if not isinstance(block, dict) or any(block == s for s in seen):
            continue
        seen.append(block)
        # a sub-block equal to a section shown already (the network under the fabric)
        trimmed = {k: v for k, v in block.items()
                   if not (isinstance(v, dict) and any(v == report.get(o) for o in SECTIONS
                                                       if o != name))}
        if name == "classification":
            trimmed = {k: v for k, v in trimmed.items() if k != "behaviour"}
        rows, tables = rows_of(trimmed), _tables_in(trimmed, "")
        if name == "classification" and (t := behaviour_table(report)):
            tables.insert(0, t)
        if rows or tables:
            out.append({"title": SECTIONS.get(name, name.replace("_", " ")), "key": name,
                        "rows": rows, "tables": tables})
    return out
