"""The tasks, by name: what an epoch asks of the robot and how it is scored.

A task is data plus small compiled functions, bound into the lifetime kernel the way a
controller's step is (:func:`anticipate.kernel.build.compiled_kernel`); the kernel's loop calls
them and never names a task.  Three come with the package:

==============  ==========================================================================
``target``      the paper's (§2.1): find an invisible target disc; epoch score T - t
``area``        the area swept (paper §5): distinct cells of the arena the centre visits
``tracking``    stay near a cylinder moving along a regular path (paper §6)
==============  ==========================================================================

To add one: write a module with a :class:`Task` (see ``base.py`` for the signatures of its
compiled functions) and register it here with one line, or anywhere before the config is
loaded with :func:`register`.
"""

from __future__ import annotations

from anticipate.tasks import area, target, tracking
from anticipate.tasks.base import Task, TaskData

#: name -> task, in registration order (the order ``config show`` lists them in)
REGISTRY: dict[str, Task] = {}


def register(task: Task) -> Task:
    """Add ``task`` to the registry under its name; returns it.  A different task under a
    registered name is refused (stored runs name their task)."""
    if not isinstance(task, Task):
        raise TypeError(f"register() takes a Task, got {type(task).__name__}")
    if not task.name.isidentifier():
        raise ValueError(f"task name {task.name!r} is not a Python identifier")
    old = REGISTRY.get(task.name)
    if old is not None and old is not task:
        raise ValueError(f"task {task.name!r} is already registered; registered: "
                         f"{', '.join(REGISTRY)}")
    REGISTRY[task.name] = task
    return task


for _t in (target.TASK, area.TASK, tracking.TASK):
    register(_t)
del _t


def get(name: str) -> Task:
    """The task called ``name``; a ValueError naming the choices otherwise."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown task {name!r}; allowed: {', '.join(REGISTRY)}") from None


def names() -> tuple[str, ...]:
    """The registered task names (the choices of ``task.kind``)."""
    return tuple(REGISTRY)


__all__ = ["REGISTRY", "Task", "TaskData", "get", "names", "register"]
