"""Every bad case input gets one message naming the file, the key and what was expected."""

import pytest

from workbench import load_case
from workbench.errors import CaseError, LoadingError
from workbench.run.validate import validate_case

GOOD = """
[case]
name = "t"
[domain]
shape = "rectangle"
bounds = [0.0, 0.0, 2.0, 1.0]
[fabric]
estimator = "expression"
Fxx = "1 + 0.3*x"
Fyy = 0.6
[loading]
kind = "exact"
psi = "exp(0.5*x)*cos(y)"
[solver]
backend = "fd"
h = 0.1
"""


EXACT_LOADING = 'kind = "exact"\npsi = "exp(0.5*x)*cos(y)"'


def write(tmp_path, text, name="case.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def error_of(tmp_path, text) -> str:
    p = write(tmp_path, text)
    with pytest.raises(CaseError) as info:
        load_case(p)
    msg = str(info.value)
    assert str(p) in msg, msg
    return msg


def test_good_case_loads(tmp_path):
    case = load_case(write(tmp_path, GOOD))
    assert case.params["solver"].h == 0.1
    assert case.params["fabric"].Fxy == 0.0


@pytest.mark.parametrize("edit, fragments", [
    (("[case]", "[case]\ncolour = 'red'"), ["[case] colour", "unknown key",
                                            "expected one of name, description"]),
    (("[case]", "[cases]\nx = 1\n[case]"), ["[cases]", "unknown key", "domain"]),
    (("bounds = [0.0, 0.0, 2.0, 1.0]", "bounds = [0.0, 0.0, 2.0, 1.0]\nradius = 1.0"),
     ["[domain]", "radius", "do not apply"]),
    (("bounds = [0.0, 0.0, 2.0, 1.0]", "bounds = [2.0, 0.0, 0.0, 1.0]"),
     ["[domain]", "xmax > xmin"]),
    (("bounds = [0.0, 0.0, 2.0, 1.0]", "bounds = [0.0, 0.0, 2.0]"),
     ["[domain] bounds", "at least 4"]),
    (("bounds = [0.0, 0.0, 2.0, 1.0]", "bounds = 'big'"), ["[domain] bounds", "list"]),
    (('shape = "rectangle"', 'shape = "hexagon"'), ["[domain] shape", "'rectangle'"]),
    (('Fyy = 0.6', 'Fyy = 0.6\nFzz = 1'), ["[fabric] Fzz", "unknown key",
                                           "Fxx, Fxy, Fyy", "'expression'"]),
    (('Fyy = 0.6', 'Fyy = true'), ["[fabric] Fyy",
                                    "expected an expression string or a number (got bool True)"]),
    (('estimator = "expression"', 'estimator = "magic"'),
     ["[fabric] estimator", "unknown fabric estimator 'magic'", "available:", "expression"]),
    (('backend = "fd"', 'backend = "abaqus"'),
     ["[solver] backend", "unknown backend 'abaqus'", "available:", "fd"]),
    (('h = 0.1', 'h = "0.1"'), ["[solver] h", "valid number", "got str '0.1'"]),
    (('h = 0.1', 'h = -0.1'), ["[solver] h", "greater than 0"]),
    (('h = 0.1', 'hh = 0.1'), ["[solver] h", "missing required key"]),
    (('psi = "exp(0.5*x)*cos(y)"', 'psi = "__import__(\'os\').system(\'ls\')"'),
     ["[loading] psi", "not allowed"]),
    (('psi = "exp(0.5*x)*cos(y)"', 'psi = "x.__class__"'),
     ["[loading] psi", "attribute access"]),
    (('psi = "exp(0.5*x)*cos(y)"', ''), ["[loading]", "needs key psi"]),
    (('kind = "exact"', 'kind = "magnetic"'), ["[loading] kind", "'exact'"]),
    (('kind = "exact"', 'kind = "exact"\nstress = { xx = 1.0, yy = 0.0, xy = 0.0 }'),
     ["[loading]", "stress applies only"]),
    (('[solver]', '[output]\nformats = ["json", "pdf"]\n[solver]'),
     ["[output] formats", "unknown output format 'pdf'", "available:", "json", "vtu"]),
    ((EXACT_LOADING, 'kind = "traction"\n[loading.north]\nty = 1.0'),
     ["[loading] north", "unknown boundary part", "bottom, right, top, left"]),
    ((EXACT_LOADING, 'kind = "traction"\n[loading.top]\ntz = 1.0'), ["[loading.top] tz", "tx, ty"]),
    (('[loading]\n' + EXACT_LOADING, ''), ["needs a [loading] section"]),
    (('shape = "rectangle"\nbounds = [0.0, 0.0, 2.0, 1.0]',
      'shape = "disk"\ncenter = [0.0, 0.0]\nradius = 1.0'),
     ["[solver] backend", "supports rectangle"]),
])
def test_bad_input_messages(tmp_path, edit, fragments):
    old, new = edit
    assert old in GOOD
    msg = error_of(tmp_path, GOOD.replace(old, new, 1))
    for f in fragments:
        assert f in msg, f"{f!r} not in {msg!r}"


def test_toml_syntax_error_names_line(tmp_path):
    msg = error_of(tmp_path, GOOD.replace("h = 0.1", "h = = 0.1"))
    assert "not valid TOML" in msg and "line 16" in msg


def test_missing_file(tmp_path):
    with pytest.raises(CaseError, match="no such case file"):
        load_case(tmp_path / "nope.toml")


def test_unbalanced_traction_rejected_by_check(tmp_path):
    text = GOOD.replace('kind = "exact"\npsi = "exp(0.5*x)*cos(y)"',
                        'kind = "traction"\n[loading.top]\nty = "-1"')
    case = load_case(write(tmp_path, text))
    with pytest.raises(LoadingError, match=r"net force \(Fx, Fy\) = \(0, -2\)"):
        validate_case(case)


def test_dict_cases_validate_too():
    with pytest.raises(CaseError, match=r"<case>: \[domain\]: missing required key"):
        load_case({"fabric": {"estimator": "expression", "Fxx": 1, "Fyy": 1}})


def test_missing_optional_package_is_named_with_its_install_hint(tmp_path, monkeypatch):
    from stressgeo_plugins.backends.mfem_backend import MFEMBackend
    from stressgeo_plugins.reporters.png_report import PNGReporter

    monkeypatch.setattr(PNGReporter, "requires", {"no_such_package_xyz": "pip install 'x[y]'"})
    msg = error_of(tmp_path, GOOD.replace("[solver]", '[output]\nformats = ["png"]\n[solver]'))
    assert "[output] formats" in msg and "reporter 'png' needs the Python package(s) " \
        "no_such_package_xyz, which are not installed (pip install 'x[y]')" in msg
    monkeypatch.setattr(MFEMBackend, "requires", {"no_such_package_xyz": "pip install 'x[y]'"})
    msg = error_of(tmp_path, GOOD.replace('backend = "fd"', 'backend = "mfem"'))
    assert "[solver] backend" in msg and "backend 'mfem' needs" in msg
