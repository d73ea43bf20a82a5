"""A sweep folder's own files: a sweep replaces only the summary files it wrote.

The summary of a sweep (results.csv and .parquet, spread.csv and .parquet, plots/, index.html)
is written over the previous one, so a sweep folder keeps a manifest, ``sweep.json``, naming
the summary files a sweep wrote there. A summary file that the manifest does not list (a
user's own results.csv or index.html in the folder the sweep was pointed at) is never
overwritten: the sweep is refused before any case runs, naming the file.
"""

from __future__ import annotations

import json
from pathlib import Path

from workbench.errors import OutputError
from workbench.services.outputs import atomic_write_text
from workbench.version import __version__

#: the manifest of a sweep folder
MANIFEST = "sweep.json"
#: what a sweep's summary writes at the top of its folder
SUMMARY = ("results.csv", "results.parquet", "spread.csv", "spread.parquet", "plots",
           "index.html")


def _listed(out_dir: Path) -> set[str] | None:
    """The summary names the folder's manifest lists; None without a readable manifest."""
    try:
        data = json.loads((out_dir / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    files = data.get("files") if isinstance(data, dict) and "stressgeo" in data else None
    return {str(f) for f in files} if isinstance(files, list) else None


def _legacy(out_dir: Path) -> bool:
    """A sweep folder from before manifests: its records/ holds case records."""
    records = out_dir / "records"
    return records.is_dir() and any(records.glob("*.json"))


def check_sweep_dir(sweep) -> None:
    """Refuse a sweep folder that is a file, or holds a summary file no sweep wrote there."""
    out = Path(sweep.out_dir)
    where = f"{sweep.file}: sweep folder {str(out)!r}"
    if out.exists() and not out.is_dir():
        raise OutputError(f"{where} is a file, not a folder; choose another [sweep] out")
    if not out.is_dir():
        return
    listed = _listed(out)
    if listed is None and (out / MANIFEST).exists():
        raise OutputError(f"{where}: {MANIFEST} in it is not a sweep's manifest; a sweep "
                          "does not overwrite it: choose another [sweep] out (or move it)")
    if listed is None and _legacy(out):
        return
    ours = listed or set()
    for name in SUMMARY:
        if (out / name).exists() and name not in ours:
            raise OutputError(f"{where} holds {name}, which no sweep wrote there; a sweep "
                              "never overwrites a file it did not write: choose another "
                              "[sweep] out (or --out), or move the file")


def record_summary(sweep) -> None:
    """Write the manifest naming the summary files (before they are written)."""
    out = Path(sweep.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / MANIFEST, json.dumps(
        {"stressgeo": __version__, "sweep": sweep.name, "files": list(SUMMARY)},
        indent=2) + "\n")
