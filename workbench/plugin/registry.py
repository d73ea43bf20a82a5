"""Discovery of components through the ``stressgeo`` entry-point group (pluggy).

One table of kinds drives everything: the hook each kind is collected from, its title in
messages and its base class. An entry point that fails to import is reported and skipped, so
every command keeps working; a hook implementation that matches no hook spec is an error.

One loading policy for every distribution's entry points: an entry point named
``<component>-<kind>`` (``fd-backend``, ``lammps-dump-source``) declares the one component its
module provides, and is imported when that component is first asked for, so a run imports the
plugins its case names; any other entry point is imported when the registry is built, so its
failures and name clashes show at once. Declared names take part in the clash check before
any import. Whatever needs the whole set (``names``, ``all``, ``entries``) imports the rest
first.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from importlib import metadata

import pluggy

from workbench.errors import PluginError
from workbench.plugin import components, hookspecs

ENTRY_POINT_GROUP = "stressgeo"
#: this distribution (its built-in entry points all declare their component by name)
BUILTIN_DISTRIBUTION = "stressgeo"


@dataclass(frozen=True)
class Kind:
    name: str                       # as the registry and `stressgeo plugins` spell it
    title: str                      # in messages: "unknown backend 'x'"
    hook: str                       # the hook spec that collects it
    base: type[components.Component]
    #: the last word of a built-in entry point named for its component ("fd-backend"); None:
    #: the kind's built-ins are imported at once (the domain readers are needed together)
    suffix: str | None


KINDS: dict[str, Kind] = {k.name: k for k in (
    Kind("packing", "packing source", "stressgeo_packing_sources", components.PackingSource,
         "source"),
    Kind("fabric", "fabric estimator", "stressgeo_fabric_estimators",
         components.FabricEstimator, "fabric"),
    Kind("backend", "backend", "stressgeo_backends", components.Backend, "backend"),
    Kind("reporter", "reporter", "stressgeo_reporters", components.Reporter, "reporter"),
    Kind("domain", "domain reader", "stressgeo_domain_readers", components.DomainReader,
         None),
    Kind("command", "command", "stressgeo_commands", components.Command, "command"),
)}
KIND_TITLES = {k.name: k.title for k in KINDS.values()}
KIND_OF_SUFFIX = {k.suffix: k.name for k in KINDS.values() if k.suffix}


@dataclass(frozen=True)
class Entry:
    kind: str
    name: str
    component: type[components.Component]
    distribution: str


@dataclass(frozen=True)
class LoadFailure:
    """An entry point that could not be loaded, with the reason in one line."""

    entry_point: str
    distribution: str
    error: str

    def __str__(self) -> str:
        return f"plugin {self.entry_point!r} from {self.distribution} was skipped: {self.error}"


class Registry:
    """All components by kind and name, with the distribution each came from; built-ins not
    yet imported are kept as loaders under the (kind, name) their entry point declares."""

    def __init__(self, entries: dict[str, dict[str, Entry]] | None = None,
                 failures: list[LoadFailure] | None = None):
        self._entries = entries if entries is not None else {k: {} for k in KINDS}
        self.failures = list(failures or [])
        self._pending: dict[tuple[str, str], tuple[Callable[[], None], str]] = {}
        self._lock = threading.RLock()   # runs in threads (a Dask worker's) share it

    @classmethod
    def from_plugin_manager(cls, pm: pluggy.PluginManager,
                            origin: dict[int, str] | None = None,
                            failures: list[LoadFailure] | None = None) -> Registry:
        reg = cls(failures=failures)
        reg.collect(pm, origin or {})
        return reg

    def collect(self, pm: pluggy.PluginManager, origin: dict[int, str], plugin=None) -> None:
        """Add the components the registered plugins' hooks return (only ``plugin``'s, if
        given); a third-party hook that crashes is reported and skipped."""
        for kind in KINDS.values():
            for impl in getattr(pm.hook, kind.hook).get_hookimpls():
                if plugin is not None and impl.plugin is not plugin:
                    continue
                dist = origin.get(id(impl.plugin), impl.plugin_name)
                try:
                    found = list(impl.function() or [])
                except Exception as exc:  # a third-party hook that crashes is skipped
                    self.failures.append(LoadFailure(impl.plugin_name, dist,
                                                     f"{kind.hook}: {type(exc).__name__}: {exc}"))
                    continue
                for comp in found:
                    self.add(kind.name, comp, dist)

    def defer(self, kind: str, name: str, load: Callable[[], None], dist: str) -> None:
        """Remember a built-in's loader under the component it declares."""
        self._clash(kind, name, dist)
        self._pending[(kind, name)] = (load, dist)

    def _clash(self, kind: str, name: str, dist: str) -> None:
        other = (self._entries[kind][name].distribution if name in self._entries[kind]
                 else self._pending[(kind, name)][1] if (kind, name) in self._pending else None)
        if other is not None:
            raise PluginError(f"two {KINDS[kind].title}s are named {name!r}: "
                              f"one from {other}, one from {dist}")

    def add(self, kind: str, comp: type[components.Component], dist: str) -> None:
        k = KINDS[kind]
        if not (isinstance(comp, type) and issubclass(comp, k.base)):
            raise PluginError(f"plugin from {dist} returned {comp!r} as a {k.title}, "
                              f"expected a subclass of workbench.{k.base.__name__}")
        name = getattr(comp, "name", None)
        if not isinstance(name, str) or not name:
            raise PluginError(f"{k.title} {comp.__qualname__} from {dist} has no name")
        self._clash(kind, name, dist)
        self._entries[kind][name] = Entry(kind, name, comp, dist)

    def load_all(self) -> None:
        """Import every built-in not imported yet."""
        with self._lock:
            while self._pending:
                key = next(iter(self._pending))
                self._pending.pop(key)[0]()

    @property
    def entries(self) -> dict[str, dict[str, Entry]]:
        self.load_all()
        return self._entries

    def entry(self, kind: str, name: str) -> Entry | None:
        """The entry of that component (importing its built-in plugin if need be), or None."""
        if name not in self._entries[kind]:
            with self._lock:
                pending = self._pending.pop((kind, name), None)
                if pending is not None:
                    pending[0]()
                if name not in self._entries[kind]:   # not where its entry point says
                    self.load_all()
        return self._entries[kind].get(name)

    def names(self, kind: str) -> list[str]:
        return sorted(self.entries[kind])

    def get(self, kind: str, name: str) -> type[components.Component]:
        entry = self.entry(kind, name)
        if entry is None:
            raise KeyError(name)
        return entry.component

    def all(self) -> list[Entry]:
        entries = self.entries
        return [e for kind in KINDS for e in sorted(entries[kind].values(),
                                                     key=lambda e: e.name)]


def make_plugin_manager() -> pluggy.PluginManager:
    pm = pluggy.PluginManager(ENTRY_POINT_GROUP)
    pm.add_hookspecs(hookspecs)
    return pm


def _distribution_label(dist: metadata.Distribution | None, seen: dict[int, str]) -> str:
    """"name version" of a distribution, its metadata file parsed once per distribution
    (``dist.name`` and ``dist.version`` parse it again on every access)."""
    if dist is None:
        return "unknown distribution"
    if id(dist) not in seen:
        md = getattr(dist, "metadata", None)
        seen[id(dist)] = (f"{md['Name']} {md['Version']}" if md is not None
                          else f"{dist.name} {dist.version}")
    return seen[id(dist)]


def _declared(ep, dist: str) -> tuple[str, str] | None:
    """(kind, name) an entry point declares by its name ``<name>-<kind>`` (``fd-backend``),
    whatever its distribution; None for any other name (imported at once)."""
    name, _, suffix = ep.name.rpartition("-")
    kind = KIND_OF_SUFFIX.get(suffix)
    return (kind, name) if kind and name else None


def _register(pm: pluggy.PluginManager, ep, dist: str, origin: dict[int, str],
              failures: list[LoadFailure]):
    """Import an entry point and register it; None (and a failure noted) if it fails."""
    try:
        plugin = ep.load()
        pm.register(plugin, name=ep.name)
    except Exception as exc:  # any import-time failure of a third-party plugin
        failures.append(LoadFailure(ep.name, dist, f"{type(exc).__name__}: {exc}"))
        return None
    origin[id(plugin)] = dist
    return plugin


def _check(pm: pluggy.PluginManager) -> None:
    try:
        pm.check_pending()
    except pluggy.PluginValidationError as exc:
        raise PluginError(f"plugin {pm.get_name(exc.plugin)!r}: {exc}") from None


def load_entry_points(pm: pluggy.PluginManager, registry: Registry | None = None
                      ) -> tuple[dict[int, str], list[LoadFailure]]:
    """Register every ``stressgeo`` entry point; one that fails to import is skipped and
    reported. With a ``registry``, the built-ins are left to it to import on first use.
    Returns each plugin's distribution (by id) and the failures."""
    origin: dict[int, str] = {}
    failures: list[LoadFailure] = []
    labels: dict[int, str] = {}
    for ep in sorted(metadata.entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        dist = _distribution_label(ep.dist, labels)
        if pm.get_plugin(ep.name) is not None or pm.is_blocked(ep.name):
            continue
        declared = _declared(ep, dist) if registry is not None else None
        if declared is not None:
            registry.defer(*declared, _later(pm, registry, ep, dist, origin), dist)
            continue
        _register(pm, ep, dist, origin, failures)
    _check(pm)
    return origin, failures


def _later(pm, registry: Registry, ep, dist: str, origin: dict[int, str]):
    def load() -> None:
        plugin = _register(pm, ep, dist, origin, registry.failures)
        if plugin is not None:
            _check(pm)
            registry.collect(pm, origin, plugin)
    return load


@lru_cache(maxsize=1)
def default_registry() -> Registry:
    """The registry of every installed plugin (built-ins included), loaded once."""
    pm = make_plugin_manager()
    registry = Registry()
    origin, failures = load_entry_points(pm, registry)
    registry.failures.extend(failures)
    registry.collect(pm, origin)
    return registry
