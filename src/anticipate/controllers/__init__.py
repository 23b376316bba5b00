"""The controller architectures of the paper, by name.

To add one: write a module with a :class:`~anticipate.controllers.base.Controller` (see
``base.py`` for the step signature) and register it here.  The kernel compiles itself for it.
"""

from __future__ import annotations

from anticipate.controllers import aaa, autoteaching, reactive
from anticipate.controllers.base import Block, Controller

REGISTRY: dict[str, Controller] = {
    c.name: c for c in (reactive.CONTROLLER, autoteaching.CONTROLLER, aaa.CONTROLLER)
}
ARCHITECTURES = tuple(REGISTRY)


def get(name: str) -> Controller:
    """The controller called ``name``; a ValueError naming the choices otherwise."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown architecture {name!r}; allowed: {', '.join(ARCHITECTURES)}") from None


__all__ = ["ARCHITECTURES", "Block", "Controller", "REGISTRY", "get"]
