"""Auto-teaching vs anticipatory (AAA) controllers on a simulated Khepera (PPSN 2004), reproduced.

The packages, by layer; each imports only the layers above it in this table::

    files, _lazy   atomic files, CSV and npz; lazy public names (standard library and numpy)
    sim            the world as pure functions: arena, kinematics, IR sensing, noise, random
                   streams, wall-colour schedules, the lane buffer (paper §2.1, §4.1)
    config         typed, frozen configuration: presets, TOML files, --set overrides (SPEC §1)
    controllers    the architectures (reactive, auto-teaching, AAA and its variants, recurrent)
    tasks          what an epoch asks: the target (the paper's), area, tracking
    kernel         the compiled kernel (numba): many robots live many epochs while they learn
    evolution      ask/tell optimizers: the paper's ES, CMA-ES, OpenAI-ES
    viz            figures and animation, from arrays and stored tables
    protocol       one run and the paper's protocol: evolve, long lives, reproduce, monitor
    studies        many-run studies: study files, jobs, executors (local, Ray), summary
    envs           the same world as a Gymnasium environment (optional extra)
    cli            the ``anticipate`` command, one module per command group

From Python::

    import anticipate
    cfg = anticipate.load_config("quick", overrides=["evolution.generations=2"])
    anticipate.evolve(cfg, "runs/x")           # what `anticipate evolve` does
    champion = anticipate.load_champion("runs/x")
    life = anticipate.longrun("runs/x", 100, "alternate:10", "runs/x-life")
    env = anticipate.make_env()                # gymnasium.make("anticipate/KheperaArena-v0")

The names are imported on first use (PEP 562), so ``import anticipate`` loads neither numba
nor any kernel; the kernel compiles (or loads from its disk cache) at the first evaluation.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version
from typing import TYPE_CHECKING, Any

from anticipate._lazy import lazy_getattr

try:  # the distribution's name (pyproject.toml); the import name stays ``anticipate``
    __version__ = version("anticipate-khepera")
except PackageNotFoundError:  # run from a source tree that was never installed
    __version__ = "0.1.0"  # pyproject.toml's version

#: public name -> the module that defines it (imported when the name is first used)
_LAZY: dict[str, str] = {
    "Config": "anticipate.config",
    "load_config": "anticipate.config",
    "PRESETS": "anticipate.config",
    "evolve": "anticipate.protocol.experiments",
    "Champion": "anticipate.protocol.runs",
    "load_champion": "anticipate.protocol.runs",
    "long_lives": "anticipate.protocol.longlife",
    "longrun": "anticipate.protocol.longlife",
    "trajectories": "anticipate.protocol.longlife",
    "reproduce": "anticipate.protocol.reproduce",
    "SCALES": "anticipate.protocol.reproduce",
    "run_study": "anticipate.studies.runner",
}

__all__ = ["__version__", "make_env", *_LAZY]

if TYPE_CHECKING:  # what type checkers and IDEs see; at run time __getattr__ imports them
    # re-exported through _LAZY (which __all__ spreads), so unused here on purpose
    from anticipate.config import PRESETS, Config, load_config  # noqa: F401
    from anticipate.protocol.experiments import evolve  # noqa: F401
    from anticipate.protocol.longlife import long_lives, longrun, trajectories  # noqa: F401
    from anticipate.protocol.reproduce import SCALES, reproduce  # noqa: F401
    from anticipate.protocol.runs import Champion, load_champion  # noqa: F401
    from anticipate.studies.runner import run_study  # noqa: F401


def make_env(**kwargs: Any) -> Any:
    """``gymnasium.make("anticipate/KheperaArena-v0", **kwargs)``: the arena as a Gymnasium
    environment (spec sheet: :class:`anticipate.envs.KheperaArenaEnv`).  Needs the optional
    extra ``pip install "anticipate-khepera[gym]"``; importing :mod:`anticipate.envs` registers it."""
    from anticipate import envs  # first: it says how to install Gymnasium when it is missing

    # isort: split
    import gymnasium

    return gymnasium.make(envs.ENV_ID, **kwargs)


#: import a public name's module on first use (PEP 562) and keep the name here
__getattr__ = lazy_getattr(globals(), _LAZY)


def __dir__() -> list[str]:
    """The public API (and the module's dunders), not the helpers imported to build it."""
    return sorted({*__all__, *(n for n in globals() if n.startswith("__"))})
