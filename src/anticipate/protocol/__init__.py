"""The paper's protocol: one run, its long lives, and the whole study (docs/protocol.md).

================  ==============================================================================
``experiments``   evaluation during evolution, the evolve loop (one run or a lockstep batch),
                  the final re-evaluation and the champion (paper §2.1-2.2)
``longlife``      long lives (learning or frozen), adaptation scenarios, trajectories
                  (paper §2.3, §4.2-4.3)
``reproduce``     the whole protocol for several architectures and its figures (docs/protocol.md)
``monitor``       every weight of a long life, and its traced epochs replayed (paper §5)
``runs``          run directories, champions, output-directory checks
``stats``         crash statistics, tests and confidence intervals, the paper's numbers
================  ==============================================================================

Importing this package imports none of its modules.
"""
