"""Messages of the bad-input paths of packings, packing loads, probes on packings and sweeps."""

import pytest

from tests.conftest import read_case
from workbench import load_case, run_case
from workbench.errors import CaseError, LoadingError

SYNTH = {"source": "synthetic", "size": [30.0, 30.0], "seed": 1}


def base(**sections):
    case = {"packing": dict(SYNTH), "fabric": {"estimator": "loop", "M": 125.0},
            "domain": {"shape": "packing"}}
    case.update(sections)
    return case


@pytest.mark.parametrize("case, fragment", [
    ({"domain": {"shape": "rectangle", "bounds": [0.0, 0.0, 1.0, 1.0]},
      "fabric": {"estimator": "expression", "Fxx": 1.0, "Fyy": 1.0},
      "loading": {"kind": "packing"}},
     '[loading] kind = "packing" needs a [packing] section'),
    (base(loading={"kind": "uniform", "stress": {"xx": 1.0, "yy": 0.0, "xy": 0.0},
                   "balance_tol": 0.1}),
     'balance_tol applies only to kind = "packing"'),
    (base(loading={"kind": "packing", "balance_tol": 2.0}),
     "[loading] balance_tol: Input should be less than or equal to 1"),
])
def test_schema_messages(case, fragment):
    with pytest.raises(CaseError) as info:
        load_case(case)
    assert fragment in str(info.value)


def test_domain_too_small_to_shrink():
    res = run_case(load_case(base(domain={"shape": "packing", "shrink": 10.0})), write=False)
    assert isinstance(res.error, CaseError)
    assert "[domain] shrink" in str(res.error) and "too small to shrink" in str(res.error)


def test_probe_that_does_not_fit_the_packing_layer():
    case = base(probe={"width": 100.0}, solver={"backend": "fd", "h": 1.0})
    res = run_case(load_case(case), write=False)
    assert isinstance(res.error, CaseError)
    assert "does not fit on the top side" in str(res.error)


def test_comparison_needs_a_grain_scale_fabric():
    case = read_case("discrete-windows-synthetic.toml")
    case["packing"]["size"] = [30.0, 30.0]
    case["fabric"] = {"estimator": "expression", "Fxx": 1.0, "Fyy": 1.0}
    case["domain"] = {"shape": "rectangle", "bounds": [5.0, 5.0, 25.0, 25.0]}
    case["discrete"].pop("M_sweep")
    res = run_case(load_case(case), write=False)
    assert "compare needs a grain-scale fabric estimator" in str(res.error)
    assert res.extra["discrete"]["residual"] < 1e-10  # the grain forces were still solved


def test_discrete_with_packing_loads_needs_the_packings_forces():
    case = base(loading={"kind": "packing"}, solver={"backend": "fd", "h": 1.0},
                discrete={"compare": False})
    res = run_case(load_case(case), write=False)
    assert isinstance(res.error, LoadingError)
    assert "needs a packing with contact forces" in str(res.error)
