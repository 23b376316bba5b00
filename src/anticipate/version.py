"""The installed distribution's version, for ``anticipate --version`` and
``anticipate.__version__``: a leaf, so the command line reads it without importing the
package's public API above it."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

try:  # the distribution's name (pyproject.toml); the import name stays ``anticipate``
    __version__ = version("anticipate-khepera")
except PackageNotFoundError:  # run from a source tree that was never installed
    __version__ = "0.1.0"  # pyproject.toml's version
