"""Reporter ``json``: report.json with the verdict, the classification numbers, solver
figures, errors against known solutions and the seconds of each stage."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from workbench import Reporter, hookimpl
from workbench.services.outputs import atomic_write_text

_PLAIN = frozenset((float, int, bool, str, type(None)))


def _plain(items) -> bool:
    """Every item a JSON scalar (the type test runs in C: the maps hold 10⁴ items)."""
    return set(map(type, items)) <= _PLAIN


def _finite(items: list) -> list:
    """items with non-finite floats as None."""
    return [None if type(v) is float and not math.isfinite(v) else v for v in items]


def _clean(obj):
    """JSON-safe copy: numpy scalars to Python, non-finite floats to null."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        if _plain(obj):   # long maps: no call per item
            try:
                json.dumps(obj, allow_nan=False)   # the C encoder's check: all finite
                return list(obj)
            except ValueError:
                return _finite(obj)
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def dumps(obj) -> str:
    """JSON text of a cleaned report (:func:`_clean`): indented, and never the invalid NaN."""
    return json.dumps(obj, indent=1, allow_nan=False, ensure_ascii=False)


class JSONReporter(Reporter):
    name = "json"
    description = "report.json: verdict, classification, solver, errors, stage seconds"

    def write(self, result, outdir: Path, params) -> list[Path]:
        text = dumps(_clean(result.report()))
        return [atomic_write_text(Path(outdir) / "report.json", text + "\n")]


@hookimpl
def stressgeo_reporters():
    return [JSONReporter]
