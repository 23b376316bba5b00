"""Every seed-stream tag of the project, in one table (docs/determinism.md: "every stream
derives from (run seed, generation, individual, life, epoch) with ``numpy.random.SeedSequence``").

Two kinds of streams, each a namespace of its own; within a namespace every tag is distinct
(``tests/test_streams.py``), so a new stream cannot collide with an old one unnoticed.

**Life keys** (:func:`anticipate.sim.rng.life_keys`): ``SeedSequence((seed, TAG, ...))``
gives the 64-bit start and noise keys of the kernel's lives.

==========================  ======================================================  =====
tag                         the lives it keys                                       value
==========================  ======================================================  =====
``STARTS``                  evolution, generation g: (seed, STARTS, g)                  1
``NOISE``                   evolution, generation g: (seed, NOISE, g)                   2
``REEVAL_STARTS``           the final re-evaluation: (seed, REEVAL_STARTS)              3
``REEVAL_NOISE``            the final re-evaluation: (seed, REEVAL_NOISE, individual)   4
``LONG_STARTS``             long lives, scenarios, monitor: (seed, LONG_STARTS)         5
``LONG_NOISE``              long lives, scenarios, monitor: (seed, LONG_NOISE)          6
``TRAJECTORY_STARTS``       the start points of the trajectories: (seed, TRAJECTORY_STARTS)  7
==========================  ======================================================  =====

**Optimizer generators**: ``SeedSequence(seed, spawn_key=(ES_STREAM, TAG, ...))``
(:func:`anticipate.evolution.es.es_rng`).  The paper's ES uses ``ES_INIT`` and
``ES_VARIATION`` (then the generation); CMA-ES and OpenAI-ES each own one tag of the same
namespace and sub-tags of their own (``*_INIT``, ``*_SAMPLE``, then the generation).

Inside the kernel, random numbers are counters over a life key (:mod:`anticipate.sim.rng`:
(epoch, step, stream), ``stream < rng.MAX_STREAMS``); their stream numbers are the kernel's
own, documented where they are drawn (``rng.STREAM_START``, :func:`anticipate.sim.sensing.
noise_normals`).

The values are part of every stored run's identity: changing one changes every result.
"""

from __future__ import annotations

# life keys: SeedSequence((seed, TAG, ...))
STARTS = 1
NOISE = 2
REEVAL_STARTS = 3
REEVAL_NOISE = 4
LONG_STARTS = 5
LONG_NOISE = 6
TRAJECTORY_STARTS = 7

#: tag of the optimizers' streams inside the run's seed ("ES" in ASCII): spawn_key[0]
ES_STREAM = 0x4553
# spawn_key[1]: which optimizer stream
ES_INIT = 0
ES_VARIATION = 1
CMAES_STREAM = 2
OPENAI_ES_STREAM = 3
# spawn_key[2] of CMA-ES and OpenAI-ES: their own sub-streams
OPTIMIZER_INIT = 0
OPTIMIZER_SAMPLE = 1

#: the namespaces, for the test that keeps their tags distinct
LIFE_KEY_TAGS = {"STARTS": STARTS, "NOISE": NOISE, "REEVAL_STARTS": REEVAL_STARTS,
                 "REEVAL_NOISE": REEVAL_NOISE, "LONG_STARTS": LONG_STARTS,
                 "LONG_NOISE": LONG_NOISE, "TRAJECTORY_STARTS": TRAJECTORY_STARTS}
OPTIMIZER_TAGS = {"ES_INIT": ES_INIT, "ES_VARIATION": ES_VARIATION, "CMAES_STREAM": CMAES_STREAM,
                  "OPENAI_ES_STREAM": OPENAI_ES_STREAM}
OPTIMIZER_SUB_TAGS = {"OPTIMIZER_INIT": OPTIMIZER_INIT, "OPTIMIZER_SAMPLE": OPTIMIZER_SAMPLE}
