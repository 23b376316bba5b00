"""Figures and animation: they take arrays and stored tables, and import neither the kernel
nor the protocol.

=====================  =========================================================================
``plots``              the paper's figures (on-line fitness, lifetime bars, crash rates,
                       trajectories) and the study figures (forest, crash distribution)
``tornado``            a one-at-a-time study: each setting's step down and up, with CIs
``monitor_figures``    the monitor's figures: weights, block drift, error, predictions
``drawing``            the arena drawn on a matplotlib axis (the env's render, the animation)
``animation``          a monitored life's epochs as GIF or MP4 frames
=====================  =========================================================================
"""
