"""The compile flags of every numba function in the package: one source.

Three kinds of compiled function, three sets of flags; ``tests/test_jit.py`` fails when a
decorator elsewhere spells its own options.

``HELPER`` -- the small pure functions the kernel is built from (world, sensing, rng,
``_math``, the controllers' steps).  Each is compiled once per signature, cached on disk,
and marked ``alwaysinline`` for LLVM (``forceinline``): LLVM inlines it into the lane loops,
which then vectorise.  Not numba's ``inline="always"``: that copies and re-types the numba IR
of a body at every call site, transitively, which cost 1-3 minutes of compiling per kernel
variant (measured with numba's own compile profiler; numba #8989, #9204) for no run-time gain.

``KERNEL`` -- the lifetime kernel's own functions (and the Gymnasium env's scalar twins of
them); ``nogil``: the kernel's units run on Python threads.

``PLAIN`` -- other compiled code (the sampled-table sensor, fits, references).

Every set spells out ``fastmath={"contract"}`` and ``error_model="numpy"``.  ``contract``
only: a*b + c may become one FMA (10-20 % faster, measured in pairs); no reassociation, so a
lane computes the same bits in SIMD and in scalar code (the batch-size and thread-count
determinism tests hold).  Spelled out, never inherited: numba lets a callee that sets no
``fastmath`` inherit its first caller's, and keys compiled versions by signature alone, so a
helper's rounding would depend on who called it first in a process (or in the on-disk cache).
"""

from __future__ import annotations

import numba as nb

_COMMON = dict(cache=True, error_model="numpy", fastmath={"contract"})
#: flags of a helper: compiled once, cached, inlined by LLVM (see the module docstring)
HELPER = dict(_COMMON, forceinline=True)
#: jit options of an ``@overload`` implementation (``like``, ``single``): inlined by LLVM
OVERLOAD = dict(forceinline=True, fastmath={"contract"}, error_model="numpy")
#: flags of the kernel's functions (and of code that must compute the kernel's bits)
KERNEL = dict(_COMMON, nogil=True)
#: flags of other compiled code (the sampled-table sensor, fits, references)
PLAIN = dict(_COMMON)

#: decorators for the three kinds
helper = nb.njit(**HELPER)
kernel = nb.njit(**KERNEL)
plain = nb.njit(**PLAIN)
