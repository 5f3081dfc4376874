"""study.stage.make_env's wiring of env.action_radius_m: read by the control and direct stages at rest, by their
evaluations as they trained, and by nothing else."""

import dataclasses
from pathlib import Path

from study.config import load
from study.scoring.evaluate import evaluation_env, planner_stage
from study.stage import Stage, make_env

ROOT = Path(__file__).resolve().parents[2]


def _config(control, direct):
    config = load(ROOT / "params.yaml", "smoke")
    radii = {"control": control, "direct": direct}
    return dataclasses.replace(config, env=dataclasses.replace(config.env, action_radius_m=radii))


def test_the_action_radius_is_the_control_and_direct_stages_at_rest_and_their_evaluations():
    config = _config(0.4, 0.7)
    for approach, radius in (("control", 0.4), ("direct", 0.7)):
        at_rest, moving = Stage("final", approach, "zero", 0), Stage("final", approach, "random", 0)
        assert make_env(config, at_rest).action_radius_m == radius
        assert make_env(config, at_rest).action_type.radius_m == radius
        assert make_env(config, moving).action_radius_m is None  # a robot that must arrive moving keeps its reach
        # the evaluation shrinks a planner's action as it trained, whatever the runs' target velocity
        assert evaluation_env(config, at_rest, "final", "random", None).action_radius_m == radius
        assert evaluation_env(config, moving, "final", "zero", None).action_radius_m is None
    assert make_env(config, Stage("final", "residual", "zero", 0)).action_radius_m is None
    no_rl = evaluation_env(config, planner_stage("control"), None, "zero", 1, "field")  # field coordinates
    follower = evaluation_env(config, planner_stage("direct"), None, "zero", 1)
    assert no_rl.action_radius_m is None and follower.action_radius_m is None


def test_without_a_radius_no_stage_shrinks_its_action():
    config = _config(None, None)
    assert make_env(config, Stage("final", "direct", "zero", 0)).action_type.radius_m is None
    assert make_env(config, Stage("final", "control", "zero", 0)).action_type.radius_m is None


def test_the_direct_approachs_radius_does_not_depend_on_the_control_approachs_origin():
    config = _config(None, 0.7)
    config = dataclasses.replace(config, env=dataclasses.replace(config.env, control_action_origin="field"))
    assert make_env(config, Stage("final", "direct", "zero", 0)).action_type.radius_m == 0.7
    assert make_env(config, Stage("final", "control", "zero", 0)).action_type.radius_m is None
