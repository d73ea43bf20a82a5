"""Two runs of a grains-versus-continuum case with the stage cache off give the same report
numbers to the last digit (the packing, its forces, the solves and the bootstrap are all
seeded), timings and run bookkeeping aside."""

from __future__ import annotations

import json

from tests.conftest import read_case
from workbench import load_case, run_case

#: report keys that record the run rather than its result
VOLATILE = {"seconds", "stages"}


def _numbers(node, path=""):
    """Every leaf of a report as (path, value), volatile keys dropped."""
    if isinstance(node, dict):
        for k, v in node.items():
            if k not in VOLATILE:
                yield from _numbers(v, f"{path}.{k}")
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _numbers(v, f"{path}.{i}")
    else:
        yield path, node


def test_two_cache_off_runs_give_identical_numbers():
    case = read_case("discrete-dense.toml")
    case["packing"].update(size=[16.0, 16.0], seed=2)
    case["fabric"]["M"] = 120.0
    case.pop("output")
    reports = []
    for _ in range(2):
        res = run_case(load_case(case), write=False, cache=False)
        assert res.ok, res.error
        reports.append(json.loads(json.dumps(res.report(), default=str)))
    a, b = (dict(_numbers(r)) for r in reports)
    assert a.keys() == b.keys()
    differ = {k: (a[k], b[k]) for k in a if a[k] != b[k]}
    assert not differ, differ
    comp = reports[0]["comparison"]
    # the intervals are part of what must reproduce, and they are there
    assert comp["baselines"]["isotropic"]["skill"]["ci95"]["sigma_l2_rel"] is not None
    assert len(a) > 200
