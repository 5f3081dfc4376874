"""Developers' tools that no DVC stage runs: training probes and A/Bs (``probe``), benchmarks (``bench``),
near misses read from a trajectory log (``near_misses``), every checkpoint scored on pass-like runs
(``checkpoint_passes``) and the replay of a logged run (``replay``, also ``study replay``).

Each runs as ``python -m study.tools.<name>``; they may import any room. Importing this package pins the CPU
code path (``study.dispatch.impose``) before a tool's own imports load torch or numpy, so a probe trains and a
bench times what a stage would; it refuses (``DispatchError``) in a process that loaded either unpinned.
"""

from study import dispatch

dispatch.impose()
