# The study's parameters. Sections are grouped by stage; `profiles` override them.
# Switch profile without editing code: `study train ... --profile smoke`, or for DVC
# `dvc exp run -S profile=thesis`. Every key is validated (study/config.py).
profile: default

env:
  field: hardware            # hardware (6 x 4 m, the thesis's), div_b, div_a
  max_episode_steps: 400     # training episodes: 10 s of 25 ms ticks (the diagonal takes under 5 s)
  min_separation_m: 0.5
  ball_collides: false       # the thesis removed every obstacle
  max_velocity_m_s: 2.5
  max_angular_velocity_rad_s: 10.0
  action_repeat: 8           # each learned action holds for 8 ticks (a 5 Hz planner over the 40 Hz
                             # control). A/B (python -m study.tools.probe, `final`, both approaches, seeds 0
                             # and 1, 90k steps; README "Choosing the default"): 80 of 80 diagonal runs
                             # complete, against 15 of 80 at 4 ticks and gamma 0.98
  relative_observation: true # append the target relative to the robot (7 values computed from the
                             # thesis's 17, sim.env.relative_features). Probes at 100k steps: `initial`
                             # reached 95 % with both approaches and seeds 0 and 1 (the previous study, without: 1 of 4);
                             # `final` best success 0.37-0.40 against 0.20-0.27 (seed 0)
  control_action_origin: target # control approach: the intermediate target as offsets from the final
                             # target (action 0 = no RL), or `field`: field coordinates (the thesis's).
                             # A/B: diagonal 4198-4440 ms, all complete, against 5482-5680 with `field`
  action_radius_m:           # per approach, in m: within it of the target the action's reach shrinks with the
                             # distance (control: the offsets; direct: the speed), stages at rest only; null: off.
    control: 2.0             # A/B (docs/defaults.md section 20), 4 seeds: tuning routes 1.407x against 1.606x,
                             # random targets 1.354x against 1.645x, diagonal 4042 / 4109 ms against 4425 / 4490
    direct: null             # 0.5, 1.0 and 2.0 lost or tied on 2 seeds (2.0: tuning routes 1.99x against 1.66x)
  plan_observation:          # per approach, stages at rest: append the bang-bang follower's command <v_x, v_y,
                             # omega> to the observation (sim.env.plan_features; moving.plan_observation: random
                             # target velocities; the residual approach always). A/B (docs/defaults.md section 26),
    control: true            # six seeds of `final`: tuning routes' half-turn hops 1.448x against 1.584x (5 of 6),
                             # tuning routes 1.377x against 1.412x, diagonal 3975 / 3998 ms against 4000 / 4085,
                             # random targets level; gains on 2 of 4 other designs on 2 seeds, a loss on none
    direct: false            # hops and routes faster but random targets slower (1.618x against 1.582x), and
                             # angle_none and angle_adjust_radius slower on 2 seeds: not adopted
  reachable_targets: true    # random targets only where the time-optimal trajectory from the start stays
                             # on the field and in time (sim/reachable.py); rejects about 7 % of training draws

control:                     # thesis Algorithm 1, RobôCIn's constants
  max_velocity_m_s: 2.5
  proportional_radius_m: 0.72
  min_proportional_factor: 0.1
  angle_adjust_radius_m: 0.05
  angle_tolerance_rad: 0.1
  angle_kp: 5.0
  max_angular_velocity_rad_s: 10.0  # cap on the commanded angular velocity (the robot's max_w)

reward:                      # the training reward; MAX_POSITION, MAX_VELOCITY and a_ar derive from env and control
  # The reward's terminal state. Training only: the evaluation's completion criterion is
  # evaluate.*_tolerance_* (changing these must not change the test).
  distance_tolerance_m: 0.10
  angle_tolerance_rad: 0.1309  # 7.5 degrees
  velocity_tolerance_m_s: 0.20
  # Not in the thesis (the thesis profile sets 0): paid on the step that reaches the terminal
  # state. Progress rewards make the last centimetres into the tolerance worth almost nothing
  # (Algorithm 2 pays 0 there), and short budgets learned to stop 0.1-0.5 m short.
  success_bonus: 10.0
  # Per variant, so changing one reruns only its stages. The thesis tuned its K by search and
  # did not print them. K_DISTANCE 20 trained faster than 1 in short probes (DDPG learns slowly
  # from rewards of 0.01 a step); K_ANGLE and K_VELOCITY 4, because at 20 turning pi paid 2.5x a
  # whole trip's distance reward and the angle-rewarded variants learned to turn, not drive.
  # The terminal penalty of 8 per m/s makes arriving at full speed cost as much as the trip.
  weights:
    initial: {k_distance: 20.0}
    angle_adjust_radius: {k_distance: 20.0, k_angle: 4.0}
    angle_none: {k_distance: 20.0}
    angle_full_path: {k_distance: 20.0, k_angle: 4.0}
    velocity_tolerance: {k_distance: 20.0}
    velocity_reward: {k_distance: 20.0, k_velocity: 4.0}
    velocity_terminal: {k_distance: 20.0, terminal_velocity_penalty: 8.0}
    final: {k_distance: 20.0, k_angle: 4.0, k_velocity: 4.0}
    time_to_go: {k_time: 10.0}   # not the thesis's (rewards/time_to_go.py): 1 s saved against the plan pays
                                 # 10, as much as the success bonus

train:                       # stable-baselines3 names; the whole default study: 92-123 min here (docs/performance.md)
  algorithm: ddpg            # ddpg (the thesis's), td3 or sac (study/policy/algorithms.py)
  total_timesteps: 90000     # agent steps (x action_repeat ticks: 9,000 s of simulated driving)
  learning_rate: 0.001
  buffer_size: 100000
  learning_starts: 2000
  batch_size: 256
  tau: 0.005
  gamma: 0.90                # per 0.2 s decision: a 4.5 s trip discounted to 0.09. A/B: faster than 0.95 on
                             # the diagonal with both approaches (direct 4345-4540 ms against 4638-5132)
  train_freq: 4              # one gradient step every 4 env steps: in short probes this
  gradient_steps: 1          # reached higher success sooner in wall time than 2 or 4. A/B at 8
                             # (results/bench/probe_update_ratio.json): 0.76x the wall time, best
                             # evaluation 0.60-0.90 on 3 of 4 runs against 1.00 on all 4
  policy_delay: null         # gradient steps per actor and target update (TD3's delay); null: the algorithm's own
  gradient_update: numpy     # SB3's DDPG update in numpy (study/learn/numpy_update.py; sb3: SB3's own train()):
                             # A/B (results/bench/probe_numpy_update*.json): the same learning, 0.63x / 0.47x
                             # the wall time of a zero / moving stage under the pinned CPU code path
  n_steps: 1                 # 5-step returns trained no better in probes
  net_arch: [64, 64]
  action_noise_sigma:        # Gaussian exploration noise per approach, in normalised action units (or one number)
    control: 0.05
    direct: 0.2              # A/B on six seeds (docs/defaults.md section 25): random targets 1.582x the bound
                             # against 1.680x at 0.05, tuning routes 1.578x against 1.776x, the diagonal faster in
                             # every seed pair; 0.3 level with 0.2; for control 0.2 was a trade (not adopted)
    residual: 0.05
  torch_threads: 1           # one per core: `study repro --jobs 2` runs two stages at once
  checkpoint_every: 10000    # model snapshot and resume checkpoint
  eval_every: 5000           # deterministic success on fixed random targets (study/learn/solve.py);
  eval_targets: 20           # model.zip keeps the best evaluation's policy: success, then mean time
  stop_at_success: null      # never stop early: 95 % came at 50-90k steps in the A/B, speed kept improving after
  patience: 4                # with stop_at_success set: evaluations in a row without a better policy
  evaluate_at_start: false   # the untrained policy a candidate too (residual.train sets it: the follower)
  critic_burn_in: 0          # agent steps after learning_starts with the actor held (numpy update only)
  bc_alpha: null             # TD3+BC's actor loss towards action 0 (numpy update only; null: DDPG's own)
  start_at_action_zero: false  # the actor's output layer zeroed: acts 0 untrained (control: the no-RL control)
  short_hop_fraction: 0.0    # share of training targets drawn as short hops from the start (0: uniform only;
  short_hop_max_m: 1.2       # the evaluations keep uniform targets), the longest hop in m

evaluate:
  max_episode_steps: 1200    # 30 s, the thesis's time limit
  diagonal_runs: 10          # per situation: angle right from the start; opposite angle
  random_targets: 30
  pass_runs: 10              # stages with random target velocities: Table 4's pass-like runs (study/scoring/passes.py)
  route_runs: 2              # runs per held-out route (study/scoring/routes.py: 20 routes off the diagonal), every
                             # planner: results/tables/routes.md
  position_noise_m: 0.002    # SSL-Vision-like observation noise
  angle_noise_rad: 0.005
  start_jitter_m: 0.02
  start_jitter_rad: 0.02
  seed: 1000000              # run i uses seed + i
  # The completion criterion of every evaluated run (reference section 6), independent of
  # reward.*: a run is complete when distance, heading and speed errors all lie within these.
  distance_tolerance_m: 0.10
  angle_tolerance_rad: 0.1309  # 7.5 degrees
  velocity_tolerance_m_s: 0.20
  velocity_estimate_window_s: 0.05  # velocity seen = difference of two noisy vision fixes this far apart

moving:                      # read by the stages with random target velocities only (train_moving)
  hindsight_goals: 4         # relabelled copies of each transition, goals reached later (study/learn/hindsight.py).
                             # A/B (README "Reaching a moving target"): best evaluation 0.15-0.20 without,
                             # 0.40-0.75 with 4 (64-64); 8 was worse (0.25-0.55)
  train:                     # overrides of train's keys for these stages
    net_arch: [128, 128]     # A/B with 4 goals: 0.55-0.90 best evaluation against 0.40-0.75 at 64-64;
                             # 256-256 took twice the wall time and reached 0.70-0.75 with control
    total_timesteps: 150000  # A/B (results/bench/probe_moving_steps.json): best evaluation 0.95 / 0.95
                             # control, 0.95 / 0.75 direct, noisy success 0.90-0.97, against 0.90 / 0.85
                             # and 0.75 / 0.55 (noisy 0.70-0.90) at 90k
    buffer_size: 800000      # 150k steps and 4 relabelled copies of each: 750k transitions
    batch_size: 512          # A/B (results/bench/probe_moving_batch512.json): held-out pass runs within 1.15x
                             # of the plan 55 of 80 against 40 at 256; mean 1.76 / 1.61x control, 1.59 / 1.08x
                             # direct against 1.46 / 2.29x and 2.15 / 1.98x; 1024 (probe_moving_batch1024.json):
                             # 41 of 80, best evaluation 1.00 on all 4 runs but slower
    action_noise_sigma: 0.05  # both approaches: train's per-approach sigma was tried at rest only
    policy_delay: 2          # the actor and the targets every 2nd update (TD3's delay; DDPG's own is 1). A/B
                             # (results/bench/probe_moving_policy_delay.json): best evaluation 0.90-1.00, noisy
                             # success 0.93-0.97, every diagonal and pass run complete (1: 0.90-1.00, 0.93-1.00);
                             # passes 1.62x the plan against 1.80x, 0.8x the wall; with 2 goals not 4: 0.94 success
  potential_shaping: false   # progress terms as potential differences at train.gamma (rewards/params.py's
                             # progress_discount): the plain difference also pays for nearing a moving target
                             # sooner, which favours driving straight at it over the detour that meets it at speed.
                             # A/B (results/bench/probe_moving_potential.json): best evaluation 0.85 / 0.90 control,
                             # 0.75 / 0.70 direct, slower on held-out pass runs (3.3x / 3.1x the plan): off
  plan_observation: true     # append the bang-bang follower's command <v_x, v_y, omega> to the observation
                             # (sim.env.plan_features, computed from the thesis's values): what a planner that
                             # arrives at speed would command now. A/B (results/bench/probe_moving_plan.json):
                             # best evaluation 1.00 / 0.95 control, 1.00 / 1.00 direct against 0.95 / 0.95 and
                             # 0.95 / 0.75; held-out pass runs 1.46 / 2.29 control, 2.15 / 1.98 direct times
                             # the plan on average, against 2.31 / 1.89 and 2.04 / 2.69

residual:                    # read by the residual approach's stages only (train_residual, evaluate_residual)
  # The learned action is a bounded correction to the bang-bang follower's command (sim.action.ResidualAction;
  # residual policy learning, Silver et al. 2018, Johannink et al. 2019): action 0 is the hand-made planner.
  # A/B on the route benchmark's tuning half: docs/defaults.md section 10 (results/bench/probe_residual*.json).
  scale: 0.3                 # the largest correction, a fraction of the direct approach's command scales (0.15 lost)
  action_repeat: 4           # ticks per correction: the follower holds its times at 4 and loses them at 8 (a probe)
  turn: omega                # the third value corrects the follower's omega; `heading`: it offsets the heading the
                             # follower turns to, by up to heading_range_rad. A/B (docs/defaults.md section 13): at
                             # pi/2 on 4 seeds the tuning routes 1.234x against 1.242x, the diagonal 3807 / 3836 ms
                             # against 3753 / 3814; pi/4 and pi lost too: not adopted
  heading_range_rad: 1.5707963267948966  # pi/2, read with turn: heading
  start_at_follower: true    # the actor's output layer zeroed: the untrained policy is the follower. A/B: a random
                             # start's kept policies 1.31-1.33x the bound on the tuning routes against 1.278x
  potential_shaping: false   # progress terms as potential differences at the stage's gamma (as moving's)
  train:                     # overrides of train's keys for these stages, with either target velocity: train's
                             # budget, not moving.train's (A/B: both kept the follower, at a third of the wall time)
    evaluate_at_start: true  # the follower itself is a candidate for model.zip: a run that learns nothing
                             # faster on the fixed evaluation targets keeps it (no A/B arm learned faster)
    bc_alpha: 2.5            # TD3+BC's loss towards action 0 (the follower): the only arm whose last policies
                             # stayed level with the follower (tuning routes 1.305x / 1.272x; DDPG's 1.420x / 1.379x)
  train_at_rest:             # on top of residual.train, for the stages with target velocity zero only
    bc_alpha: 10.0           # a weaker pull to the follower, with time_to_go (docs/defaults.md section 12): tuning
                             # routes 1.254x against 1.265x at 2.5 (seeds 0-1); 4 of 4 seeds kept a learned policy,
                             # 1.249x (final at 2.5: 1.277x, the follower 1.278x). With final and random target
                             # velocities 10 lost (last policies 0.10-0.20 success against 0.77): not in train
    total_timesteps: 180000  # A/B: seed 0 kept a faster policy (at 135k: tuning routes 1.250x against 1.265x),
                             # seed 1 the same (at 70k); about 6 min more of the study on 2 cores

matrix:                      # dvc.yaml's stage matrices read these lists
  variants: [initial, angle_adjust_radius, angle_none, angle_full_path,  # the thesis's eight designs, then ours:
             velocity_tolerance, velocity_reward, velocity_terminal, final,
             time_to_go]             # charges time (rewards/time_to_go.py). A/B (docs/defaults.md section 29), four
                                     # seeds against final: control tuning routes 1.254x against 1.377x, half-turn
                                     # hops 1.305x against 1.437x (no RL 1.388x); direct routes 1.475x against 1.635x
  approaches: [control, direct]
  seeds: [0, 1, 2, 3, 4]      # stages with target velocity zero: 5 runs per design and approach, the fewest the
                             # interval estimates of the ablation and findings should rest on (Agarwal et al. 2021)
  moving_stages:             # random target velocities (dvc.yaml's foreach): `final` on 3 seeds. The other
                             # velocity designs are left out (docs/defaults.md, "Seeds"): no finding rests on them,
                             # and 2 seeds of each would add 12 moving trainings, about 40 % of the study's time
    final-control-0: {variant: final, approach: control, seed: 0}
    final-control-1: {variant: final, approach: control, seed: 1}
    final-control-2: {variant: final, approach: control, seed: 2}
    final-direct-0: {variant: final, approach: direct, seed: 0}
    final-direct-1: {variant: final, approach: direct, seed: 1}
    final-direct-2: {variant: final, approach: direct, seed: 2}
  residual_stages:           # the residual approach on final's seeds (train_residual@<name>), each with its design
    time_to_go-zero-0: {variant: time_to_go, target_velocity: zero, seed: 0}
    time_to_go-zero-1: {variant: time_to_go, target_velocity: zero, seed: 1}
    time_to_go-zero-2: {variant: time_to_go, target_velocity: zero, seed: 2}
    time_to_go-zero-3: {variant: time_to_go, target_velocity: zero, seed: 3}
    time_to_go-zero-4: {variant: time_to_go, target_velocity: zero, seed: 4}
    final-random-0: {variant: final, target_velocity: random, seed: 0}
    final-random-1: {variant: final, target_velocity: random, seed: 1}
    final-random-2: {variant: final, target_velocity: random, seed: 2}

profiles:
  thesis:
    env:
      max_episode_steps: 1200
      action_repeat: 1
      relative_observation: false
      control_action_origin: field
      action_radius_m: {control: null, direct: null}  # the thesis's scales everywhere
      plan_observation: {control: false, direct: false}  # the thesis's observation
      reachable_targets: false
    reward:
      success_bonus: 0.0
    train:                   # 2 million steps with SB3's DDPG defaults, as the thesis
      algorithm: ddpg
      total_timesteps: 2000000
      buffer_size: 1000000
      learning_starts: 100
      net_arch: [400, 300]
      train_freq: 1
      gradient_steps: 1
      gamma: 0.99
      action_noise_sigma: 0.1
      checkpoint_every: 100000
      eval_every: 50000
      stop_at_success: null
    moving:
      hindsight_goals: 0       # the thesis trained without relabelling, with plain progress terms,
      potential_shaping: false
      plan_observation: false  # and observed the thesis's values only
      train:                   # and the moving stages as every other
        net_arch: [400, 300]
        total_timesteps: 2000000
        buffer_size: 1000000
    residual:
      train_at_rest:           # the residual stages at rest too (a profile replaces a subsection whole)
        bc_alpha: 10.0
  smoke:
    env:
      max_episode_steps: 100
    train:
      total_timesteps: 300
      learning_starts: 100
      batch_size: 32
      buffer_size: 1000
      net_arch: [16, 16]
      checkpoint_every: 200
      eval_every: 100
      eval_targets: 2
    moving:
      train:
        net_arch: [16, 16]
        total_timesteps: 300
        buffer_size: 1000
        action_noise_sigma: 0.05
    residual:
      train_at_rest:
        bc_alpha: 10.0
    evaluate:
      max_episode_steps: 400
      diagonal_runs: 2
      random_targets: 3
      pass_runs: 2
      route_runs: 1
