"""Discovery of components through the ``stressgeo`` entry-point group (pluggy).

One table of kinds drives everything: the hook each kind is collected from, its title in
messages and its base class. An entry point that fails to import is reported and skipped, so
every command keeps working; a hook implementation that matches no hook spec is an error.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from importlib import metadata

import pluggy

from workbench.errors import PluginError
from workbench.plugin import components, hookspecs

ENTRY_POINT_GROUP = "stressgeo"


@dataclass(frozen=True)
class Kind:
    name: str                       # as the registry and `stressgeo plugins` spell it
    title: str                      # in messages: "unknown backend 'x'"
    hook: str                       # the hook spec that collects it
    base: type[components.Component]


KINDS: dict[str, Kind] = {k.name: k for k in (
    Kind("packing", "packing source", "stressgeo_packing_sources", components.PackingSource),
    Kind("fabric", "fabric estimator", "stressgeo_fabric_estimators",
         components.FabricEstimator),
    Kind("backend", "backend", "stressgeo_backends", components.Backend),
    Kind("reporter", "reporter", "stressgeo_reporters", components.Reporter),
    Kind("domain", "domain reader", "stressgeo_domain_readers", components.DomainReader),
    Kind("command", "command", "stressgeo_commands", components.Command),
)}
KIND_TITLES = {k.name: k.title for k in KINDS.values()}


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


@dataclass
class Registry:
    """All components by kind and name, with the distribution each came from."""

    entries: dict[str, dict[str, Entry]] = field(
        default_factory=lambda: {k: {} for k in KINDS})
    failures: list[LoadFailure] = field(default_factory=list)

    @classmethod
    def from_plugin_manager(cls, pm: pluggy.PluginManager,
                            origin: dict[int, str] | None = None,
                            failures: list[LoadFailure] | None = None) -> Registry:
        reg = cls(failures=list(failures or []))
        origin = origin or {}
        for kind in KINDS.values():
            for impl in getattr(pm.hook, kind.hook).get_hookimpls():
                dist = origin.get(id(impl.plugin), impl.plugin_name)
                try:
                    found = list(impl.function() or [])
                except Exception as exc:  # a third-party hook that crashes is skipped
                    reg.failures.append(LoadFailure(impl.plugin_name, dist,
                                                    f"{kind.hook}: {type(exc).__name__}: {exc}"))
                    continue
                for comp in found:
                    reg.add(kind.name, comp, dist)
        return reg

    def add(self, kind: str, comp: type[components.Component], dist: str) -> None:
        k = KINDS[kind]
        if not (isinstance(comp, type) and issubclass(comp, k.base)):
            raise PluginError(f"plugin from {dist} returned {comp!r} as a {k.title}, "
                              f"expected a subclass of workbench.{k.base.__name__}")
        name = getattr(comp, "name", None)
        if not isinstance(name, str) or not name:
            raise PluginError(f"{k.title} {comp.__qualname__} from {dist} has no name")
        if name in self.entries[kind]:
            other = self.entries[kind][name].distribution
            raise PluginError(f"two {k.title}s are named {name!r}: "
                              f"one from {other}, one from {dist}")
        self.entries[kind][name] = Entry(kind, name, comp, dist)

    def names(self, kind: str) -> list[str]:
        return sorted(self.entries[kind])

    def get(self, kind: str, name: str) -> type[components.Component]:
        try:
            return self.entries[kind][name].component
        except KeyError:
            raise KeyError(name) from None

    def all(self) -> list[Entry]:
        return [e for kind in KINDS for e in sorted(self.entries[kind].values(),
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


def load_entry_points(pm: pluggy.PluginManager) -> tuple[dict[int, str], list[LoadFailure]]:
    """Register every ``stressgeo`` entry point; one that fails to import is skipped and
    reported. Returns each plugin's distribution (by id) and the failures."""
    origin: dict[int, str] = {}
    failures: list[LoadFailure] = []
    labels: dict[int, str] = {}
    for ep in sorted(metadata.entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        dist = _distribution_label(ep.dist, labels)
        if pm.get_plugin(ep.name) is not None or pm.is_blocked(ep.name):
            continue
        try:
            plugin = ep.load()
            pm.register(plugin, name=ep.name)
        except Exception as exc:  # any import-time failure of a third-party plugin
            failures.append(LoadFailure(ep.name, dist, f"{type(exc).__name__}: {exc}"))
            continue
        origin[id(plugin)] = dist
    try:
        pm.check_pending()
    except pluggy.PluginValidationError as exc:
        raise PluginError(f"plugin {pm.get_name(exc.plugin)!r}: {exc}") from None
    return origin, failures


@lru_cache(maxsize=1)
def default_registry() -> Registry:
    """The registry of every installed plugin (built-ins included), loaded once."""
    pm = make_plugin_manager()
    origin, failures = load_entry_points(pm)
    return Registry.from_plugin_manager(pm, origin, failures)
