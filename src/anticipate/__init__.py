"""Auto-teaching vs anticipatory (AAA) controllers on a simulated Khepera (PPSN 2004), reproduced.

The packages, by layer (0 the lowest): a module imports only from its own layer
and the layers below it (generated from tests/test_layers.py)::

    0   files        atomic files, CSV and npz, run locks, input checks
        faults       fault injection for the tests (crash, kill, full disk at a named point)
        data         where the data files (sensor tables) are found
        _lazy        the lazy public names of ``import anticipate``
        version      the installed distribution's version
        fmt          how numbers are written in tables and reports
        stats        generic statistics: bootstrap, Wilson, Cliff's delta, the paired tests
        console      status lines, rate meters and name suggestions of the commands
    1   sim          the world as pure functions: arena, kinematics, IR sensing, noise, random
                     streams, schedules, the lane buffer (paper §2.1, §4.1)
    2   controllers  the architectures: reactive, auto-teaching, AAA and its variants, recurrent
        tasks        what an epoch asks: the target (the paper's), area, tracking
    3   config       typed, frozen configuration: presets, TOML files, --set overrides
    4   kernel       the compiled kernel (numba): many robots live many epochs while they learn
    5   evolution    ask/tell optimizers: the paper's ES, CMA-ES, OpenAI-ES
    6   viz          figures and animation, from arrays and stored tables
    7   protocol     one run and the paper's protocol: evolve, long lives, reproduce, monitor
    8   studies      many-run studies: study files, jobs, executors (local, Ray), summary
    9   calibration  the calibration search over studies (Optuna's TPE), its report
        envs         the same world as a Gymnasium environment and a vector env (optional extra)
        report       the reproduction's report, read from the stored tables
    10  cli          the ``anticipate`` command, one module per command group
    11  anticipate   the public names, imported on first use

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

from typing import TYPE_CHECKING, Any

from anticipate._lazy import lazy_getattr
from anticipate.version import __version__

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
    extra ``pip install "anticipate-khepera[gym]"``; importing :mod:`anticipate.envs` registers
    it."""
    from anticipate import envs  # first: it says how to install Gymnasium when it is missing

    # isort: split
    import gymnasium

    return gymnasium.make(envs.ENV_ID, **kwargs)


#: import a public name's module on first use (PEP 562) and keep the name here
__getattr__ = lazy_getattr(globals(), _LAZY)


def __dir__() -> list[str]:
    """The public API (and the module's dunders), not the helpers imported to build it."""
    return sorted({*__all__, *(n for n in globals() if n.startswith("__"))})
