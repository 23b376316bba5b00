"""PEP 562 lazy attributes: a package's public names, imported on first use.

``anticipate`` and ``anticipate.studies`` re-export names from modules that import numba;
importing the package must not (a `--help` stays fast, a local study worker sets its thread
count before numba loads).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any


def lazy_getattr(namespace: dict[str, Any], table: dict[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` that imports ``table[name]``'s module on first use and keeps
    the name in ``namespace`` (the module's globals) afterwards."""

    def __getattr__(name: str) -> Any:
        module = table.get(name)
        if module is None:
            raise AttributeError(f"module {namespace['__name__']!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value
        return value

    return __getattr__
