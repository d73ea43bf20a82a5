"""Readable messages from pydantic validation errors: the key in TOML form, what was wrong,
and the keys that would have been accepted."""

from __future__ import annotations

import difflib

from pydantic import BaseModel, ValidationError

from workbench.errors import format_key


def allowed_keys(model: type[BaseModel], loc: tuple) -> list[str] | None:
    """Field names of the (nested) model that the error location points into."""
    for part in loc[:-1]:
        f = model.model_fields.get(str(part)) if isinstance(part, str) else None
        if f is None:
            return None
        ann = f.annotation
        args = getattr(ann, "__args__", ())
        cand = [a for a in (ann, *args) if isinstance(a, type) and issubclass(a, BaseModel)]
        if not cand:
            return None
        model = cand[0]
    return list(model.model_fields)


def render(exc: ValidationError, model: type[BaseModel],
                       prefix: tuple = ()) -> tuple[str, str]:
    """One readable message (and the key it concerns) from pydantic's error list."""
    lines, first_key = [], None
    for err in exc.errors():
        loc = prefix + tuple(err["loc"])
        key = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in loc).lstrip(".")
        first_key = first_key or key
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            allowed = allowed_keys(model, tuple(err["loc"]))
            msg = "unknown key" + did_you_mean(str(loc[-1]), allowed or []) + \
                (f"; expected one of {', '.join(allowed)}" if allowed else "")
        elif err["type"] == "missing":
            msg = "missing required key" + _given_instead(err, model)
        elif "input" in err and err["type"].endswith("_type"):
            msg += f" (got {type(err['input']).__name__} {err['input']!r})"
        lines.append(f"{format_key(key)}: {msg}" if key else msg)
    return "; ".join(lines), first_key or ""




def did_you_mean(key: str, choices) -> str:
    """'; did you mean 'backend'?' for the closest of choices to a mistyped key, or ''."""
    close = difflib.get_close_matches(key, [str(c) for c in choices], n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _given_instead(err: dict, model: type[BaseModel]) -> str:
    """For a missing key: the unknown key of the same table that looks like it (a typo of
    a required key is an unknown key too; both are named in one message)."""
    given = err.get("input")
    if not isinstance(given, dict):
        return ""
    known = allowed_keys(model, tuple(err["loc"])) or []
    leaf = str(err["loc"][-1])
    strays = [str(k) for k in given if str(k) not in known]
    close = difflib.get_close_matches(leaf, strays, n=1, cutoff=0.6)
    return (f"; the table has {close[0]!r}, not a key it knows (did you mean {leaf!r}?)"
            if close else "")
