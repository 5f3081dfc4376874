"""The study pipeline: the one place that reads params.yaml and wires sim, rewards and SB3.

Rooms, lowest first (a room imports only those before it; ``tools`` and ``repro`` sit outside the stages):

* core, this package's top level: ``cli`` (the ``study`` command), ``config`` (params.yaml, typed and
  validated), ``stage`` (a stage's identity and its environment), ``errors``, ``atomic`` (atomic writes, a
  stage's outputs as one unit), ``paths``, ``dispatch`` (the pinned CPU code path and the versions);
* ``policy``: the saved-model format and the numpy actor;
* ``learn``: training, relabelling, model selection, checkpoints (imports ``policy``);
* ``scoring``: every planner on the same runs, the bound, the logs (imports ``policy``, never ``learn``);
* ``report``: tables, findings, statistics, figures from what scoring wrote;
* ``tools``: developers' probes, benches and readers; ``repro``: ``study repro``'s local and Ray backends.
"""
