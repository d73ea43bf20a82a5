"""Reuse of stage results: within one process and across runs, on disk.

A stage's key is a content hash of everything the stage reads: the case sections, with every
string value that names an existing file replaced by the hash of the file's bytes, the
versions of the components that compute it and a fingerprint of the code (so an edited
plugin or core module misses too), and the cache format. An unchanged packing, network or
fabric is therefore loaded, not recomputed, and an edited file, key or plugin is recomputed.

On disk the results live in ``$STRESSGEO_CACHE_DIR`` if set, else
``$XDG_CACHE_HOME/stressgeo``, else ``~/.cache/stressgeo``; ``stressgeo run --no-cache`` (or
``run_case(..., cache=False)``) neither reads nor writes it. Each entry is written to a
temporary file and renamed into place (a crash leaves no half-written entry), carries its
key and a digest of its payload (a damaged entry is deleted and recomputed, never used), and
entries of other format versions are never read. Results that cannot be pickled stay in
the process cache only. The directory is pruned, oldest first, to ``STRESSGEO_CACHE_MAX_MB``
(default 4096).
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import pickle
import sys
import tempfile
from collections import OrderedDict
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from functools import lru_cache
from pathlib import Path
from typing import Any

#: bumped whenever the layout of an entry or of a cached object changes
FORMAT = 1
_MAGIC = b"stressgeo-cache\n"


def _file_digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _canonical(value: Any, base: Path) -> Any:
    if isinstance(value, dict):
        return {k: _canonical(v, base) for k, v in sorted(value.items())}
    if isinstance(value, list | tuple):
        return [_canonical(v, base) for v in value]
    if isinstance(value, str) and value:
        p = Path(value) if Path(value).is_absolute() else base / value
        try:
            if p.is_file():
                return {"file": _file_digest(p)}
        except OSError:
            pass
    return value


def _source_files(name: str) -> list[tuple[str, Path]]:
    """The .py files of the package or module ``name`` (imported, or only importable), each
    with its path inside the package; [] when it cannot be found."""
    mod = sys.modules.get(name)
    if mod is not None:
        dirs, origin = getattr(mod, "__path__", None), getattr(mod, "__file__", None)
    else:
        try:
            spec = importlib.util.find_spec(name)
        except (ImportError, ValueError):
            spec = None
        dirs = spec.submodule_search_locations if spec else None
        origin = spec.origin if spec else None
    if dirs:
        return sorted((str(p.relative_to(d)), p) for d in dirs for p in Path(d).rglob("*.py"))
    return [(Path(origin).name, Path(origin))] if origin and origin.endswith(".py") else []


def _source_digest(path: Path) -> str:
    return _file_digest(path)


@lru_cache(maxsize=64)
def code_fingerprint(*modules: str) -> str:
    """A hash of the source (each file's name and bytes) of the packages or modules named,
    e.g. the whole core and a plugin's package: editing any file of them changes every key
    (by content: an edit that keeps a file's size and modification time misses too, and a
    touched or copied file still hits). The whole core takes a few milliseconds, once per
    process (``code_fingerprint.cache_clear()`` after editing the code in a live process)."""
    h = hashlib.sha256()
    for name in modules:
        h.update(f"{name}\n".encode())
        for rel, path in _source_files(name):
            h.update(f"{rel}:{_source_digest(path)}\n".encode())
    return h.hexdigest()


def content_key(stage: str, *sections: dict, base_dir: Path, versions: tuple = ()) -> str:
    """A hash of the stage name, the sections (files by content) and the versions."""
    text = json.dumps([FORMAT, stage, list(versions),
                       *[_canonical(s, base_dir) for s in sections]],
                      sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


#: budgets read from the environment: name -> (what it counts, largest accepted value);
#: each must be a finite number >= 0 (inf, 1e400 and 'abc' are refused, naming the variable)
ENV_BUDGETS = {"STRESSGEO_CACHE_MAX_MB": ("megabytes", 1e9),
               "STRESSGEO_FACTOR_CACHE_MB": ("megabytes", 1e9)}


def env_number(name: str, default: float) -> float:
    """A finite number >= 0 from the environment variable ``name`` (``default`` when
    unset), at most its ENV_BUDGETS limit; anything else is an error naming the variable."""
    text = os.environ.get(name)
    if text is None:
        return float(default)
    what, most = ENV_BUDGETS.get(name, ("a number", 1e15))
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0 <= value <= most:   # NaN, inf (and 1e400, which is inf) fail this too
        from workbench.errors import StressgeoError

        raise StressgeoError(f"environment variable {name} = {text!r}: expected a finite "
                             f"number of {what} from 0 to {most:g}")
    return value


def check_environment() -> None:
    """Every budget set in the environment valid, before a run starts (one message)."""
    for name in ENV_BUDGETS:
        env_number(name, 0.0)


def cache_dir() -> Path:
    """Where the on-disk stage cache lives (see the module docstring)."""
    env = os.environ.get("STRESSGEO_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "stressgeo"


class DiskCache:
    """Pickled stage results in a directory, one file per key, written atomically."""

    def __init__(self, directory: Path | None = None):
        self._directory = directory

    @property
    def directory(self) -> Path:
        return (self._directory or cache_dir()) / f"v{FORMAT}"

    def _path(self, key: str) -> Path:
        return self.directory / key[:2] / f"{key}.pickle"

    def get(self, key: str):
        path = self._path(key)
        try:
            with open(path, "rb") as fh:
                blob = fh.read()
        except OSError:
            return None
        head = len(_MAGIC) + 64 + 1 + 64 + 1
        ok = (blob.startswith(_MAGIC) and blob[len(_MAGIC):len(_MAGIC) + 64] == key.encode()
              and hashlib.sha256(blob[head:]).hexdigest().encode()
              == blob[len(_MAGIC) + 65:head - 1])
        if ok:
            try:
                value = pickle.loads(blob[head:])
                os.utime(path)   # recently used: pruned last
                return value
            except Exception:   # noqa: BLE001 - a stale class or a damaged payload: recompute
                pass
        path.unlink(missing_ok=True)
        return None

    def put(self, key: str, value: Any) -> bool:
        """Store value; False (and nothing written) when it cannot be pickled or written."""
        try:
            payload = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception:   # noqa: BLE001 - lambdas, open handles...: process cache only
            return False
        digest = hashlib.sha256(payload).hexdigest().encode()
        path = self._path(key)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-")
            try:
                with os.fdopen(fd, "wb") as fh:
                    fh.write(_MAGIC + key.encode() + b"\n" + digest + b"\n")
                    fh.write(payload)
                os.replace(tmp, path)
            except BaseException:
                Path(tmp).unlink(missing_ok=True)
                raise
        except OSError:
            return False
        self.prune()
        return True

    def prune(self, max_bytes: int | None = None) -> None:
        """Delete the least recently used entries beyond the size budget."""
        if max_bytes is None:
            max_bytes = int(env_number("STRESSGEO_CACHE_MAX_MB", 4096) * 2**20)
        try:
            files = [(p.stat(), p) for p in self.directory.glob("*/*.pickle")]
        except OSError:
            return
        total = sum(st.st_size for st, _ in files)
        for st, p in sorted(files, key=lambda f: f[0].st_mtime_ns):
            if total <= max_bytes:
                break
            p.unlink(missing_ok=True)
            total -= st.st_size

    def clear(self) -> None:
        for p in self.directory.glob("*/*.pickle"):
            p.unlink(missing_ok=True)


class StageCache:
    """Stage results by key: a small least-recently-used store in memory, backed by disk."""

    def __init__(self, size: int = 8, disk: DiskCache | None = None):
        self.size = size
        self.disk = disk or DiskCache()
        self._store: OrderedDict[str, Any] = OrderedDict()

    def get(self, key: str, disk: bool = True):
        """The stored value and where it came from ("memory" or "disk"), or (None, None)."""
        if key in self._store:
            self._store.move_to_end(key)
            return self._store[key], "memory"
        if disk:
            value = self.disk.get(key)
            if value is not None:
                self._remember(key, value)
                return value, "disk"
        return None, None

    def put(self, key: str, value: Any, disk: bool = True) -> None:
        self._remember(key, value)
        if disk:
            self.disk.put(key, value)

    def _remember(self, key: str, value: Any) -> None:
        self._store[key] = value
        self._store.move_to_end(key)
        while len(self._store) > self.size:
            self._store.popitem(last=False)

    def clear(self, disk: bool = True) -> None:
        """Drop every stored result (on disk too, unless ``disk`` is False)."""
        self._store.clear()
        if disk:
            self.disk.clear()


#: the cache the pipeline uses (``stage_cache.clear()`` to drop it)
stage_cache = StageCache()

#: told (stage, "memory" or "disk") of each result reused inside a run; None: no reuse
_RECORDER: ContextVar[Callable[[str, str], None] | None] = ContextVar("stressgeo_reuse",
                                                                      default=None)


@contextmanager
def reuse(record: Callable[[str, str], None]) -> Iterator[None]:
    """Within this block (a cached run), components may reuse their own intermediate results
    (meshes, factorisations) through :func:`reusable`; ``record`` is told of each reuse.
    Outside it (``--no-cache``, a backend called directly, a benchmark) nothing is reused."""
    token = _RECORDER.set(record)
    try:
        yield
    finally:
        _RECORDER.reset(token)


def reusing() -> Callable[[str, str], None] | None:
    """The current run's reuse recorder, or None when nothing may be reused."""
    return _RECORDER.get()


def reusable(stage: str, key: str, make: Callable[[], Any], disk: bool = True,
             valid: Callable[[Any], bool] | None = None) -> Any:
    """make() or, inside :func:`reuse`, the result stored under key (memory, then disk);
    a stored value that ``valid`` refuses (a damaged or forged entry of the wrong kind) is
    recomputed and replaced instead of handed to the run."""
    record = _RECORDER.get()
    if record is None:
        return make()
    hit, where = stage_cache.get(key, disk=disk)
    if hit is not None and valid is not None and not valid(hit):
        hit = None
    if hit is not None:
        record(stage, where)
        return hit
    value = make()
    stage_cache.put(key, value, disk=disk)
    return value
