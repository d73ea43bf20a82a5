"""Reporter ``json``: report.json with the verdict, the classification numbers, solver
figures, errors against known solutions and the seconds of each stage."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from workbench import Reporter, hookimpl
from workbench.run.outputs import atomic_write_text


def _clean(obj):
    """JSON-safe copy: numpy scalars to Python, non-finite floats to null."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        if all(type(v) is float or v is None for v in obj):   # long maps: no call per item
            return [v if v is not None and math.isfinite(v) else None for v in obj]
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


class JSONReporter(Reporter):
    name = "json"
    description = "report.json: verdict, classification, solver, errors, stage seconds"

    def write(self, result, outdir: Path, params) -> list[Path]:
        text = json.dumps(_clean(result.report()), indent=2)
        return [atomic_write_text(Path(outdir) / "report.json", text + "\n")]


@hookimpl
def stressgeo_reporters():
    return [JSONReporter]
