"""Constants and elementary functions for an extension's compiled code, in the lane
buffer's float type (docs/extending).

``like(x, c)`` is the constant ``c`` in the floating-point type of ``x``, folded at compile
time: write every literal of a controller's step or a task's function this way, so that a
float32 kernel never widens to float64 (numba types a bare ``0.5`` as float64).  ``exp``,
``sigmoid``, ``horner``, ``sin_small``, ``cos_small`` use only arithmetic and selects, so a
loop over robots that calls them stays SIMD code; ``fma`` is a fused multiply-add;
``sigmoid_reference`` is numpy's sigmoid with the float64 kernel's clamp, for a controller's
plain-numpy reference step.  Their accuracy, and why there is no libm call:
:mod:`anticipate.sim._math`, which defines them; this module is their public name.
"""

from __future__ import annotations

from anticipate.sim._math import (
    PRECISIONS,
    cos_small,
    exp,
    exp_bounded,
    fma,
    horner,
    like,
    sigmoid,
    sigmoid_reference,
    sin_small,
    sinc_small,
    single,
)

__all__ = ["PRECISIONS", "cos_small", "exp", "exp_bounded", "fma", "horner", "like", "sigmoid",
           "sigmoid_reference", "sin_small", "sinc_small", "single"]
