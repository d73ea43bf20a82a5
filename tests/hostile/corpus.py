"""The hostile corpus: inputs a new user (or a case received from elsewhere) may hand to
stressgeo, each with the outcome it must have: the exit status and a fragment of the one
error line (or of the output for accepted inputs).

Families: case-file keys and types, numbers, formulas, geometry, gmsh scripts, mesh files,
packing files and synthetic packings, output folders, environment budgets, sweep files,
misbehaving plugins, the command line and `stressgeo report`. Every entry is plain data
(files to write, the command, the outcome); a plugin's misbehaviour is a named patch that
the test applies (tests/hostile/test_corpus.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Entry:
    name: str
    files: dict[str, str | bytes | None]   # None: a folder
    argv: list[str]
    code: int
    fragment: str
    env: dict[str, str] = field(default_factory=dict)
    patch: str | None = None           # a misbehaving plugin (test_corpus.PATCHES)
    keeps: tuple[str, ...] = ()        # files that must still exist afterwards
    needs: tuple[str, ...] = ()        # optional packages
    one_line: bool = True              # argparse's usage errors take two lines


RECT = 'shape = "rectangle"\nbounds = [0.0, 0.0, 1.0, 1.0]'
UNIFORM = '[loading]\nkind = "uniform"\nstress = { xx = 1.0, yy = 2.0, xy = 0.0 }'


def case(domain: str = RECT, fabric: str = 'Fxx = "1.0"\nFyy = "1.0"',
         loading: str = UNIFORM, solver: str = 'backend = "fd"\nh = 0.25', extra: str = "",
         estimator: str = "expression") -> str:
    return (f'[case]\nname = "hostile"\n[domain]\n{domain}\n[fabric]\n'
            f'estimator = "{estimator}"\n{fabric}\n{loading}\n[solver]\n{solver}\n'
            f'[output]\ndir = "out"\nformats = ["json"]\n{extra}')


def check(name, text, code, fragment, **kw) -> Entry:
    files = {"case.toml": text, **kw.pop("files", {})}
    return Entry(name, files, ["check", "case.toml"], code, fragment, **kw)


def entries() -> list[Entry]:
    from .corpus_cases import formula_entries, geometry_entries, key_entries, typed_entries
    from .corpus_files import (
        cli_entries,
        env_entries,
        geo_entries,
        output_entries,
        packing_entries,
        plugin_entries,
        sweep_entries,
    )

    return (key_entries() + typed_entries() + formula_entries() + geometry_entries()
            + geo_entries() + packing_entries() + output_entries() + env_entries()
            + sweep_entries() + cli_entries() + plugin_entries())
