"""The bang-bang generator against closed forms (reference section 4) and its own invariants."""

import ast
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from sim.bangbang import LIMIT_SLACK, SYNC_TOLERANCE_S, BangBangLimits, Profile1D, minimum_time_s, plan

A_M_S2, V_M_S = 2.0, 2.5
LIMITS = BangBangLimits(A_M_S2, V_M_S)
REST = (0.0, 0.0)


def end_state(profile: Profile1D) -> tuple[float, float]:
    return profile.state_at(profile.total_time_s)


def test_rest_to_rest_long_line_cruises_d_over_v_plus_v_over_a():
    d = 6.0  # > v^2 / a = 3.125 m: the speed limit is reached
    assert minimum_time_s(REST, REST, (d, 0.0), REST, LIMITS) == pytest.approx(d / V_M_S + V_M_S / A_M_S2)


def test_rest_to_rest_short_line_is_two_sqrt_d_over_a():
    d = 1.0  # < v^2 / a: a triangle, never at the speed limit
    assert minimum_time_s(REST, REST, (d, 0.0), REST, LIMITS) == pytest.approx(2.0 * math.sqrt(d / A_M_S2))


def test_diagonal_rest_to_rest_is_the_straight_line_closed_form():
    d = math.hypot(5.8, 3.8)
    t = minimum_time_s((-2.9, -1.9), REST, (2.9, 1.9), REST, LIMITS)
    assert t == pytest.approx(d / V_M_S + V_M_S / A_M_S2, abs=SYNC_TOLERANCE_S)


def test_single_axis_gets_the_whole_budget():
    trajectory = plan((1.0, -1.5), REST, (1.0, 2.5), REST, LIMITS)  # 4 m along y only
    assert trajectory.x.total_time_s == 0.0
    assert trajectory.total_time_s == pytest.approx(4.0 / V_M_S + V_M_S / A_M_S2)


def test_non_zero_end_velocity_single_ramp_and_accelerate_then_brake():
    # From rest to 2 m/s over exactly v^2 / (2a) = 1 m: one ramp, t = v / a.
    profile = Profile1D.solve(0.0, 0.0, 1.0, 2.0, V_M_S, A_M_S2)
    assert profile.total_time_s == pytest.approx(1.0)
    # Over 2 m: accelerate to the peak v_p = sqrt(a d + v1^2 / 2) = sqrt(6), then brake to 2 m/s.
    profile = Profile1D.solve(0.0, 0.0, 2.0, 1.0, V_M_S, A_M_S2)
    peak = math.sqrt(A_M_S2 * 2.0 + 0.5)
    assert profile.total_time_s == pytest.approx(peak / A_M_S2 + (peak - 1.0) / A_M_S2)
    assert end_state(profile) == pytest.approx((2.0, 1.0))


def test_start_velocity_away_from_the_target_brakes_through_zero():
    # 1 m/s away, target 1 m ahead: brake (0.5 s, 0.25 m back), then 1.25 m rest to rest at 2 m/s^2.
    profile = Profile1D.solve(0.0, -1.0, 1.0, 0.0, V_M_S, A_M_S2)
    assert profile.total_time_s == pytest.approx(0.5 + 2.0 * math.sqrt(1.25 / A_M_S2))
    assert end_state(profile) == pytest.approx((1.0, 0.0))


def test_start_speed_above_the_limit_is_braked_to_it_first():
    profile = Profile1D.solve(0.0, 3.5, 20.0, 0.0, V_M_S, A_M_S2)
    assert profile.segments[0].acceleration_m_s2 == -A_M_S2
    assert profile.segments[0].duration_s == pytest.approx((3.5 - V_M_S) / A_M_S2)
    assert end_state(profile) == pytest.approx((20.0, 0.0))


def test_overshooting_start_comes_back():
    # Moving at 2 m/s towards a target only 0.5 m ahead: braking takes 1 m, so it overshoots and returns.
    profile = Profile1D.solve(0.0, 2.0, 0.5, 0.0, V_M_S, A_M_S2)
    assert profile.total_time_s == pytest.approx(1.0 + 2.0 * math.sqrt(0.5 / A_M_S2))
    assert end_state(profile) == pytest.approx((0.5, 0.0))


@pytest.mark.parametrize(
    ("start", "start_v", "target", "target_v"),
    [((0.0, 0.0), REST, (3.0, 1.0), REST), ((0.0, 0.0), (1.0, -2.0), (-1.0, 2.0), REST),
     ((0.5, 0.5), REST, (1.0, 0.3), (1.5, -1.0)), ((-2.0, 1.0), (0.5, 0.5), (2.0, -1.0), (0.0, -2.5))],
)
def test_both_axes_arrive_together_at_the_target_state(start, start_v, target, target_v):
    trajectory = plan(start, start_v, target, target_v, LIMITS)
    assert abs(trajectory.x.total_time_s - trajectory.y.total_time_s) < SYNC_TOLERANCE_S
    times, positions, velocities = trajectory.sample(0.025)
    assert times[0] == 0.0 and times[-1] == pytest.approx(trajectory.total_time_s)
    assert np.allclose(np.diff(times)[:-1], 0.025)
    assert positions[0] == pytest.approx(start) and velocities[0] == pytest.approx(start_v)
    # the early axis drifts on at its end velocity for under 1 ms: under 2.5 mm
    assert positions[-1] == pytest.approx(target, abs=V_M_S * SYNC_TOLERANCE_S)
    assert velocities[-1] == pytest.approx(target_v, abs=1e-9)


def test_sampled_speed_and_acceleration_respect_the_limits_from_rest():
    times, _, velocities = plan(REST, REST, (4.0, -3.0), REST, LIMITS).sample(0.005)
    assert np.hypot(*velocities.T).max() <= V_M_S + 1e-9
    steps = np.diff(velocities, axis=0) / np.diff(times)[:, None]
    assert np.hypot(*steps.T).max() <= A_M_S2 + 1e-6


def test_time_is_monotone_in_distance():
    times = [minimum_time_s(REST, REST, (d, 0.5 * d), REST, LIMITS) for d in np.linspace(0.01, 8.0, 60)]
    assert all(b >= a for a, b in itertools.pairwise(times))


def test_position_slack_keeps_the_ramp_instead_of_looping_back():
    # At 1 m/s, the ramp to 2 m/s takes 0.75 m; the target is 1 cm short of its end. Exactly: back
    # up to v_p = -sqrt(-a d + (v0^2 + v1^2) / 2) and run up again, 2.5 s; with 2 cm slack: the ramp, 0.5 s.
    exact = Profile1D.solve(0.0, 1.0, 0.74, 2.0, V_M_S, A_M_S2)
    slack = Profile1D.solve(0.0, 1.0, 0.74, 2.0, V_M_S, A_M_S2, position_slack_m=0.02)
    peak = -math.sqrt(-A_M_S2 * 0.74 + 2.5)
    assert exact.total_time_s == pytest.approx((1.0 - peak) / A_M_S2 + (2.0 - peak) / A_M_S2)
    assert slack.total_time_s == pytest.approx(0.5)
    assert end_state(slack) == pytest.approx((0.75, 2.0))


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: BangBangLimits(-1.0, 2.5), "max_acceleration_m_s2 must be positive"),
        (lambda: BangBangLimits(2.0, float("nan")), "max_velocity_m_s must be positive"),
        (lambda: plan((float("nan"), 0.0), REST, (1.0, 0.0), REST, LIMITS), "start position must be finite"),
        (lambda: plan(REST, REST, (1.0, 0.0), (3.0, 0.0), LIMITS), "exceeds max_velocity_m_s"),
        (lambda: plan(REST, REST, (1.0, 0.0), REST, LIMITS).sample(0.0), "dt_s must be positive"),
    ],
)
def test_bad_input_raises_a_clear_value_error(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_planning_modules_import_no_gymnasium_or_study():
    sim_dir = Path(__file__).resolve().parents[2] / "sim"
    for name in ("bangbang", "follow", "limits"):
        tree = ast.parse((sim_dir / f"{name}.py").read_text())
        roots = {alias.name.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names}
        roots |= {node.module.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.module}
        assert not roots & {"gymnasium", "gym", "study", "rewards", "torch", "stable_baselines3"}, name


def test_the_searchs_axis_time_is_the_profiles_own_total_to_the_bit():
    # plan() bisects on times alone (no profile built per step); the profile it returns must agree exactly.
    from sim.bangbang import _axis_time_s

    rng = np.random.default_rng(7)
    for _ in range(20000):  # every branch: brake first, slack, below the limit, cruise, an axis given nothing
        s0, s1 = rng.uniform(-3.0, 3.0, 2)
        v0, v1 = rng.uniform(-3.0, 3.0), rng.uniform(-1.7, 1.7)
        v_max, a_max = rng.choice([0.0, 0.7, 2.5]), rng.choice([0.0, 1.1, 2.35])
        slack = rng.choice([0.0, 0.02])
        args = (float(s0), float(v0), float(s1), float(v1), float(v_max), float(a_max), float(slack))
        assert repr(_axis_time_s(*args)) == repr(Profile1D.solve(*args).total_time_s)
    assert repr(_axis_time_s(1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0)) == "0.0"  # the trivial axis: a float, as before


def test_the_element_wise_axis_times_are_the_scalar_ones_to_the_bit():
    # The search on many rows (plan_many, states_at_many) times axes with _axis_times_s; it must be _axis_time_s.
    from sim.bangbang import _axis_time_s, _axis_times_s

    rng = np.random.default_rng(8)
    n = 20000  # every branch: brake first, slack, below the limit, cruise, an axis given nothing, already there
    s0, s1 = rng.uniform(-3.0, 3.0, n), rng.uniform(-3.0, 3.0, n)
    v0, v1 = rng.uniform(-3.0, 3.0, n), rng.uniform(-1.7, 1.7, n)
    v_max, a_max = rng.choice([0.0, 0.7, 2.5], n), rng.choice([0.0, 1.1, 2.35], n)
    s1[:500], v0[:500], v1[:500] = s0[:500], 0.0, 0.0
    s1[500:1000] = s0[500:1000] + 0.5 * (v0[500:1000] + v1[500:1000]) * np.abs(v1[500:1000] - v0[500:1000]) / 2.35
    a_max[500:1000], v_max[500:1000] = 2.35, 2.5  # a single ramp to v1 lands on the target: the slack's branch
    for slack in (0.0, 0.02):
        got = _axis_times_s(s0, v0, s1, v1, v_max, a_max, slack)
        expected = np.array([_axis_time_s(*map(float, row), slack) for row in zip(s0, v0, s1, v1, v_max, a_max)])
        assert got.tobytes() == expected.tobytes(), slack


def test_the_benchs_baseline_search_gives_the_same_plans():
    # python -m study.tools.sim_bench times plan() against the search that built both profiles at every step
    from study.tools.sim_bench import PLAN_LIMITS, plan_building_every_profile

    rng = np.random.default_rng(3)
    for _ in range(300):
        case = (tuple(rng.uniform(-2.8, 2.8, 2)), tuple(rng.uniform(-2.0, 2.0, 2)),
                tuple(rng.uniform(-2.8, 2.8, 2)), tuple(rng.uniform(-1.7, 1.7, 2)))
        assert plan(*case, PLAN_LIMITS) == plan_building_every_profile(*case, PLAN_LIMITS)


def _queries(n: int, seed: int) -> tuple[np.ndarray, ...]:
    """Random moving-target queries with the corner cases the search and the profiles branch on."""
    rng = np.random.default_rng(seed)
    starts, starts_v = rng.uniform(-3.0, 3.0, (n, 2)), rng.uniform(-2.5, 2.5, (n, 2))
    targets, targets_v = rng.uniform(-3.0, 3.0, (n, 2)), rng.uniform(-1.7, 1.7, (n, 2))
    starts[:10, 1], starts_v[:10, 1], targets_v[:10, 1] = targets[:10, 1], 0.0, 0.0  # a line along x
    starts[10:20, 0], starts_v[10:20, 0], targets_v[10:20, 0] = targets[10:20, 0], 0.0, 0.0  # along y
    starts[20:30], starts_v[20:30], targets_v[20:30] = targets[20:30], 0.0, 0.0  # already there
    starts_v[30:40] = (3.5, -3.0)  # faster than the limit: brake first
    targets_v[40:50] = (2.5, 0.0)  # the end speed at the limit
    starts[50:60], starts_v[50:60] = targets[50:60] + 0.01, targets_v[50:60]  # within the slack
    return starts, starts_v, targets, targets_v


def test_plan_time_is_the_plans_total_time_to_the_bit():
    # The time_to_go reward plans every tick for the time alone (plan_time_s); it must be plan()'s own float.
    from sim.bangbang import plan_time_s

    starts, starts_v, targets, targets_v = _queries(3000, 11)
    for slack in (0.0, 0.02):
        for case in zip(*(values.tolist() for values in (starts, starts_v, targets, targets_v))):
            case = tuple(tuple(pair) for pair in case)
            assert repr(plan_time_s(*case, LIMITS, slack)) == repr(plan(*case, LIMITS, slack).total_time_s), case
    with pytest.raises(ValueError, match="start position"):
        plan_time_s((math.nan, 0.0), REST, REST, REST, LIMITS)
    with pytest.raises(ValueError, match="position_slack_m"):
        plan_time_s(REST, REST, (1.0, 0.0), REST, LIMITS, -0.1)


def test_plan_many_gives_plans_trajectories_to_the_bit():
    from sim.bangbang import plan_many

    for slack in (0.0, 0.02):
        rows = _queries(600, seed=11)
        many = plan_many(*rows, LIMITS, position_slack_m=slack)
        for i, trajectory in enumerate(many):
            one = plan(*(tuple(values[i].tolist()) for values in rows), LIMITS, position_slack_m=slack)
            assert repr(trajectory) == repr(one), i  # repr: signed zeros and every digit


def test_states_at_many_reads_each_plan_at_a_time_to_the_bit():
    from sim.bangbang import states_at_many

    rows = _queries(600, seed=12)
    for slack, t_s in itertools.product((0.0, 0.02), (0.025, 0.2, 1.3, 30.0)):
        positions, velocities = states_at_many(*rows, LIMITS, t_s, position_slack_m=slack)
        got = np.column_stack([positions, velocities])
        expected = np.array([plan(*(tuple(values[i]) for values in rows), LIMITS, position_slack_m=slack).state_at(t_s)
                             for i in range(600)])
        expected = expected[:, [0, 1, 2, 3]]
        assert got.tobytes() == expected.tobytes(), (slack, t_s)


def test_the_batched_plans_check_their_input_as_plan_does():
    from sim.bangbang import plan_many, states_at_many

    rows = [np.zeros((3, 2)) for _ in range(4)]
    rows[3][1] = (3.0, 0.0)
    with pytest.raises(ValueError, match="exceeds max_velocity_m_s"):
        plan_many(*rows, LIMITS)
    rows[3][1], rows[0][2] = (0.0, 0.0), (float("nan"), 0.0)
    with pytest.raises(ValueError, match="start position must be finite"):
        states_at_many(*rows, LIMITS, 0.1)
    with pytest.raises(ValueError, match=r"shape \(n, 2\)"):
        plan_many(np.zeros((3, 2)), np.zeros((2, 2)), np.zeros((3, 2)), np.zeros((3, 2)), LIMITS)
    assert plan_many(*(np.zeros((0, 2)) for _ in range(4)), LIMITS) == []
    # At the speed check's threshold, on either side, the batch decides as plan() does (the element-wise test
    # leaves rows near it to plan()'s own check).
    at_limit = LIMITS.max_velocity_m_s * (1.0 + LIMIT_SLACK)
    for speed, valid in ((LIMITS.max_velocity_m_s, True), (at_limit, True), (at_limit * (1.0 + 1e-15), None),
                         (LIMITS.max_velocity_m_s * (1.0 + 2.0 * LIMIT_SLACK), False)):
        rows = [np.zeros((30, 2)) for _ in range(4)]
        rows[3][-1] = (speed, 0.0)
        try:
            plan(*(tuple(values[-1]) for values in rows), LIMITS)
            one_by_one = True
        except ValueError:
            one_by_one = False
        if valid is not None:
            assert one_by_one is valid
        if one_by_one:
            assert len(plan_many(*rows, LIMITS)) == 30 and states_at_many(*rows, LIMITS, 0.1)[0].shape == (30, 2)
        else:
            with pytest.raises(ValueError, match="exceeds max_velocity_m_s"):
                states_at_many(*rows, LIMITS, 0.1)


def _full_bisection_alpha(start_xy, start_v, target_xy, target_v, limits, slack):
    """plan()'s search as it was before it stopped at a settled bracket: always ALPHA_SEARCH_STEPS steps."""
    from sim.bangbang import ALPHA_SEARCH_STEPS, SYNC_TOLERANCE_S, _axis_time_s

    v_max, a_max = limits.max_velocity_m_s, limits.max_acceleration_m_s2

    def times(alpha):
        c, s = math.cos(alpha), math.sin(alpha)
        return (_axis_time_s(start_xy[0], start_v[0], target_xy[0], target_v[0], v_max * c, a_max * c, slack),
                _axis_time_s(start_xy[1], start_v[1], target_xy[1], target_v[1], v_max * s, a_max * s, slack))

    if times(0.0)[1] == 0.0:
        return 0.0
    if times(0.5 * math.pi)[0] == 0.0:
        return 0.5 * math.pi
    low, high, alpha = 0.0, 0.5 * math.pi, 0.25 * math.pi
    x_s, y_s = times(alpha)
    for _ in range(ALPHA_SEARCH_STEPS):
        if abs(x_s - y_s) < SYNC_TOLERANCE_S:
            break
        if x_s > y_s:
            high = alpha
        else:
            low = alpha
        alpha = 0.5 * (low + high)
        x_s, y_s = times(alpha)
    return alpha


def test_a_search_that_stops_at_a_settled_bracket_ends_where_all_its_steps_would():
    """The search stops once the midpoint rounds to an end of its bracket; every alpha is the full bisection's,
    on queries that sync, that converge on a jump of an axis's time and that run towards alpha 0 or pi/2."""
    from sim.bangbang import _search_alphas

    rng = np.random.default_rng(5)
    n = 600
    starts_xy, targets_xy = rng.uniform(-4, 4, (n, 2)), rng.uniform(-4, 4, (n, 2))
    starts_v = rng.uniform(-2.5, 2.5, (n, 2)) * rng.uniform(0, 1, (n, 1))
    targets_v = rng.uniform(-1.7, 1.7, (n, 2))
    starts_v[:100, 1] = 1e-16  # nearly at rest across one axis: the search heads for a tiny alpha
    targets_v[:100, 1] = 0.0
    targets_xy[:100, 1] = starts_xy[:100, 1]
    starts_v[100:200, 0], targets_v[100:200, 0], targets_xy[100:200, 0] = -1e-16, 0.0, starts_xy[100:200, 0]
    limits = BangBangLimits(3.0, 2.5)
    for slack in (0.0, 0.02):
        expected = [_full_bisection_alpha(*rows, limits, slack) for rows in zip(
            starts_xy.tolist(), starts_v.tolist(), targets_xy.tolist(), targets_v.tolist())]
        assert _search_alphas(starts_xy, starts_v, targets_xy, targets_v, limits, slack).tolist() == expected
