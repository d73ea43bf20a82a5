"""The plugin contract: the registry's table of kinds and its error paths, entry points that
fail to load, hook implementations that match no spec, declared capabilities, a light
``from workbench import hookimpl``."""

from __future__ import annotations

import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

from workbench import Backend, FabricEstimator, PackingSource, hookimpl, load_case, run_case
from workbench.errors import PluginError
from workbench.plugin import registry as reg
from workbench.plugin.capabilities import AveragingEstimator, FileImporter, GrainFabric
from workbench.plugin.registry import KINDS, Registry, default_registry


class Named(FabricEstimator):
    name = "named"


class NoName(FabricEstimator):
    pass


def test_every_kind_has_a_hook_spec_and_a_base_class():
    from workbench.plugin import hookspecs

    for kind in KINDS.values():
        assert callable(getattr(hookspecs, kind.hook))
        assert kind.base.kind == kind.name


def test_registry_refuses_a_duplicate_name():
    r = Registry()
    r.add("fabric", Named, "dist-a 1.0")
    with pytest.raises(PluginError, match="two fabric estimators are named 'named': one from "
                                          "dist-a 1.0, one from dist-b 2.0"):
        r.add("fabric", Named, "dist-b 2.0")


def test_registry_refuses_a_component_of_the_wrong_kind():
    with pytest.raises(PluginError, match="expected a subclass of workbench.PackingSource"):
        Registry().add("packing", Named, "dist 1.0")
    with pytest.raises(PluginError, match="expected a subclass"):
        Registry().add("backend", object, "dist 1.0")


def test_registry_refuses_a_component_without_a_name():
    with pytest.raises(PluginError, match="NoName from dist 1.0 has no name"):
        Registry().add("fabric", NoName, "dist 1.0")


class _BrokenEntryPoint:
    """An entry point whose module raises on import, as a broken third-party plugin does."""

    name = "broken-plugin"
    dist = type("D", (), {"name": "broken-dist", "version": "0.0.1"})()

    def load(self):
        raise ImportError("No module named 'missing_dependency'")


class _StrayHooks:
    """A plugin module with a marked function that matches no hook spec (a typo)."""

    @staticmethod
    @hookimpl
    def stressgeo_fabric_estimator():   # the spec is stressgeo_fabric_estimators
        return []


class _StrayEntryPoint:
    name = "stray-plugin"
    dist = type("D", (), {"name": "stray-dist", "version": "1.0"})()

    def load(self):
        return _StrayHooks


def _with_entry_points(monkeypatch, *extra):
    real = metadata.entry_points(group=reg.ENTRY_POINT_GROUP)
    monkeypatch.setattr(reg.metadata, "entry_points",
                        lambda group: [*real, *extra] if group == reg.ENTRY_POINT_GROUP else [])


def test_a_plugin_that_fails_to_import_is_reported_and_skipped(monkeypatch, capsys):
    _with_entry_points(monkeypatch, _BrokenEntryPoint())
    pm = reg.make_plugin_manager()
    origin, failures = reg.load_entry_points(pm)
    r = Registry.from_plugin_manager(pm, origin, failures)
    assert [str(f) for f in r.failures] == [
        "plugin 'broken-plugin' from broken-dist 0.0.1 was skipped: ImportError: No module "
        "named 'missing_dependency'"]
    assert "loop" in r.names("fabric") and "fd" in r.names("backend")   # the rest still works
    # and the command line keeps working, naming the failure on stderr
    from workbench.cli import main as cli

    reg.default_registry.cache_clear()
    try:
        assert cli.main(["plugins"]) == 0
    finally:
        reg.default_registry.cache_clear()
    out = capsys.readouterr()
    assert "broken-plugin" in out.err and "loop" in out.out


def test_a_hook_implementation_matching_no_spec_is_an_error(monkeypatch):
    _with_entry_points(monkeypatch, _StrayEntryPoint())
    with pytest.raises(PluginError, match="stray-plugin.*stressgeo_fabric_estimator"):
        reg.load_entry_points(reg.make_plugin_manager())


def test_hookimpl_import_is_light():
    """What a plugin module needs imports pluggy only (its time: benchmarks/bench_plugin_import)."""
    code = ("import sys; from workbench import hookimpl; "
            "print([m for m in ('sympy', 'scipy', 'numpy', 'pydantic') if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


def test_built_in_components_declare_the_capabilities_the_core_reads():
    r = default_registry()
    for name in ("lammps-dump", "mercury", "table", "meshio"):
        assert isinstance(r.get("packing", name), FileImporter), name
    for name in ("loop", "contact"):
        assert isinstance(r.get("fabric", name)(), AveragingEstimator), name
    assert not isinstance(r.get("fabric", "expression")(), AveragingEstimator)


class WrappedGrainFabric:
    """A third-party grain fabric: not a subclass of any built-in class, only the declared
    capability (network, kernel, M, normal_fabric) plus the FabricField interface."""

    def __init__(self, inner):
        self._inner = inner
        self.network, self.kernel, self.M = inner.network, inner.kernel, inner.M
        self.coarse_graining_scale = inner.coarse_graining_scale

    def evaluate(self, points):
        return self._inner.evaluate(points)

    def laplacian_noise(self, points):
        return self._inner.laplacian_noise(points)

    def symbolic(self):
        return None

    def summary(self, points):
        s = self._inner.summary(points)
        return {k: s[k] for k in ("mean", "coarse_graining_scale", "M", "xi_f",
                                  "grain_diameter", "length_unit")}

    def normal_fabric(self, points):
        return self._inner.normal_fabric(points)


class ThirdPartyEstimator(FabricEstimator):
    name = "third-party-grain"
    needs_packing = True

    def estimate(self, params, context):
        from stressgeo_plugins.fabric.loop import GrainFabricParams, LoopEstimator

        return WrappedGrainFabric(LoopEstimator().estimate(GrainFabricParams(M=20.0), context))


def test_a_third_party_grain_fabric_gets_what_the_built_in_one_gets():
    base = default_registry()
    r = Registry(entries={k: dict(v) for k, v in base.entries.items()})
    r.add("fabric", ThirdPartyEstimator, "third-party 1.0")
    case = {"packing": {"source": "synthetic", "size": [30.0, 30.0], "seed": 1},
            "fabric": {"estimator": "third-party-grain"},
            "domain": {"shape": "packing", "region": "box"},
            "loading": {"kind": "uniform", "stress": {"xx": 1.0, "yy": 1.0, "xy": 0.0}},
            "solver": {"backend": "fd", "h": 2.0}}
    from workbench.run.runner import Runner

    res = Runner(load_case(case, registry=r), registry=r).run(write=False)
    assert res.ok, res.error
    rep = res.report()
    assert isinstance(res.fabric, GrainFabric)
    for key in ("network", "validity", "coulomb"):
        assert key in rep, key
    assert rep["validity"]["M"] == pytest.approx(20.0)


def test_a_grain_fabric_without_a_packing_is_refused_before_running():
    case = {"fabric": {"estimator": "loop"},
            "domain": {"shape": "rectangle", "bounds": [0, 0, 1, 1]}}
    from workbench.errors import CaseError
    from workbench.run.validate import validate_case

    c = load_case(case)
    with pytest.raises(CaseError, match=r"\[fabric\] estimator: fabric estimator 'loop' "
                                        r"measures the fabric of a packing"):
        validate_case(c)
    with pytest.raises(CaseError, match="add a \\[packing\\] section"):
        run_case(c, write=False)


def test_a_reused_fabric_measures_its_noise_on_each_domain():
    """The fabric stage is reused across runs with the same packing and fabric; its noise
    floor must be that of each run's own domain, not of the first one it was evaluated on."""
    from workbench.services.cache import stage_cache

    stage_cache.clear()
    base = {"packing": {"source": "synthetic", "size": [40.0, 40.0], "seed": 3},
            "fabric": {"estimator": "loop", "M": 20.0},
            "domain": {"shape": "rectangle", "bounds": [8, 8, 32, 32]}}
    small = {**base, "domain": {"shape": "rectangle", "bounds": [15, 15, 25, 25]}}
    first = run_case(base, write=False)
    second = run_case(small, write=False)
    assert "fabric" in second.report()["reused_stages"]
    stage_cache.clear()
    fresh = run_case(small, write=False)
    n2 = second.classification.numbers["dispersion"]["laplacian_noise"]
    n1 = first.classification.numbers["dispersion"]["laplacian_noise"]
    assert n2 == fresh.classification.numbers["dispersion"]["laplacian_noise"]
    assert n1 != n2


def test_packing_sources_are_file_importers_or_not_by_declaration():
    class NotAFileSource(PackingSource):
        name = "made-up"

    assert not isinstance(NotAFileSource, FileImporter)


class _Hello:
    """A third-party plugin that adds a command."""

    from workbench import Command

    class HelloCommand(Command):
        name = "hello"
        description = "say hello to a name"
        example = "stressgeo hello world"

        @classmethod
        def add_arguments(cls, parser):
            parser.add_argument("who")

        def run(self, args):
            print(f"hello {args.who}")
            return 3

    class RunCommand(HelloCommand):
        name = "run"      # shadows a built-in command: never reached

    @hookimpl
    def stressgeo_commands(self):
        return [self.HelloCommand, self.RunCommand]


def _registry_with(monkeypatch, plugin):
    from workbench.cli import main as cli

    pm = reg.make_plugin_manager()
    origin, failures = reg.load_entry_points(pm)
    pm.register(plugin, name="hello-plugin")
    monkeypatch.setattr(reg, "default_registry",
                        lambda: Registry.from_plugin_manager(pm, origin, failures))
    return cli


def test_a_plugin_command_is_a_subcommand_with_its_example(monkeypatch, capsys):
    cli = _registry_with(monkeypatch, _Hello())
    assert cli.main(["hello", "grains"]) == 3
    assert capsys.readouterr().out == "hello grains\n"
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    out = capsys.readouterr().out
    assert "hello" in out and "stressgeo hello world" in out and "stressgeo bench" in out
    with pytest.raises(SystemExit):
        cli.main(["hello", "--help"])
    assert "example:\n  stressgeo hello world" in capsys.readouterr().out
    # a plugin's "run" does not replace the built-in one
    assert [c.name for c in cli.plugin_commands()] == ["bench", "hello", "sweep"]


def test_an_unknown_command_names_the_installed_ones(capsys):
    from workbench.cli import main as cli

    assert cli.main(["hullo"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: unknown command 'hullo'") and "bench" in err and "run" in err


def test_the_core_imports_no_plugin_module():
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "workbench"
    for path in root.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            assert not any(n.startswith("stressgeo_plugins") for n in names), path


def _builtin_entry_points():
    return [ep for ep in metadata.entry_points(group=reg.ENTRY_POINT_GROUP)
            if ep.dist is not None and ep.dist.metadata["Name"] == reg.BUILTIN_DISTRIBUTION]


def test_built_in_entry_points_declare_exactly_the_component_they_provide():
    """Each built-in entry point is named <component>-<kind> and its module provides that
    component and no other (so importing it on first use finds exactly what was asked for);
    only the domain readers, needed together, go by another name and load at once."""
    seen = set()
    for ep in _builtin_entry_points():
        pm = reg.make_plugin_manager()
        plugin = ep.load()
        pm.register(plugin, name=ep.name)
        r = Registry()
        r.collect(pm, {})
        provided = [(e.kind, e.name) for e in r.all()]
        declared = reg._declared(ep, f"{reg.BUILTIN_DISTRIBUTION} 0")
        if declared is None:
            assert {k for k, _ in provided} == {"domain"}, ep.name
        else:
            assert provided == [declared], ep.name
        seen.update(provided)
    assert ("backend", "fd") in seen and ("packing", "lammps-dump") in seen


def test_a_run_imports_only_the_built_in_plugins_its_case_names(tmp_path):
    case = Path(__file__).resolve().parents[2] / "cases" / "uniform-compression.toml"
    code = ("import sys; from workbench.cli.main import main; "
            f"rc = main(['run', {str(case)!r}, '-q', '--no-cache', '--out', "
            f"{str(tmp_path / 'out')!r}]); "
            "print(rc, sorted(m for m in sys.modules if m.startswith('stressgeo_plugins.') "
            "and m.count('.') == 2))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split(" ", 1)
    assert out[0] == "0"
    assert eval(out[1]) == ["stressgeo_plugins.backends.fd",            # noqa: S307
                            "stressgeo_plugins.fabric.expression",
                            "stressgeo_plugins.meshing.domain_files",
                            "stressgeo_plugins.reporters.json_report",
                            "stressgeo_plugins.reporters.vtu_report"]
    # and the whole set is still there for whoever asks for it
    r = default_registry()
    assert {"fd", "mfem"} <= set(r.names("backend")) and "lammps-dump" in r.names("packing")


class _ClashingHooks:
    class Fd(Backend):
        name = "fd"
        description = "a third-party backend named like the built-in"

    @staticmethod
    @hookimpl
    def stressgeo_backends():
        return [_ClashingHooks.Fd]


class _ClashingEntryPoint:
    name = "other-fd"
    dist = type("D", (), {"name": "other-dist", "version": "1.0"})()

    def load(self):
        return _ClashingHooks


def test_a_third_party_name_clash_with_a_not_yet_imported_built_in_is_an_error(monkeypatch):
    _with_entry_points(monkeypatch, _ClashingEntryPoint())
    reg.default_registry.cache_clear()
    try:
        with pytest.raises(PluginError, match="two backends are named 'fd'.*stressgeo"):
            reg.default_registry()
    finally:
        reg.default_registry.cache_clear()


def test_a_built_in_that_fails_on_first_use_is_a_failure_and_an_unknown_name():
    class Broken:
        name = "broken-backend"

        def load(self):
            raise ImportError("No module named 'missing_dependency'")

    pm = reg.make_plugin_manager()
    r = Registry()
    r.defer("backend", "broken", reg._later(pm, r, Broken(), "stressgeo 0", {}), "stressgeo 0")
    with pytest.raises(KeyError):
        r.get("backend", "broken")
    assert [str(f) for f in r.failures] == [
        "plugin 'broken-backend' from stressgeo 0 was skipped: ImportError: No module named "
        "'missing_dependency'"]


def test_output_cut_short_by_the_reader_ends_quietly():
    """`stressgeo plugins | head -1`: the reader leaves early; no error line, no traceback."""
    out = subprocess.run(f"{sys.executable} -m workbench.cli.main plugins | head -1",
                         shell=True, capture_output=True, text=True, check=True)
    assert out.stdout.startswith("packing source") and out.stderr == ""
