"""`stressgeo`: run, check, report and list cases and plugins; plugin commands add the
rest (`stressgeo sweep` and `stressgeo bench` are two). A thin shell over the Python API.

Exit status: 0 when the run (or check) succeeded, 2 for a problem with an input (case file,
packing or domain file, output folder), 1 for a failed computation. Errors are one line on
stderr; ``--debug`` adds the traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import traceback

from workbench.case.loader import load_case
from workbench.errors import EXIT_COMPUTATION, StressgeoError
from workbench.run.failures import as_workbench_error


def _report_error(exc: BaseException, debug: bool) -> None:
    if debug:
        traceback.print_exception(exc, file=sys.stderr)
    print(f"error: {exc}", file=sys.stderr)


def _say(args, *lines: str) -> None:
    """Print unless --quiet."""
    if not args.quiet:
        for line in lines:
            print(line)


def _cmd_run(args) -> int:
    from workbench.run.progress import stage_status
    from workbench.run.runner import run_case

    case = load_case(args.case)
    if args.formats:
        case = with_formats(case, args.formats)
    with stage_status(None if not args.quiet else False) as on_stage:
        result = run_case(case, out=args.out, on_stage=on_stage, cache=not args.no_cache)
    outdir = case.output_dir(args.out).resolve()
    verdict = result.classification.verdict if result.classification else "none"
    line = f"{case.name}: verdict {verdict}"
    if result.solution is not None:
        line += f"; {result.solution.backend} solve, {result.solution.dofs} unknowns, " \
                f"{result.stages.get('solve', 0):.3g} s"
    if result.errors:
        line += f"; psi_l2_rel {result.errors['psi_l2_rel']:.3g}, " \
                f"sigma_l2_rel {result.errors['sigma_l2_rel']:.3g}"
    _say(args, line)
    disc, comp = result.extra.get("discrete"), result.extra.get("comparison")
    if disc:
        _say(args, f"grains: {disc['method']}, residual {disc['residual']:.2g}, discrete "
                   f"Airy mismatch {disc['psi_mismatch']:.2g}, mean stress "
                   f"[{', '.join(f'{v:.4g}' for v in disc['mean_stress'])}]")
    if comp and comp.get("sigma_l2_rel") is not None:
        _say(args, f"continuum against coarse-grained discrete stress: relative L2 "
                   f"{comp['sigma_l2_rel']:.3g}")
    if args.verbose:
        _say(args, "stages (s): " + ", ".join(f"{k} {v:.3g}" for k, v in result.stages.items()))
    if result.outputs:
        _say(args, f"wrote {', '.join(p.name for p in result.outputs)} in {outdir}")
    if not result.ok:
        _report_error(result.error, args.debug)
        return result.error.exit_code
    return 0


def with_formats(case, formats: str):
    """The case with ``--formats`` (comma-separated) in place of its [output] formats; the
    option tables of formats no longer written are dropped, the others kept."""
    import copy

    wanted = [f.strip() for f in formats.split(",") if f.strip()]
    raw = copy.deepcopy(case.raw)
    out = raw.setdefault("output", {})
    for name in list(out):
        if isinstance(out[name], dict) and name not in wanted:
            del out[name]
    out["formats"] = wanted
    return load_case(raw, file=case.file, base_dir=case.base_dir, registry=case.registry)


def _cmd_check(args) -> int:
    from workbench.run.validate import validate_case

    case = load_case(args.case)
    validate_case(case, out=None)
    _say(args, f"{args.case}: ok (case {case.name!r})")
    return 0


def _cmd_plugins(args) -> int:
    from workbench.plugin.registry import KIND_TITLES, default_registry

    registry = default_registry()
    entries = registry.all()
    for failure in registry.failures:
        print(f"warning: {failure}", file=sys.stderr)
    if args.json:
        print(json.dumps([{"kind": e.kind, "name": e.name, "distribution": e.distribution,
                           "parameters": e.component.parameter_summary(),
                           "description": e.component.description} for e in entries],
                         indent=2))
        return 0
    for e in entries:
        print(f"{KIND_TITLES[e.kind]:<17} {e.name:<14} ({e.distribution})  "
              f"{e.component.description}")
        for key, desc in e.component.parameter_summary().items():
            print(f"{'':<19}{key}: {desc}")
    return 0


def _cmd_report(args) -> int:
    from workbench.plugin.registry import default_registry

    reporter = default_registry().get("reporter", "html")
    missing = reporter.missing_requirements()
    if missing:
        print(f"error: stressgeo report needs {', '.join(m for m, _ in missing)} "
              f"({'; '.join(h for _, h in missing)})", file=sys.stderr)
        return 2
    index = reporter.index_folder(args.folder)
    _say(args, f"wrote {index}")
    return 0


EXAMPLES = {
    "run": "examples:\n  stressgeo run cases/demo.toml --out out/demo\n"
           "  stressgeo run cases/verdict-stripes.toml --formats json,png,html",
    "check": "example:\n  stressgeo check cases/aniso-mms.toml",
    "report": "example:\n  stressgeo report out",
    "plugins": "example:\n  stressgeo plugins --json > plugins.json",
}
BUILTIN = (*EXAMPLES, "--version")   # these never need the plugins' commands


def _common(p: argparse.ArgumentParser) -> None:
    """--debug, --quiet and --verbose, accepted before the command and after it alike (not
    set: absent, so that one given before the command is not reset by the command's)."""
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show the traceback of an error")
    g = p.add_mutually_exclusive_group()
    g.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
                   help="print nothing but errors")
    g.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                   help="also print each stage's seconds")


def _sub(sub, name: str, help: str, example: str | None = None) -> argparse.ArgumentParser:
    p = sub.add_parser(name, help=help, description=help,
                       epilog=EXAMPLES.get(name, example and f"example:\n  {example}"),
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    _common(p)
    return p


def plugin_commands() -> list:
    """The installed plugins' commands whose names do not shadow a built-in one."""
    from workbench.plugin.registry import default_registry

    reg = default_registry()
    return [reg.get("command", name) for name in reg.names("command") if name not in EXAMPLES]


def build_parser(commands: list | None = None) -> argparse.ArgumentParser:
    """The command line: the built-in commands, then ``commands`` (plugin Command classes;
    default: every installed one: `sweep` and `bench` are two)."""
    from workbench.version import __version__

    commands = plugin_commands() if commands is None else commands
    examples = [e.split("\n", 1)[1] for e in EXAMPLES.values()]
    examples += [f"  {c.example}" for c in commands if c.example]
    p = argparse.ArgumentParser(
        prog="stressgeo", description=__doc__,
        epilog="examples:\n" + "\n".join(examples),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"stressgeo {__version__}")
    _common(p)
    sub = p.add_subparsers(dest="command", required=True)
    r = _sub(sub, "run", "run a case file and write its report")
    r.add_argument("case", help="the case file (TOML)")
    r.add_argument("--out", help="output folder (default: [output] dir of the case)")
    r.add_argument("--no-cache", action="store_true",
                   help="recompute every stage: neither read nor write the stage cache")
    r.add_argument("--formats", metavar="LIST",
                   help="comma-separated output formats in place of the case's [output] "
                        "formats, e.g. json,png,html")
    r.set_defaults(func=_cmd_run)
    c = _sub(sub, "check", "validate a case file without running it")
    c.add_argument("case", help="the case file (TOML)")
    c.set_defaults(func=_cmd_check)
    rp = _sub(sub, "report", "HTML index page over a folder of runs (and a page for each run "
              "without one)")
    rp.add_argument("folder", help="a folder of run output folders (each with report.json)")
    rp.set_defaults(func=_cmd_report)
    pl = _sub(sub, "plugins", "list every installed component")
    pl.add_argument("--json", action="store_true", help="machine-readable listing")
    pl.set_defaults(func=_cmd_plugins)
    for cmd in commands:
        cp = _sub(sub, cmd.name, cmd.description, cmd.example)
        cmd.add_arguments(cp)
        cp.set_defaults(func=lambda a, c=cmd: c().run(a))
    return p


def _quiet_numpy(args) -> int:
    """args.func(args) with numpy's floating-point RuntimeWarnings kept off stderr: every
    result is checked finite where it is received (a NaN is an error naming its source),
    so the raw warning adds nothing but noise; --verbose counts them in one line. Other
    warnings are shown as usual."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        try:
            return args.func(args)
        finally:
            numeric = [w for w in caught if issubclass(w.category, RuntimeWarning)]
            for w in caught:
                if not issubclass(w.category, RuntimeWarning):
                    warnings.showwarning(w.message, w.category, w.filename, w.lineno)
            if numeric and getattr(args, "verbose", False):
                print(f"note: {len(numeric)} floating-point warning(s) from numpy (first: "
                      f"{str(numeric[0].message).splitlines()[0]}); results are checked "
                      "finite", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    # a built-in command does not load the plugins' commands (it loads only what it uses)
    builtin = bool(argv) and argv[0] in BUILTIN
    try:
        commands = [] if builtin else plugin_commands()
    except StressgeoError as exc:   # a plugin that breaks the registry: say so, in one line
        _report_error(exc, "--debug" in argv)
        return exc.exit_code
    if argv and not builtin and not argv[0].startswith("-") and \
            argv[0] not in {c.name for c in commands}:
        known = ", ".join([*EXAMPLES, *(c.name for c in commands)])
        print(f"error: unknown command {argv[0]!r} (commands: {known}); a plugin's command "
              "appears once its distribution is installed (after an update that adds one: "
              "pip install -e .)", file=sys.stderr)
        return 2
    args = build_parser(commands).parse_args(argv)
    for flag in ("debug", "quiet", "verbose"):
        setattr(args, flag, getattr(args, flag, False))
    if args.quiet and args.verbose:
        print("error: --quiet and --verbose exclude each other", file=sys.stderr)
        return 2
    try:
        return _quiet_numpy(args)
    except StressgeoError as exc:
        _report_error(exc, args.debug)
        return exc.exit_code
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:   # the reader left (`stressgeo plugins | head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # as Python's docs do
        return 1
    except Exception as exc:  # a bug: still one line, the traceback only with --debug
        _report_error(as_workbench_error(exc, args.command), args.debug)
        return EXIT_COMPUTATION


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
