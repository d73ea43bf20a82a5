"""`stressgeo bench` as a plugin command: the core's command line lists it like any other."""

from __future__ import annotations

import argparse

from workbench import Command, hookimpl


class BenchCommand(Command):
    name = "bench"
    description = ("benchmark every backend and the peers on the manufactured problems "
                   "(tables, CSV, JSON, charts)")
    example = "stressgeo bench --quick --out out/bench"

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        from .cli import add_arguments

        add_arguments(parser)

    def run(self, args: argparse.Namespace) -> int:
        from .cli import run

        return run(args)


@hookimpl
def stressgeo_commands():
    return [BenchCommand]
