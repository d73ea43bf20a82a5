"""report.json's writer: the standard library's JSON, and non-finite numbers as null (JSON
has no NaN)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from stressgeo_plugins.reporters.json_report import _clean, dumps


def test_dumps_is_the_standard_library_indented():
    obj = {"a": 1, "b": {"c": [1.5, None, True, "x"], "d": {}, "e": []}, "s": "é\n"}
    text = dumps(obj)
    assert json.loads(text) == obj
    assert text == json.dumps(obj, indent=1, ensure_ascii=False)


def test_non_finite_numbers_become_null_and_numpy_values_plain():
    cleaned = _clean({"v": [1.0, math.nan, math.inf], "n": np.float64(2.5),
                      "a": np.array([[1.0, np.nan], [3.0, 4.0]]), "flags": [True, None]})
    assert json.loads(dumps(cleaned)) == {"v": [1.0, None, None], "n": 2.5,
                                          "a": [[1.0, None], [3.0, 4.0]],
                                          "flags": [True, None]}
    with pytest.raises(ValueError):
        dumps({"v": [math.nan]})                   # never written as the invalid NaN
