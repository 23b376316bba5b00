"""Auto-teaching vs anticipatory (AAA) controllers on a simulated Khepera (PPSN 2004), reproduced.

The modules, in the order data flows through them (SPEC §1 -> §2 -> figures)::

    config         typed, frozen configuration: presets, TOML files, --set overrides (SPEC §1)
    codes, _jit    colour and outcome codes; the compile flags, one source
    world          arena, differential-drive kinematics, crash and target tests (paper §2.1)
    sensing        8 IR sensors x 4 walls, dark walls, noise, the 4 pair means (paper §4.1)
    sensors        the IR response: a fitted curve (default) or EvoRobot's sampled table
    rng, _math     counter-based random numbers; exp/sigmoid the SIMD loops can vectorise
    lanes          the kernel's lane buffer: its rows and how to address them
    controllers    reactive, autoteaching, aaa: genome layout and compiled step, by name
    lifetime       the compiled kernel (numba): many robots live many epochs while they learn
    compiling      the kernel variants a run needs, compiled up front in parallel
    envs           the same world and sensors as a Gymnasium environment (optional extra)
    evolution      the ask/tell (mu + lambda) / (mu, lambda) ES of paper §2.1
    experiments    evaluation during evolution, the evolve loop (one run or a lockstep
                   batch), the final re-evaluation
    schedule       wall-colour schedules as short strings (alternate:10, white:100,dark:900)
    study          long lives, adaptation scenarios, trajectories, reproduce (SPEC §2)
    studies        many-run studies: study files, jobs, executors (local, Ray), summary
    runs           run directories, atomic files, champions
    stats, plots   crash statistics, tests and confidence intervals; the figures
    cli            the ``anticipate`` command (cli_study: the study commands; cli_common:
                   their shared errors, exit codes and checks)

From Python (the README's "From Python" section runs this end to end)::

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

try:
    __version__ = version("anticipate")
except PackageNotFoundError:  # run from a source tree that was never installed
    __version__ = "0.1.0"  # pyproject.toml's version

#: public name -> the module that defines it (imported when the name is first used)
_LAZY: dict[str, str] = {
    "Config": "anticipate.config",
    "load_config": "anticipate.config",
    "PRESETS": "anticipate.config",
    "evolve": "anticipate.experiments",
    "Champion": "anticipate.runs",
    "load_champion": "anticipate.runs",
    "long_lives": "anticipate.study",
    "longrun": "anticipate.study",
    "trajectories": "anticipate.study",
    "reproduce": "anticipate.study",
    "SCALES": "anticipate.study",
    "run_study": "anticipate.studies.runner",
}

__all__ = ["__version__", "make_env", *_LAZY]

if TYPE_CHECKING:  # what type checkers and IDEs see; at run time __getattr__ imports them
    # re-exported through _LAZY (which __all__ spreads), so unused here on purpose
    from anticipate.config import PRESETS, Config, load_config  # noqa: F401
    from anticipate.experiments import evolve  # noqa: F401
    from anticipate.runs import Champion, load_champion  # noqa: F401
    from anticipate.studies.runner import run_study  # noqa: F401
    from anticipate.study import SCALES, long_lives, longrun, reproduce, trajectories  # noqa: F401


def make_env(**kwargs: Any) -> Any:
    """``gymnasium.make("anticipate/KheperaArena-v0", **kwargs)``: the arena as a Gymnasium
    environment (spec sheet: :class:`anticipate.envs.KheperaArenaEnv`).  Needs the optional
    extra ``pip install "anticipate[gym]"``; importing :mod:`anticipate.envs` registers it."""
    from anticipate import envs  # first: it says how to install Gymnasium when it is missing

    # isort: split
    import gymnasium

    return gymnasium.make(envs.ENV_ID, **kwargs)


#: import a public name's module on first use (PEP 562) and keep the name here
__getattr__ = lazy_getattr(globals(), _LAZY)


def __dir__() -> list[str]:
    """The public API (and the module's dunders), not the helpers imported to build it."""
    return sorted({*__all__, *(n for n in globals() if n.startswith("__"))})
