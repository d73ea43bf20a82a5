"""Running a case: the stages in order, each only when the case needs it.

A case without [solver] stops after the verdict; a case with an expression fabric never
loads a packing; no stage imports a heavy library unless its plugin needs it. When a stage
fails, what was computed so far (the verdict at least) is still reported, with the error,
and the run counts as failed. Packing, fabric, verdict and fabric summary are reused, within
a process and across runs (on disk), when every input they read is unchanged
(workbench.services.cache).
"""

from __future__ import annotations

import copy
import json
import time
from collections.abc import Callable
from contextlib import contextmanager, nullcontext
from pathlib import Path

from workbench.case.loader import Case, load_case
from workbench.case.loads import case_loads
from workbench.continuum.problem import Problem
from workbench.continuum.verdict import with_behaviour
from workbench.errors import EXIT_COMPUTATION, StressgeoError
from workbench.plugin.components import Context
from workbench.plugin.registry import Registry, default_registry
from workbench.run import stages
from workbench.run.contract import calling
from workbench.run.failures import failure_fields
from workbench.run.result import RunResult
from workbench.run.validate import validate_case
from workbench.services.cache import code_fingerprint, content_key, reusable, reuse
from workbench.services.outputs import StagedOutput, atomic_write_text, check_output_dir
from workbench.version import __version__

#: the case sections the verdict and the fabric summary read
_VERDICT_READS = ("packing", "fabric", "domain", "verdict")
#: ... the boundary data (when it needs no fabric), and the problem's rhs and exact solution
_LOAD_READS = ("domain", "loading", "probe")
_PROBLEM_READS = ("packing", "fabric", "domain", "loading", "probe")


class Runner:
    """Runs one case; ``on_stage`` (if given) is told the name of each stage as it starts;
    ``cache`` False: no stage cache, in memory or on disk."""

    def __init__(self, case: Case, registry: Registry | None = None,
                 on_stage: Callable[[str], None] | None = None, cache: bool = True):
        self.case = case
        self.on_stage = on_stage
        self.registry = registry or default_registry()
        self.context = Context(case.base_dir, packing_loader=self._packing)
        self.loads = case_loads(case, self.context)
        self.cache = cache              # False: no stage cache, in memory or on disk
        self.reused: list[str] = []     # stages whose result came from the cache
        self.from_disk: list[str] = []  # ... of those, the ones read from disk
        self._before: dict[str, float] = {}   # seconds of what ran before run(): validation
        self._fabric = self._verdict = None

    def _versions(self, kinds: tuple[str, ...]) -> tuple:
        """What computes a cached stage: the whole core's source (every stage calls core
        modules beyond its own: forces, network, verdict...), and the distribution (name,
        version) and source of the components of those kinds the case names: the module
        and the package it sits in (its helpers: the contact fabric imports the loop's)."""
        m = self.case.model
        names = {"packing": m.packing.source if m.packing else None,
                 "fabric": m.fabric.estimator}
        out: list = [code_fingerprint("workbench")]
        for kind, name in ((k, names[k]) for k in kinds):
            entry = self.registry.entry(kind, name) if name else None
            if entry is not None:
                module = entry.component.__module__
                out.append([kind, name, entry.distribution,
                            code_fingerprint(module, module.rpartition(".")[0] or module)])
        return tuple(out)

    def cached(self, stage: str, sections: tuple[str, ...], make,
               kinds: tuple[str, ...] = ("packing", "fabric"), kind: type | None = None):
        """A stage result from the cache (memory, then disk) when the case sections it reads,
        the files they name and the code of the components of ``kinds`` are unchanged."""
        if not self.cache:
            return make()
        raw = self.case.raw
        key = content_key(stage, *[raw.get(s) or {} for s in sections],
                          base_dir=self.case.base_dir, versions=self._versions(kinds))
        with reuse(self._record):
            return reusable(stage, key, make,
                            valid=None if kind is None else lambda v: isinstance(v, kind))

    def _record(self, stage: str, where: str) -> None:
        """A result reused from the cache ("memory" or "disk")."""
        self.reused.append(stage)
        if where == "disk":
            self.from_disk.append(stage)

    def _packing(self):
        from workbench.grains.packing import Packing

        return self.cached("packing", ("packing",),
                            lambda: stages.load_packing(self.case, self.registry, self.context),
                            ("packing",), kind=Packing)

    @contextmanager
    def _stage(self, result: RunResult, name: str):
        if self.on_stage is not None:
            self.on_stage(name)
        t0 = time.perf_counter()
        try:
            yield
        except Exception as exc:
            result.fail(exc, name)
            raise
        finally:
            result.stages[name] = round(time.perf_counter() - t0, 6)

    def validate(self, out: str | Path | None = None, write: bool = True) -> None:
        """validate_case for this run (its fabric and verdict become the run's), timed as the
        run's first stage ("validate"). In a cached run, the checks of the loads' formulas
        that passed before with the same inputs are not repeated (their symbolic derivatives
        are the costly part of a manufactured case)."""
        if self.on_stage is not None:
            self.on_stage("validate")
        t0 = time.perf_counter()
        with reuse(self._record) if self.cache else nullcontext():
            # an ill-posed solve is refused by the run itself, with the verdict reported
            validate_case(self.case, self.registry, out=out, write=write, run=self,
                          refuse_ill_posed=False)
        self._before["validate"] = round(time.perf_counter() - t0, 6)

    def run(self, out: str | Path | None = None, write: bool = True) -> RunResult:
        case = self.case
        result = RunResult(case=case, domain=None)
        result.stages.update(self._before)
        outdir = self._output_dir(result, out) if write else None
        if write and outdir is None:
            return result  # nowhere to write a report: the error alone says why
        try:
            with reuse(self._record) if self.cache else nullcontext():
                self._run(result)
        except Exception as exc:  # every failure is reported, with its stage
            result.fail(exc, "setup")
        if self.reused:
            result.extra["reused_stages"] = list(dict.fromkeys(self.reused))   # once each
        if self.from_disk:
            result.extra["cached_on_disk"] = list(dict.fromkeys(self.from_disk))
        if outdir is not None:
            self.write_reports(result, outdir)
        return result

    def _output_dir(self, result: RunResult, out: str | Path | None) -> Path | None:
        """The run's output folder, or None (and the result failed) when it cannot take the
        run's files."""
        outdir = self.case.output_dir(out)
        try:
            check_output_dir(outdir, "--out" if out is not None else "[output] dir")
        except StressgeoError as exc:
            result.fail(exc, "output")
            return None
        return outdir

    def failed(self, exc: BaseException, stage: str, out: str | Path | None,
               write: bool) -> RunResult:
        """The result of a run that failed before its stages (a plugin failing while the
        case was validated), with its report.json when the run writes files."""
        result = RunResult(case=self.case, domain=None)
        result.fail(exc, stage)
        outdir = self._output_dir(result, out) if write else None
        if outdir is not None:
            self.write_reports(result, outdir)
        return result

    def _run(self, result: RunResult) -> None:
        case, m, loads, stage = self.case, self.case.model, self.loads, self._stage
        boundary = network = None
        if m.domain.shape != "packing":
            with stage(result, "domain"):
                result.domain = case.domain()
            if m.solver is not None and loads is not None and not loads.needs_fabric:
                with stage(result, "loading"):   # cheap; refuses unbalanced loads early
                    boundary = self.cached("loading", _LOAD_READS,
                                            lambda: loads.boundary(result.domain), ())
        if m.packing is not None:
            with stage(result, "packing"):
                result.packing = self.context.packing
                result.extra["packing"] = result.packing.summary()
        with stage(result, "fabric"):
            result.fabric = self.fabric()
        if m.packing is not None:
            with stage(result, "network"):
                network = stages.contact_network(result.packing, result.fabric)
        if result.domain is None:
            with stage(result, "domain"):
                result.domain = stages.packing_domain(case, result.packing, network,
                                                      result.fabric)
        if m.solver is not None and loads is not None and boundary is None:
            with stage(result, "loading"):
                boundary, summary = self.cached(
                    "loading", _PROBLEM_READS,
                    lambda: (loads.boundary(result.domain, result.fabric), loads.summary))
                if summary is not None:
                    result.extra["boundary_loads"] = copy.deepcopy(summary)
        with stage(result, "verdict"):   # never a verdict on a NaN or infinite fabric
            result.classification = self.verdict(result.domain, result.fabric)
        with stage(result, "fabric summary"):
            report = copy.deepcopy(self.cached(
                "fabric summary", _VERDICT_READS,
                lambda: stages.fabric_report(case, result.fabric, result.domain, network),
                kind=dict))
            result.fabric_summary = report.pop("fabric")
            result.extra.update(report)
        if m.verdict.floquet is not None:
            with stage(result, "floquet"):
                result.extra["floquet"] = copy.deepcopy(self.cached(
                    "floquet", _VERDICT_READS,
                    lambda: stages.floquet(case, result.fabric, result.domain)))
        if m.solver is not None:
            with stage(result, "solve"):
                stages.refuse_ill_posed(case, result.classification)
        if m.solver is not None and loads is not None:
            with stage(result, "problem"):
                rhs, exact = self.cached(
                    "problem", _PROBLEM_READS,
                    lambda: stages.problem_parts(loads, result.domain, result.fabric))
                result.problem = Problem(result.domain, result.fabric, boundary, rhs, exact)
            with stage(result, "solve"):
                result.solution = stages.solve(case, self.registry, result.problem)
            if result.problem.exact is not None:
                with stage(result, "errors"):
                    result.errors = stages.exact_errors(result.problem, result.solution)
            if m.packing is not None:
                with stage(result, "coulomb"):
                    check = stages.coulomb(result.fabric, result.packing, result.solution)
                    if check is not None:
                        result.extra["coulomb"] = check
        if m.discrete is not None:
            with stage(result, "discrete"):
                self._discrete(result, network)
        if m.probe is not None or m.verdict.behaviour_tests:
            with stage(result, "behaviour"):
                self._behaviour(result, network)

    def _behaviour(self, result: RunResult, network) -> None:
        """The behaviour tests (continuum/behaviour.py): checks of the solve and the grains'
        own answer, reported beside the verdict, which they never change."""
        from workbench.continuum.behaviour import Behaviour
        from workbench.continuum.probe import default_depths
        from workbench.plugin.capabilities import GrainFabric

        m, res = self.case.model, result
        media = stages.behaviour_media(self.case, self.registry, res.domain, res.fabric,
                                       network, res.packing)
        probe = None
        if m.probe is not None:
            g = self.loads.geometry(res.domain)
            continuum = (res.solution.stress, res.problem.boundary) \
                if res.solution is not None else (None, None)
            grains = stages.coarse_grained_stress(res.forces, res.fabric) \
                if res.forces is not None and isinstance(res.fabric, GrainFabric) else None
            probe = (g, m.probe.depths or default_depths(g), m.probe.profile_points,
                     continuum, grains)
        out = Behaviour(res.domain, res.fabric, media, file=self.case.file).run(
            m.verdict.behaviour_tests, probe)
        if out is None:
            return
        c, grains = res.classification, out["grains"]
        if grains is not None:
            grains["equation_type"] = c.numbers.get("type")
            if grains.get("obeys_continuum") is False and c.numbers.get("type") != "elliptic":
                grains["statement"] = None   # the continuum's answer is not elastic-like
                grains["obeys_continuum"] = None
        res.classification = with_behaviour(c, out)

    # validation asks for the fabric and verdict of an analytic fabric first, the stages of
    # the run then reuse them: each is computed (or read from the stage cache) once per run
    def fabric(self):
        """The fabric stage's result (the stage cache's when its inputs are unchanged)."""
        if self._fabric is None:
            self._fabric = self.cached(
                "fabric", ("packing", "fabric"),
                lambda: stages.estimate_fabric(self.case, self.registry, self.context))
        return self._fabric

    def verdict(self, domain, fabric):
        """The verdict stage's result (the stage cache's when its inputs are unchanged); its
        type certificate is the one the backends then accept or refuse the fabric by."""
        if self._verdict is None:
            from workbench.continuum.equation_type import remember
            from workbench.continuum.verdict import Classification

            self._verdict = self.cached(
                "verdict", _VERDICT_READS,
                lambda: stages.checked_verdict(self.case, fabric, domain), kind=Classification)
            remember(fabric, domain, self._verdict.numbers["principal_symbol"])
        return self._verdict

    def _discrete(self, result: RunResult, network) -> None:
        """Grain-scale forces, loop potentials and discrete Airy check (docs/theory.md §9),
        and when asked the comparison of continuum and coarse-grained discrete stress."""
        from workbench.grains.potentials import discrete_report

        case, spec = self.case, self.case.model.discrete
        forces = stages.grain_forces(case, network, result.packing, result.domain, self.loads)
        result.forces = forces
        result.extra["discrete"] = discrete_report(forces)
        result.extra["discrete"]["area_fraction"] = stages.area_fraction(result.packing)
        if result.extra.get("coulomb", {}).get("checked"):
            # the grains' own Coulomb test next to the continuum's two (docs/theory.md §8)
            result.extra["coulomb"]["grain_contacts_beyond"] = \
                result.extra["discrete"]["coulomb_fraction"]
        if not spec.compare or result.solution is None:
            return
        comparison = stages.compare(case, result.fabric, forces, result.solution,
                                    result.domain, self.registry, result.problem)
        study = stages.load_window_study(case, result.fabric, network, result.packing,
                                         self.loads, forces, result.solution, result.domain)
        if study is not None:
            comparison["windows"] = study
        if spec.M_sweep:
            comparison["sweep"] = [
                stages.sweep_point(case, self.registry, self.context, forces, result.problem, M)
                for M in spec.M_sweep]
        result.extra["comparison"] = comparison

    def _write_staged(self, result: RunResult, staged: StagedOutput,
                      formats: list[str]) -> list[Path]:
        """Each reporter's files in the staging folder (report.json always); their paths."""
        written: list[Path] = []
        for fmt in formats:
            if fmt != "json" and result.domain is None:
                continue   # the run failed before it had a domain: only report.json says why
            reporter = self.registry.get("reporter", fmt)()
            if self.on_stage is not None:       # the status line names the reporter
                self.on_stage(f"report:{fmt}")
            t0 = time.perf_counter()
            try:
                written += calling(stages.component("reporter", fmt), lambda r=reporter, f=fmt:
                                   r.write(result, staged.path,
                                           self.case.params.get(f"output.{f}")))
            except Exception as exc:
                result.fail(exc, f"report:{fmt}")
            result.outputs = [staged.final(p) for p in written]
            result.stages[f"report:{fmt}"] = round(time.perf_counter() - t0, 6)
        if not (staged.path / "report.json").is_file():   # the json reporter itself failed
            written.append(atomic_write_text(staged.path / "report.json", json.dumps(
                {"stressgeo": __version__, "case": {"name": self.case.name,
                                                    "file": self.case.file},
                 "status": "failed", "files": ["report.json"],
                 **failure_fields(result.error, result.failed_stage)},
                indent=2) + "\n"))
        return written

    def write_reports(self, result: RunResult, outdir: Path) -> None:
        """Write every requested report (and always report.json) into a staging folder that
        then replaces outdir as a whole, so no file of an earlier run survives beside this
        run's."""
        formats = list(dict.fromkeys(self.case.model.output.formats))
        if "json" not in formats:
            formats.append("json")   # it says why a run failed, and marks the folder as ours
        # html after the pictures it shows; json last, so its stage timings include the others
        formats.sort(key=lambda f: {"html": 1, "json": 2}.get(f, 0))
        try:
            staged = StagedOutput(outdir)
        except StressgeoError as exc:
            result.fail(exc, "output")
            return
        try:
            written = self._write_staged(result, staged, formats)
        except BaseException:   # interrupted (Ctrl-C) while writing: no staging folder left
            staged.discard()
            raise
        staged.keep_only(written)   # a failed reporter's partial file is not kept
        try:
            staged.commit()
        except StressgeoError as exc:
            result.fail(exc, "output")
            result.outputs = []
            return
        result.outputs = [staged.final(p) for p in written]


def run_case(case: Case | str | Path | dict, out: str | Path | None = None,
             write: bool = True, on_stage: Callable[[str], None] | None = None,
             cache: bool = True) -> RunResult:
    """Load and validate (if needed) and run a case: the Python API behind `stressgeo run`.
    ``cache``: reuse unchanged stages of earlier runs (in memory and on disk)."""
    if not isinstance(case, Case):
        case = load_case(case)
    runner = Runner(case, on_stage=on_stage, cache=cache)
    try:
        runner.validate(out=out, write=write)
    except StressgeoError as exc:
        if exc.exit_code != EXIT_COMPUTATION:
            raise   # an input problem: refused before anything runs, nothing written
        return runner.failed(exc, "validate", out, write)
    except Exception as exc:   # a plugin's bug met while validating: reported like a stage's
        return runner.failed(exc, "validate", out, write)
    return runner.run(out=out, write=write)
