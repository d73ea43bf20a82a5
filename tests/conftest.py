"""Shared helpers for the tests: build case dicts and run them without writing files."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"


def read_case(name: str) -> dict:
    with open(CASES / name, "rb") as fh:
        return tomllib.load(fh)


@pytest.fixture
def mms_case() -> dict:
    return copy.deepcopy(read_case("aniso-mms.toml"))
