"""report.json's writer: the same JSON as the standard library's, lists on one line, and
non-finite numbers as null (JSON has no NaN)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from stressgeo_plugins.reporters.json_report import _clean, dumps


def test_dumps_equals_the_standard_library_and_keeps_lists_on_one_line():
    obj = {"a": 1, "b": {"c": [1.5, None, True, "x"], "d": {}, "e": []},
           "maps": {"x": np.linspace(0, 1, 50).tolist(), "inside": [True, False] * 20},
           "warnings": [{"stage": "solve", "text": "w"}, [1, 2]], "s": "é\n"}
    text = dumps(obj)
    assert json.loads(text) == obj
    lines = text.splitlines()
    assert lines[0] == "{" and lines[-1] == "}"
    assert '  "a": 1,' in lines
    assert any(line.strip().startswith('"x": [0.0, ') and line.endswith("],")
               for line in lines)                 # fifty numbers, one line
    assert '      "stage": "solve",' in lines     # objects inside lists are indented


def test_non_finite_numbers_become_null_and_numpy_values_plain():
    cleaned = _clean({"v": [1.0, math.nan, math.inf], "n": np.float64(2.5),
                      "a": np.array([[1.0, np.nan], [3.0, 4.0]]), "flags": [True, None]})
    assert json.loads(dumps(cleaned)) == {"v": [1.0, None, None], "n": 2.5,
                                          "a": [[1.0, None], [3.0, 4.0]],
                                          "flags": [True, None]}
    with pytest.raises(ValueError):
        dumps({"v": [math.nan]})                   # never written as the invalid NaN
