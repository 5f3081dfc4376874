# One stage per verb; the matrices read their lists from params.yaml's `matrix` section.
# `study repro --jobs 2` (or `dvc repro`) runs everything; `dvc repro -s train@final-direct-0` one stage;
# `dvc repro tables plots` the outputs from evaluated runs. Source deps are exactly what each command
# imports (tests/study/test_dvc_deps.py): a directory where the command imports all of it, else its files.
# params lists are study.config.STAGE_PARAMS (tests/study/test_stage_params.py).
stages:
  train:
    matrix:
      variant: ${matrix.variants}
      approach: ${matrix.approaches}
      seed: ${matrix.seeds}
    cmd: >-
      study train --variant ${item.variant} --approach ${item.approach} --target-velocity zero
      --seed ${item.seed} --out results/runs/${item.variant}-${item.approach}-zero-${item.seed}
    deps: &train_deps [
      rewards,
      sim/__init__.py, sim/action.py, sim/arrival.py, sim/bangbang.py, sim/control.py, sim/entities.py,
      sim/env.py, sim/field.py, sim/follow.py, sim/free_flight.py, sim/geometry.py, sim/limits.py,
      sim/observation.py, sim/options.py, sim/reachable.py, sim/render.py, sim/reward.py, sim/robot.py, sim/world.py,
      study/__init__.py, study/atomic.py, study/cli.py, study/config.py, study/dispatch.py, study/errors.py, study/paths.py,
      study/stage.py, study/learn, study/policy/__init__.py, study/policy/actor.py, study/policy/algorithms.py]
    params: [profile, profiles, env, control, reward.distance_tolerance_m, reward.angle_tolerance_rad,
             reward.velocity_tolerance_m_s, reward.success_bonus, "reward.weights.${item.variant}", train]
    outs:
      - results/runs/${item.variant}-${item.approach}-zero-${item.seed}/model.zip
      - results/runs/${item.variant}-${item.approach}-zero-${item.seed}/config.yaml
      - results/runs/${item.variant}-${item.approach}-zero-${item.seed}/curve.csv
      - results/runs/${item.variant}-${item.approach}-zero-${item.seed}/evals.csv
      - results/runs/${item.variant}-${item.approach}-zero-${item.seed}/checkpoints
      - results/runs/${item.variant}-${item.approach}-zero-${item.seed}/train.complete.json

  train_moving:              # random target velocities: the stages matrix.moving_stages names
    foreach: ${matrix.moving_stages}
    do:
      cmd: >-
        study train --variant ${item.variant} --approach ${item.approach} --target-velocity random
        --seed ${item.seed} --out results/runs/${item.variant}-${item.approach}-random-${item.seed}
      deps: *train_deps
      params: [profile, profiles, env, control, reward.distance_tolerance_m, reward.angle_tolerance_rad,
               reward.velocity_tolerance_m_s, reward.success_bonus, "reward.weights.${item.variant}", train, moving]
      outs:
        - results/runs/${item.variant}-${item.approach}-random-${item.seed}/model.zip
        - results/runs/${item.variant}-${item.approach}-random-${item.seed}/config.yaml
        - results/runs/${item.variant}-${item.approach}-random-${item.seed}/curve.csv
        - results/runs/${item.variant}-${item.approach}-random-${item.seed}/evals.csv
        - results/runs/${item.variant}-${item.approach}-random-${item.seed}/checkpoints
        - results/runs/${item.variant}-${item.approach}-random-${item.seed}/train.complete.json

  evaluate:
    matrix:
      variant: ${matrix.variants}
      approach: ${matrix.approaches}
      seed: ${matrix.seeds}
    cmd: >-
      study evaluate --variant ${item.variant} --approach ${item.approach} --target-velocity zero
      --seed ${item.seed} --run-dir results/runs/${item.variant}-${item.approach}-zero-${item.seed}
    deps: [                    # the model, then what `study evaluate` imports
      "results/runs/${item.variant}-${item.approach}-zero-${item.seed}/model.zip",
      "results/runs/${item.variant}-${item.approach}-zero-${item.seed}/train.complete.json",
      rewards,
      sim,
      study/__init__.py, study/atomic.py, study/cli.py, study/config.py, study/dispatch.py, study/errors.py, study/paths.py,
      study/stage.py,
      study/policy,
      study/scoring/__init__.py, study/scoring/bound.py, study/scoring/evaluate.py, study/scoring/learned.py,
      study/scoring/logs.py, study/scoring/passes.py, study/scoring/routes.py]
    params: [profile, profiles, env.field, env.min_separation_m, env.ball_collides, env.max_velocity_m_s,
             env.max_angular_velocity_rad_s, env.action_repeat, env.relative_observation,
             env.control_action_origin, env.action_radius_m, env.plan_observation, env.reachable_targets,
             control, reward.success_bonus, "reward.weights.${item.variant}", evaluate]
    outs:
      - results/runs/${item.variant}-${item.approach}-zero-${item.seed}/eval.json
      - results/runs/${item.variant}-${item.approach}-zero-${item.seed}/runs.mcap
      - results/runs/${item.variant}-${item.approach}-zero-${item.seed}/evaluate.complete.json

  evaluate_moving:
    foreach: ${matrix.moving_stages}
    do:
      cmd: >-
        study evaluate --variant ${item.variant} --approach ${item.approach} --target-velocity random
        --seed ${item.seed} --run-dir results/runs/${item.variant}-${item.approach}-random-${item.seed}
      deps: [
        "results/runs/${item.variant}-${item.approach}-random-${item.seed}/model.zip",
        "results/runs/${item.variant}-${item.approach}-random-${item.seed}/train.complete.json",
        rewards,
        sim,
        study/__init__.py, study/atomic.py, study/cli.py, study/config.py, study/dispatch.py, study/errors.py, study/paths.py,
        study/stage.py,
        study/policy,
        study/scoring/__init__.py, study/scoring/bound.py, study/scoring/evaluate.py, study/scoring/learned.py,
        study/scoring/logs.py, study/scoring/passes.py, study/scoring/routes.py]
      params:                # the evaluate stage's, and the observation its model was trained with
        [profile, profiles, env.field, env.min_separation_m, env.ball_collides, env.max_velocity_m_s,
         env.max_angular_velocity_rad_s, env.action_repeat, env.relative_observation,
         env.control_action_origin, env.action_radius_m, env.plan_observation, env.reachable_targets,
         control, reward.success_bonus, "reward.weights.${item.variant}", evaluate, moving.plan_observation]
      outs:
        - results/runs/${item.variant}-${item.approach}-random-${item.seed}/eval.json
        - results/runs/${item.variant}-${item.approach}-random-${item.seed}/runs.mcap
        - results/runs/${item.variant}-${item.approach}-random-${item.seed}/evaluate.complete.json

  train_residual:            # the residual approach over the follower: matrix.residual_stages
    foreach: ${matrix.residual_stages}
    do:
      cmd: >-
        study train --variant ${item.variant} --approach residual --target-velocity ${item.target_velocity}
        --seed ${item.seed} --out results/runs/${item.variant}-residual-${item.target_velocity}-${item.seed}
      deps: *train_deps
      params: [profile, profiles, env, control, reward.distance_tolerance_m, reward.angle_tolerance_rad,
               reward.velocity_tolerance_m_s, reward.success_bonus, "reward.weights.${item.variant}", train, residual]
      outs:
        - results/runs/${item.variant}-residual-${item.target_velocity}-${item.seed}/model.zip
        - results/runs/${item.variant}-residual-${item.target_velocity}-${item.seed}/config.yaml
        - results/runs/${item.variant}-residual-${item.target_velocity}-${item.seed}/curve.csv
        - results/runs/${item.variant}-residual-${item.target_velocity}-${item.seed}/evals.csv
        - results/runs/${item.variant}-residual-${item.target_velocity}-${item.seed}/checkpoints
        - results/runs/${item.variant}-residual-${item.target_velocity}-${item.seed}/train.complete.json

  evaluate_residual:
    foreach: ${matrix.residual_stages}
    do:
      cmd: >-
        study evaluate --variant ${item.variant} --approach residual --target-velocity ${item.target_velocity}
        --seed ${item.seed} --run-dir results/runs/${item.variant}-residual-${item.target_velocity}-${item.seed}
      deps: [
        "results/runs/${item.variant}-residual-${item.target_velocity}-${item.seed}/model.zip",
        "results/runs/${item.variant}-residual-${item.target_velocity}-${item.seed}/train.complete.json",
        rewards,
        sim,
        study/__init__.py, study/atomic.py, study/cli.py, study/config.py, study/dispatch.py, study/errors.py, study/paths.py,
        study/stage.py,
        study/policy,
        study/scoring/__init__.py, study/scoring/bound.py, study/scoring/evaluate.py, study/scoring/learned.py,
        study/scoring/logs.py, study/scoring/passes.py, study/scoring/routes.py]
      params: [profile, profiles, env.field, env.min_separation_m, env.ball_collides, env.max_velocity_m_s,
               env.max_angular_velocity_rad_s, env.action_repeat, env.relative_observation,
               env.control_action_origin, env.action_radius_m, env.plan_observation, env.reachable_targets,
               control, reward.success_bonus, "reward.weights.${item.variant}", evaluate, residual.scale,
               residual.action_repeat, residual.turn, residual.heading_range_rad]
      outs:
        - results/runs/${item.variant}-residual-${item.target_velocity}-${item.seed}/eval.json
        - results/runs/${item.variant}-residual-${item.target_velocity}-${item.seed}/runs.mcap
        - results/runs/${item.variant}-residual-${item.target_velocity}-${item.seed}/evaluate.complete.json

  baseline:                  # the off-field control handed the real target: the thesis's "no RL"
    cmd: study baseline --out results/runs/baseline
    deps: &baseline_deps [     # what `study baseline` and `study bangbang` import: no learning code, no torch
      rewards,
      sim,
      study/__init__.py, study/atomic.py, study/cli.py, study/config.py, study/dispatch.py, study/errors.py, study/paths.py,
      study/stage.py,
      study/scoring/__init__.py, study/scoring/bound.py, study/scoring/evaluate.py, study/scoring/logs.py,
      study/scoring/passes.py, study/scoring/routes.py]
    params: &baseline_params
      [profile, profiles, env.field, env.min_separation_m, env.ball_collides, env.max_velocity_m_s,
       env.max_angular_velocity_rad_s, env.relative_observation, env.reachable_targets, control, evaluate]
    outs:
      - results/runs/baseline/eval.json
      - results/runs/baseline/runs.mcap
      - results/runs/baseline/evaluate.complete.json

  bangbang:                  # the time-optimal follower; random targets with zero or random velocity
    matrix:
      target_velocity: [zero, random]
    cmd: study bangbang --target-velocity ${item.target_velocity} --out results/runs/bangbang-${item.target_velocity}
    deps: *baseline_deps
    params: *baseline_params
    outs:
      - results/runs/bangbang-${item.target_velocity}/eval.json
      - results/runs/bangbang-${item.target_velocity}/runs.mcap
      - results/runs/bangbang-${item.target_velocity}/evaluate.complete.json

  bestknown:                 # the best follower strategy of a small search: the optimum bracketed from above
    cmd: study bestknown --out results/runs/bestknown
    deps: [
      rewards,
      sim,
      study/__init__.py, study/atomic.py, study/cli.py, study/config.py, study/dispatch.py, study/errors.py, study/paths.py,
      study/stage.py,
      study/scoring/__init__.py, study/scoring/bestknown.py, study/scoring/bound.py, study/scoring/evaluate.py,
      study/scoring/logs.py, study/scoring/passes.py, study/scoring/routes.py]
    params: *baseline_params
    outs:
      - results/runs/bestknown/eval.json
      - results/runs/bestknown/runs.mcap
      - results/runs/bestknown/evaluate.complete.json

  tables:
    cmd: study tables --runs results/runs --out results/tables --metrics results/metrics.json --bench results/bench/train.json
    deps: [
      results/runs,
      results/bench/train.json,
      study/__init__.py, study/atomic.py, study/cli.py, study/dispatch.py, study/errors.py, study/paths.py,
      study/report/__init__.py, study/report/findings.py, study/report/route_table.py, study/report/stats.py,
      study/report/tables.py, study/report/thesis.py]
    outs:
      - results/tables:
          cache: false
    metrics:
      - results/metrics.json:
          cache: false

  plots:
    cmd: study plots --runs results/runs --out results/plots
    deps: [
      results/runs,
      sim/__init__.py, sim/control.py, sim/entities.py, sim/field.py, sim/free_flight.py, sim/geometry.py,
      sim/reward.py, sim/robot.py, sim/world.py,
      study/__init__.py, study/atomic.py, study/cli.py, study/dispatch.py, study/errors.py, study/paths.py,
      study/report,
      study/scoring/__init__.py, study/scoring/logs.py]
    outs:
      - results/plots:
          cache: false
