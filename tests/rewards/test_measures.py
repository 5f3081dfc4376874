"""rewards.measures: each frame's errors, measured once when a design asks for them again."""

import math

from rewards import measures
from rewards.measures import errors
from sim.arrival import arrival_errors
from sim.entities import Ball, Frame, Robot, Target


def _frame(x: float, v_x: float = 0.0) -> Frame:
    return Frame(0.0, Ball(0.0, 0.0), (Robot(0, False, x, 0.5, 0.2, v_x, 0.1, 0.0),))


def test_errors_are_the_arrival_errors_of_the_controlled_robot():
    frame, target = _frame(-1.0, 0.4), Target(1.0, -0.5, 3.0)
    assert tuple(errors(frame, target)) == tuple(arrival_errors(frame.blue[0], target))
    assert errors(frame, target).distance_m == math.hypot(2.0, -1.0)


def test_the_last_two_frames_are_measured_once_and_an_equal_copy_or_another_target_is_measured_afresh(monkeypatch):
    calls = []
    monkeypatch.setattr(measures, "arrival_errors", lambda robot, target: calls.append(robot) or (robot.x, 0.0, 0.0))
    first, second, third, target = _frame(1.0), _frame(2.0), _frame(3.0), Target(0.0, 0.0, 0.0)
    for previous, current in ((first, second), (second, third)):  # a design's two calls per tick
        errors(previous, target), errors(current, target)
    assert [robot.x for robot in calls] == [1.0, 2.0, 3.0]
    assert errors(third, target).distance_m == 3.0 and len(calls) == 3
    errors(_frame(3.0), target)  # an equal frame, another object: measured (identity, not equality, is kept)
    errors(third, Target(0.0, 0.0, 0.0))  # another target object
    assert len(calls) == 5
