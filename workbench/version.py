"""The distribution's version (pyproject.toml), stated once."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("stressgeo")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"
