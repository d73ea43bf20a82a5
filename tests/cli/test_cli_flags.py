"""--quiet, --verbose and --debug are accepted before the command and after it alike."""

from __future__ import annotations

import pytest

from tests.conftest import CASES
from workbench.cli import main as cli

CASE = str(CASES / "uniform-compression.toml")


@pytest.mark.parametrize("argv", [["-v", "check", CASE], ["check", CASE, "-v"],
                                  ["--debug", "check", CASE], ["check", "--debug", CASE]])
def test_flags_before_or_after_the_command(argv, capsys):
    assert cli.main(argv) == 0
    assert "ok (case" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [["-q", "check", CASE], ["check", "-q", CASE]])
def test_quiet_prints_nothing(argv, capsys):
    assert cli.main(argv) == 0
    assert capsys.readouterr().out == ""


def test_quiet_and_verbose_exclude_each_other(capsys):
    assert cli.main(["-q", "check", CASE, "-v"]) == 2
    assert "exclude each other" in capsys.readouterr().err


@pytest.mark.requires("jinja2")
def test_report_quiet_prints_nothing(tmp_path, capsys):
    assert cli.main(["run", CASE, "--out", str(tmp_path / "run"), "--no-cache", "-q"]) == 0
    assert cli.main(["report", "-q", str(tmp_path)]) == 0
    assert capsys.readouterr().out == ""
    assert (tmp_path / "index.html").exists()
