"""``python -m study.tools.probe`` with one arm knob main has no key for: the stages at rest observe the
bang-bang follower's command too (docs/defaults.md section 26).

``moving.plan_observation`` is read by the moving stages only (``StudyConfig.observes_plan``). This wrapper
patches ``observes_plan`` so that a config whose ``moving.hindsight_goals`` is 5 observes the plan at target
velocity zero as well: a sentinel value, chosen because relabelling is read by the moving stages only and the
probe trains stages at rest, so the arm changes nothing else. Run from the repository root, with the probe's
arguments, e.g.::

    .venv/bin/python results/bench/probe_plan_at_rest.py --variant final --approach control direct \
        --seeds 0 1 --jobs 2 --arm default --arm "plan-obs:moving.hindsight_goals=5" --out FILE

The probe's worker processes are forked, so they inherit the patch. No stage reads this file.

Kept to rerun section 26 as it ran (at c9d9ac2, before the key). Main has the key since: ``env.plan_observation``
per approach, ``control: true`` by default, so with plain ``python -m study.tools.probe`` the same A/B is
``--arm default --arm "no-plan:env.plan_observation.control=false"`` (control) and
``--arm default --arm "plan-obs:env.plan_observation.direct=true"`` (direct).
"""
import sys

from study import dispatch

dispatch.impose()  # before numpy: the pinned CPU code path

from study.config import StudyConfig  # noqa: E402

_plain = StudyConfig.observes_plan


def observes_plan(self, target_velocity, approach=None):
    if target_velocity == "zero" and self.moving.hindsight_goals == 5:
        return True
    return _plain(self, target_velocity, approach)


StudyConfig.observes_plan = observes_plan

from study.tools import probe  # noqa: E402

sys.exit(probe.main())
