"""Hand-computed rewards and terminations on constructed frames.

Defaults: MAX_POSITION 3.8 m (so 2 MAX_POSITION = 7.6 m), MAX_VELOCITY 2.5 m/s,
tolerances 0.10 m, 7.5 degrees (0.1309 rad), 0.20 m/s, a_ar 0.05 m, all K = 1.
Moving 0.076 m closer is therefore worth exactly 0.01.
"""

import math

import pytest

import rewards
from sim.entities import Ball, Frame, Robot, Target

AT_ORIGIN = Target(0.0, 0.0, 0.0)
CLOSER = 0.076 / 7.6  # 0.01


def frame(x, theta=0.0, v_x=0.0, v_y=0.0, y=0.0):
    return Frame(0.0, Ball(1.0, 1.0), (Robot(0, False, x, y, theta, v_x, v_y),))


def reward(name, previous, current, target=AT_ORIGIN, **params):
    return rewards.get(name, params)(previous, current, target)


def check(result, total, terminated, **terms):
    assert result.reward == pytest.approx(total, abs=1e-12)
    assert result.terminated is terminated
    expected = {"distance": 0.0, "angle": 0.0, "velocity": 0.0, "terminal": 0.0, **terms}
    assert dict(result.terms) == pytest.approx(expected, abs=1e-12)
    assert sum(result.terms.values()) == pytest.approx(result.reward, abs=1e-12)


# ----------------------------------------------------------------- initial
def test_initial_moving_closer_away_and_still():
    check(reward("initial", frame(1.0), frame(0.924)), CLOSER, False, distance=CLOSER)
    check(reward("initial", frame(0.924), frame(1.0)), -CLOSER, False, distance=-CLOSER)
    check(reward("initial", frame(1.0), frame(1.0)), 0.0, False)


def test_initial_inside_distance_tolerance_is_terminal_and_paid_zero():
    check(reward("initial", frame(0.2), frame(0.05)), 0.0, True)
    check(reward("initial", frame(0.2), frame(0.1)), 0.0, True)  # the tolerance itself counts


def test_initial_ignores_angle_and_velocity():
    check(reward("initial", frame(1.0, theta=2.0), frame(0.924, theta=0.1, v_x=2.0)), CLOSER, False, distance=CLOSER)


def test_initial_weight_scales_the_distance_term():
    check(reward("initial", frame(1.0), frame(0.924), k_distance=3.0), 3 * CLOSER, False, distance=3 * CLOSER)


# ----------------------------------------------------- angle_adjust_radius
def test_angle_adjust_radius_outside_a_ar_pays_no_angle():
    check(reward("angle_adjust_radius", frame(1.0, 0.5), frame(0.924, 0.3)), CLOSER, False, distance=CLOSER)


def test_angle_adjust_radius_inside_a_ar_pays_angle_correction():
    result = reward("angle_adjust_radius", frame(0.06, 0.5), frame(0.04, 0.3))
    distance, angle = 0.02 / 7.6, 0.2 / math.pi
    check(result, distance + angle, False, distance=distance, angle=angle)  # 0.3 rad > 7.5 degrees


def test_angle_adjust_radius_terminal_needs_distance_and_angle():
    check(reward("angle_adjust_radius", frame(0.04, 0.3), frame(0.04, 0.1)), 0.2 / math.pi, True, angle=0.2 / math.pi)
    assert not reward("angle_adjust_radius", frame(0.04, 0.3), frame(0.04, 0.2)).terminated
    assert not reward("angle_adjust_radius", frame(0.3), frame(0.2, 0.0)).terminated


def test_angle_adjust_radius_angle_wraps_around_pi():
    target = Target(0.0, 0.0, math.pi)
    result = reward("angle_adjust_radius", frame(0.03, -math.pi + 0.3), frame(0.03, math.pi - 0.2), target)
    check(result, 0.1 / math.pi, False, angle=0.1 / math.pi)  # errors 0.3 then 0.2 rad, across the seam


# --------------------------------------------------------------- angle_none
def test_angle_none_pays_distance_only():
    check(reward("angle_none", frame(1.0, 0.5), frame(0.924, 0.3)), CLOSER, False, distance=CLOSER)
    check(reward("angle_none", frame(0.924), frame(1.0)), -CLOSER, False, distance=-CLOSER)
    check(reward("angle_none", frame(1.0), frame(1.0)), 0.0, False)


def test_angle_none_angle_gates_the_end():
    assert not reward("angle_none", frame(0.1), frame(0.05, 0.5)).terminated
    check(reward("angle_none", frame(0.05, 0.5), frame(0.05, 0.1)), 0.0, True)


# ---------------------------------------------------------- angle_full_path
def test_angle_full_path_pays_angle_along_the_whole_path():
    check(
        reward("angle_full_path", frame(1.0, 0.5), frame(0.924, 0.3)),
        CLOSER + 0.2 / math.pi, False, distance=CLOSER, angle=0.2 / math.pi,
    )
    check(
        reward("angle_full_path", frame(1.0, 0.3), frame(1.0, 0.5)),
        -0.2 / math.pi, False, angle=-0.2 / math.pi,
    )


def test_angle_full_path_wraps_around_pi_and_terminates_in_both_tolerances():
    target = Target(0.0, 0.0, math.pi)
    check(
        reward("angle_full_path", frame(2.0, -math.pi + 0.3), frame(2.0, math.pi - 0.1), target),
        0.2 / math.pi, False, angle=0.2 / math.pi,
    )
    result = reward("angle_full_path", frame(0.12, math.pi - 0.3), frame(0.044, -math.pi + 0.1), target)
    check(result, CLOSER + 0.2 / math.pi, True, distance=CLOSER, angle=0.2 / math.pi)


# ------------------------------------------------------- velocity_tolerance
def test_velocity_tolerance_pays_distance_and_ignores_angle():
    check(reward("velocity_tolerance", frame(1.0, v_x=2.0), frame(0.924, v_x=0.5)), CLOSER, False, distance=CLOSER)
    check(reward("velocity_tolerance", frame(0.05, theta=2.0), frame(0.05, theta=2.0, v_x=0.1)), 0.0, True)


def test_velocity_tolerance_needs_the_velocity():
    assert not reward("velocity_tolerance", frame(0.1), frame(0.05, v_x=0.5)).terminated
    moving_target = Target(0.0, 0.0, 0.0, 1.0, 0.0)
    assert reward("velocity_tolerance", frame(0.1), frame(0.05, v_x=0.9, v_y=0.1), moving_target).terminated
    assert not reward("velocity_tolerance", frame(0.1), frame(0.05), moving_target).terminated


# ---------------------------------------------------------- velocity_reward
def test_velocity_reward_outside_distance_tolerance_pays_distance_only():
    check(reward("velocity_reward", frame(1.0, v_x=1.0), frame(0.924, v_x=0.5)), CLOSER, False, distance=CLOSER)


def test_velocity_reward_inside_distance_tolerance_pays_velocity_progress():
    check(reward("velocity_reward", frame(0.08, v_x=1.0), frame(0.06, v_x=0.5)), 0.2, False, velocity=0.2)
    check(reward("velocity_reward", frame(0.08, v_x=1.0), frame(0.06, v_x=0.1)), 0.36, True, velocity=0.36)
    check(reward("velocity_reward", frame(0.06, v_x=0.5), frame(0.06, v_x=1.0)), -0.2, False, velocity=-0.2)


# -------------------------------------------------------- velocity_terminal
def test_velocity_terminal_penalises_velocity_error_on_the_terminal_step_only():
    check(reward("velocity_terminal", frame(1.0, v_x=2.0), frame(0.924, v_x=2.0)), CLOSER, False, distance=CLOSER)
    result = reward("velocity_terminal", frame(0.15, v_x=1.5), frame(0.074, v_x=1.5))
    check(result, CLOSER - 1.5, True, distance=CLOSER, terminal=-1.5)
    result = reward("velocity_terminal", frame(0.15, v_x=1.5), frame(0.074, v_x=1.5), terminal_velocity_penalty=2.0)
    check(result, CLOSER - 3.0, True, distance=CLOSER, terminal=-3.0)


def test_velocity_terminal_ends_within_distance_tolerance_whatever_the_velocity_or_angle():
    assert reward("velocity_terminal", frame(0.2), frame(0.09, theta=3.0, v_x=2.5)).terminated
    check(reward("velocity_terminal", frame(0.2), frame(0.09)), 0.11 / 7.6, True, distance=0.11 / 7.6)


# -------------------------------------------------------------------- final
def test_final_branch_outside_distance_tolerance_pays_distance_and_angle():
    result = reward("final", frame(1.0, 0.5, v_x=2.0), frame(0.924, 0.3, v_x=0.0))
    check(result, CLOSER + 0.2 / math.pi, False, distance=CLOSER, angle=0.2 / math.pi)
    assert not reward("final", frame(0.2), frame(0.15)).terminated  # angle and velocity right, too far


def test_final_branch_inside_distance_velocity_off_pays_angle_and_velocity():
    result = reward("final", frame(0.08, 0.5, v_x=1.0), frame(0.06, 0.3, v_x=0.5))
    check(result, 0.2 / math.pi + 0.2, False, angle=0.2 / math.pi, velocity=0.2)
    assert not reward("final", frame(0.06, v_x=1.0), frame(0.06, v_x=0.5)).terminated  # angle right, too fast


def test_final_branch_inside_distance_and_velocity_pays_angle_and_ends_on_the_angle():
    result = reward("final", frame(0.06, 0.5, v_x=0.1), frame(0.05, 0.3, v_x=0.1))
    check(result, 0.2 / math.pi, False, angle=0.2 / math.pi)
    result = reward("final", frame(0.06, 0.3, v_x=0.1), frame(0.05, 0.1, v_x=0.1))
    check(result, 0.2 / math.pi, True, angle=0.2 / math.pi)


def test_final_angle_wraps_around_pi():
    target = Target(0.0, 0.0, -math.pi + 0.05)
    result = reward("final", frame(0.05, math.pi - 0.25), frame(0.05, math.pi - 0.05), target)
    check(result, 0.2 / math.pi, True, angle=0.2 / math.pi)


def test_final_moving_target_velocity():
    target = Target(0.0, 0.0, 0.0, 1.0, 1.0)
    result = reward("final", frame(0.05, v_x=1.0, v_y=0.0), frame(0.05, v_x=1.0, v_y=0.9), target)
    # Velocity error falls from 1.0 to 0.1 m/s: branch 1, which pays only the (unchanged) angle.
    check(result, 0.0, True)


@pytest.mark.parametrize("name", rewards.THESIS_VARIANTS)
def test_standing_still_far_away_pays_nothing_and_continues(name):
    check(reward(name, frame(2.0, 0.4, v_x=0.0), frame(2.0, 0.4, v_x=0.0)), 0.0, False)


# ------------------------------------------------------ potential shaping
@pytest.mark.parametrize("name", ["initial", "angle_full_path", "velocity_reward", "final"])
def test_a_progress_discount_of_one_is_the_plain_difference_bit_for_bit(name):
    previous, current = frame(1.0, 0.5, v_x=2.0), frame(0.924, 0.3, v_x=0.5)
    assert reward(name, previous, current, progress_discount=1.0) == reward(name, previous, current)


def test_a_progress_discount_makes_each_progress_term_a_discounted_potential_difference():
    gamma = 0.9
    previous, current = frame(1.0, 0.5, v_x=2.0), frame(0.924, 0.3, v_x=0.0)
    # Phi = -K * error / scale: gamma * Phi(s') - Phi(s) = (last - gamma * now) / scale
    distance, angle = (1.0 - gamma * 0.924) / 7.6, (0.5 - gamma * 0.3) / math.pi
    check(reward("final", previous, current, progress_discount=gamma), distance + angle, False,
          distance=distance, angle=angle)
    inside = reward("final", frame(0.08, 0.5, v_x=1.0), frame(0.06, 0.3, v_x=0.5), progress_discount=gamma)
    check(inside, (0.5 - gamma * 0.3) / math.pi + (1.0 - gamma * 0.5) / 2.5, False,
          angle=(0.5 - gamma * 0.3) / math.pi, velocity=(1.0 - gamma * 0.5) / 2.5)
    # Standing still far away now pays for the distance: shaping alone no longer rewards nearing sooner
    assert reward("initial", frame(2.0), frame(2.0), progress_discount=gamma).reward == pytest.approx(0.1 * 2.0 / 7.6)


def test_a_progress_discount_above_one_is_refused():
    from rewards.params import RewardParamsError

    with pytest.raises(RewardParamsError, match="progress_discount"):
        rewards.get("final", {"progress_discount": 1.01})
