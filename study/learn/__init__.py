"""Learning: ``study train`` (``train``), hindsight relabelling (``hindsight``), model selection by periodic
evaluation on fixed targets (``solve``), checkpoints and resume (``checkpoint``).

Imports ``study``'s core, ``study.stage`` and ``study.policy``; no scoring or report module imports it.
"""
