"""Developers' tools that no DVC stage runs: training probes and A/Bs (``probe``), benchmarks (``bench``),
near misses read from a trajectory log (``near_misses``), every checkpoint scored on pass-like runs
(``checkpoint_passes``) and the replay of a logged run (``replay``, also ``study replay``).

Each runs as ``python -m study.tools.<name>``; they may import any room.
"""
