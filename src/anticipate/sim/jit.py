"""The compile decorators for an extension's compiled code: a controller's step, a task's
functions (docs/extending).

``helper`` compiles a small pure function with the package's own flags (cached on disk,
inlined by LLVM into the kernel's lane loops, ``fastmath={"contract"}`` only), so a new
controller or task computes its bits the way the built-in ones do and its loops still
vectorise.  ``kernel`` and ``plain`` are the other two sets: the kernel's own functions
(``nogil``), and other compiled code.  Why these flags, and nothing else:
:mod:`anticipate.sim._jit`, which defines them; this module is their public name.
"""

from __future__ import annotations

from anticipate.sim._jit import HELPER, KERNEL, PLAIN, helper, kernel, plain

__all__ = ["HELPER", "KERNEL", "PLAIN", "helper", "kernel", "plain"]
