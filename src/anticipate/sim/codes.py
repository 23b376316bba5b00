"""The codes stored in every table: wall colours and epoch outcomes (one source, no imports).

==========  =====  ======================================================================
code        value  meaning
==========  =====  ======================================================================
``DARK``    0      dark walls: the IR sensors see them at ``sensors.dark_factor`` of the range
``WHITE``   1      white walls: the sampled (or fitted) range
``TIMEOUT`` 0      the epoch ran its ``world.epoch_steps`` steps without an event
``TARGET``  1      the robot centre entered the target (paper §2.1); fitness T - t
``CRASH``   2      the robot disc touched a wall; the epoch ends with fitness 0
==========  =====  ======================================================================

``COLOURS[code]`` and ``OUTCOMES[code]`` are the names written to CSV files.

Inside the kernel (and in the Gymnasium env's ``info["outcome"]``) a step's *event* has its
own codes, ``EVENTS[code]``: ``EV_NONE`` (0, "running"), ``EV_TARGET`` (1), ``EV_CRASH`` (2),
``EV_TIMEOUT`` (3); the kernel stores them as outcomes (``EV_TIMEOUT`` -> ``TIMEOUT``).
"""

from __future__ import annotations

DARK = 0
WHITE = 1
COLOURS = ("dark", "white")

TIMEOUT = 0
TARGET = 1
CRASH = 2
OUTCOMES = ("timeout", "target", "crash")

EV_NONE = 0
EV_TARGET = 1
EV_CRASH = 2
EV_TIMEOUT = 3
EVENTS = ("running", "target", "crash", "timeout")

__all__ = ["COLOURS", "CRASH", "DARK", "EVENTS", "EV_CRASH", "EV_NONE", "EV_TARGET", "EV_TIMEOUT",
           "OUTCOMES", "TARGET", "TIMEOUT", "WHITE"]
