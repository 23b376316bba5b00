"""The simulated world, as pure functions over arrays (paper §2.1, §4.1; docs/assumptions.md).

==============  ================================================================================
``world``       arena, differential-drive kinematics, crash and target tests, start draws
``sensing``     8 IR sensors x 4 walls, dark walls, noise, the 4 pair means
``sensors``     the IR response: a fitted curve (default) or EvoRobot's sampled table
``rng``         counter-based random numbers the kernel draws from (key, epoch, step, stream)
``streams``     every seed-stream tag of the project, in one table
``schedule``    wall-colour schedules as short strings (``alternate:10``, ``white:100,dark:900``)
``codes``       colour and outcome codes
``lanes``       the kernel's lane buffer: its rows and how to address them
``traces``      the kernel's trace rows
``math``        ``like`` (a constant in the buffer's float type), exp and sigmoid the SIMD
                loops can vectorise: the public names of ``_math``, for extensions
``jit``         the compile decorators (``helper``): the public names of ``_jit``
``_math``       their definitions, and their accuracy
``_jit``        the compile flags, one source
==============  ================================================================================

Nothing here imports the rest of the package.  Importing this package imports none of its
modules (numba loads only with a module that compiles something).
"""
