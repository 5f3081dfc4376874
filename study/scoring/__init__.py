"""Scoring: every planner on the same runs, perception, criterion and bound.

``evaluate`` holds the shared machinery and the no-RL and bang-bang planners' stages, ``learned`` the trained
models' (the one module here that reads a ``model.zip``), ``bound`` the lower bound and the bang-bang
follower, ``passes`` the pass-like runs of Table 4, ``bestknown`` the best known planner, ``logs`` the runs.mcap
trajectory logs. Imports ``study``'s core, ``study.stage`` and ``study.policy``, never ``study.learn``.
"""
