"""The hostile corpus (tests/hostile/corpus.py), each input run through `stressgeo` itself, in
this process: the exit status it must have, one error line holding the expected fragment, no
traceback, no raw numpy warning, nothing run by a domain script (no PWNED file), the user's
files kept, and a complete report.json for a failed plugin. Each input is stopped at 120 s
(a guard against a hang; the inputs' own budgets are far smaller)."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import os
import signal
import sys
from importlib.util import find_spec
from pathlib import Path

import numpy as np
import pytest

from workbench.cli.main import main

from .corpus import entries

ENTRIES = entries()
GUARD_SECONDS = 120


class _Hung(BaseException):
    pass


def _write(root: Path, files: dict) -> None:
    for name, content in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if content is None:
            path.mkdir(exist_ok=True)
        else:
            path.write_bytes(content if isinstance(content, bytes) else content.encode())


# -- misbehaving plugins --------------------------------------------------------------------

def _solution_patch(monkeypatch, change) -> None:
    from stressgeo_plugins.backends import fd

    solve = fd.FiniteDifferenceBackend.solve

    def patched(self, problem, params):
        return change(solve(self, problem, params))
    monkeypatch.setattr(fd.FiniteDifferenceBackend, "solve", patched)


def _quadrature(change):
    def apply(sol):
        q = type(sol).quadrature(sol)
        sol.quadrature = lambda: change(q)
        return sol
    return apply


def _fabric_patch(monkeypatch, change) -> None:
    from stressgeo_plugins.fabric import expression

    estimate = expression.ExpressionEstimator.estimate

    def patched(self, params, context):
        fabric = estimate(self, params, context)
        base = type(fabric)

        class Broken(base):
            def evaluate(self, points):
                return change(base.evaluate(self, points))
        fabric.__class__ = Broken
        return fabric
    monkeypatch.setattr(expression.ExpressionEstimator, "estimate", patched)


def _exit(code):
    def stop(*args, **kwargs):
        sys.exit(code)
    return stop


def _set(obj, **kw):
    for k, v in kw.items():
        setattr(obj, k, v)
    return obj


def _asymmetric(s):
    F = s.F.copy()
    F[:, 0, 1] += 0.5
    return dataclasses.replace(s, F=F)


def _coincident(load):
    def patched(self, params, context):
        p = load(self, params, context)
        c = p.centers.copy()
        c[7] = c[3]
        return dataclasses.replace(p, centers=c)
    return patched


def apply_patch(name: str, monkeypatch) -> None:
    from stressgeo_plugins.fabric import expression
    from stressgeo_plugins.reporters import json_report
    from stressgeo_plugins.sources import synthetic

    nan_col = lambda a, k=None: np.where(np.arange(a.size).reshape(a.shape) == 0, np.nan, a)  # noqa: E731
    backend = {
        "backend-nan-residual": lambda s: _set(s, residual=float("nan")),
        "backend-inf-residual": lambda s: _set(s, residual=float("inf")),
        "backend-negative-residual": lambda s: _set(s, residual=-1.0),
        "backend-zero-dofs": lambda s: _set(s, dofs=0),
        "backend-not-a-solution": lambda s: {"psi": 0},
        "backend-nan-stress": _quadrature(lambda q: dataclasses.replace(
            q, stress=nan_col(q.stress))),
        "backend-nan-psi": _quadrature(lambda q: dataclasses.replace(q, psi=nan_col(q.psi))),
        "backend-stress-shape": _quadrature(lambda q: dataclasses.replace(
            q, stress=q.stress[:, :2])),
    }
    if name in backend:
        _solution_patch(monkeypatch, backend[name])
        return
    from stressgeo_plugins.backends import fd
    if name in ("backend-exit-0", "backend-exit-3"):
        monkeypatch.setattr(fd.FiniteDifferenceBackend, "solve", _exit(int(name[-1])))
    elif name == "backend-raises":
        monkeypatch.setattr(fd.FiniteDifferenceBackend, "solve", lambda *a: 1 / 0)
    elif name == "estimator-asymmetric":
        _fabric_patch(monkeypatch, _asymmetric)
    elif name == "estimator-shape":
        _fabric_patch(monkeypatch, lambda s: dataclasses.replace(s, F=s.F[:, 0]))
    elif name == "estimator-nan-lap":
        _fabric_patch(monkeypatch, lambda s: dataclasses.replace(s, lap=s.lap * np.nan))
    elif name == "estimator-exit":
        monkeypatch.setattr(expression.ExpressionEstimator, "estimate", _exit(0))
    elif name == "estimator-not-a-field":
        monkeypatch.setattr(expression.ExpressionEstimator, "estimate", lambda *a: "F")
    elif name == "reporter-exit":
        monkeypatch.setattr(json_report.JSONReporter, "write", _exit(1))
    elif name == "reporter-partial":
        from stressgeo_plugins.reporters import vtu_report

        def partial(self, result, outdir, params):
            (Path(outdir) / "solution.vtu").write_text("<VTKFile")   # half a file
            raise OSError("disk full")
        monkeypatch.setattr(vtu_report.VTUReporter, "write", partial)
    elif name == "interrupt":
        def interrupt(*args):
            raise KeyboardInterrupt
        monkeypatch.setattr(fd.FiniteDifferenceBackend, "solve", interrupt)
    elif name == "source-exit":
        monkeypatch.setattr(synthetic.SyntheticSource, "load", _exit(2))
    elif name == "source-coincident":
        monkeypatch.setattr(synthetic.SyntheticSource, "load",
                            _coincident(synthetic.SyntheticSource.load))
    elif name == "source-not-a-packing":
        monkeypatch.setattr(synthetic.SyntheticSource, "load", lambda *a: [])
    else:  # pragma: no cover - a corpus entry without its patch
        raise KeyError(name)


# -- the corpus ------------------------------------------------------------------------------

def run_entry(entry, tmp_path: Path, monkeypatch) -> tuple[int, str, str]:
    _write(tmp_path, entry.files)
    monkeypatch.chdir(tmp_path)
    for k, v in entry.env.items():
        monkeypatch.setenv(k, v)
    if entry.patch:
        apply_patch(entry.patch, monkeypatch)
    out, err = io.StringIO(), io.StringIO()

    def hung(signum, frame):
        raise _Hung
    previous = signal.signal(signal.SIGALRM, hung)
    signal.alarm(GUARD_SECONDS)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(entry.argv)
            except SystemExit as exc:   # argparse's usage errors
                code = exc.code if isinstance(exc.code, int) else 1
    except _Hung:
        pytest.fail(f"{entry.name}: still running after {GUARD_SECONDS} s")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    return code, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("entry", ENTRIES, ids=[e.name for e in ENTRIES])
def test_hostile_input(entry, tmp_path, monkeypatch):
    missing = [m for m in entry.needs if find_spec(m) is None]
    if missing:
        pytest.skip(f"needs {', '.join(missing)}, not installed")
    code, out, err = run_entry(entry, tmp_path, monkeypatch)
    assert "Traceback" not in err and "RuntimeWarning" not in err, err
    assert not (tmp_path / "PWNED").exists(), "a domain script or formula ran a command"
    for name in entry.keeps:
        assert (tmp_path / name).exists(), f"{name} was deleted"
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".")], "staging left behind"
    assert code == entry.code, (code, err, out)
    if entry.code == 0:
        assert entry.fragment in out, out
        return
    lines = err.strip().splitlines()
    if entry.one_line:
        assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert entry.fragment in lines[-1], lines[-1]
    if entry.patch and entry.code == 1:   # a failed plugin leaves a complete report
        rep = json.loads((tmp_path / "out" / "report.json").read_text())
        assert rep["status"] == "failed" and rep["exit_code"] == code
        assert entry.fragment in rep["error"] and rep["stage"]
        assert sorted(os.listdir(tmp_path / "out")) == sorted(rep["files"])


def test_the_corpus_is_large_and_names_are_unique():
    names = [e.name for e in ENTRIES]
    assert len(names) == len(set(names)), [n for n in names if names.count(n) > 1]
    assert len(ENTRIES) >= 300
