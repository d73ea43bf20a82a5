"""`stressgeo sweep SWEEP.toml`: validate every case, run them, print where the table is."""

from __future__ import annotations

import argparse
import sys

from workbench.plugin.components import Command
from workbench.plugin.hookspecs import hookimpl


class SweepCommand(Command):
    name = "sweep"
    description = "run a sweep file (a base case plus axes) and tabulate its cases"
    example = "stressgeo sweep cases/sweeps/stripes.sweep.toml --workers 2"

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        add_arguments(parser)

    def run(self, args: argparse.Namespace) -> int:
        return run_command(args)


@hookimpl
def stressgeo_commands():
    return [SweepCommand]


def add_arguments(s: argparse.ArgumentParser) -> None:
    s.add_argument("sweep", help="the sweep file (TOML)")
    s.add_argument("--out", help="sweep folder (default: [sweep] out, or out/<name>)")
    s.add_argument("--scheduler", help="address of a Dask scheduler, e.g. tcp://host:8786 "
                                       "(default: [sweep] scheduler, else a local pool)")
    s.add_argument("--workers", type=int, help="local pool size (default: one per core; "
                                               "1 runs serially)")
    s.add_argument("--force", action="store_true", help="re-run cases whose results exist")
    s.add_argument("--check", action="store_true", help="validate every case, run none")
    s.set_defaults(func=run_command)


def run_command(args: argparse.Namespace) -> int:
    from workbench.study.sweep import load_sweep

    sweep = load_sweep(args.sweep, out=args.out, workers=args.workers)
    if args.check:
        if not args.quiet:
            print(f"{args.sweep}: ok ({len(sweep.cases)} cases, {sweep.mode} of "
                  f"{', '.join(sweep.axes)})")
        return 0
    try:
        from workbench.study.api import run_sweep

        df = run_sweep(sweep, scheduler=args.scheduler, workers=args.workers, force=args.force,
                       progress=False if args.quiet else None)
    except ImportError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    bad = df[df["status"] != "ok"]
    if not args.quiet:
        print(f"{sweep.name}: {len(df)} cases, {len(df) - len(bad)} ok, "
              f"{int(df['reused'].sum())} reused; table, plots and index.html in "
              f"{sweep.out_dir}")
    for row in bad.itertuples():
        print(f"  {row.case}: {row.status}: {row.error}", file=sys.stderr)
    return 1 if len(bad) else 0
