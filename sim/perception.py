"""What a planner perceives of a frame: an SSL-Vision-like noise model.

The study's evaluation puts every planner that reads the robot's state, learned
or not, through the same perception: the learned policies' observation, the
off-field control (thesis Algorithm 1) inside the environment, the no-RL
baseline and the bang-bang followers all see ``VisionNoise``'s frame, while
rewards and completion are judged on the true one.

The model, per body and per perceived frame (every 25 ms control tick):

* position: the true one plus Gaussian noise of ``position_m`` per axis
  (SSL-Vision's blob centres: about 2 mm on a calibrated field);
* heading: the true one plus Gaussian noise of ``angle_rad``;
* velocity and angular velocity as a vision tracker estimates them, the
  finite difference of two noisy fixes ``velocity_window_s`` apart: the
  true velocity plus ``(n_now - n_then) / window``, where ``n_now`` is this
  frame's position (heading) noise and ``n_then`` an independent draw of the
  same size. Its standard deviation is ``sqrt(2) * position_m / window``:
  0.057 m/s and 0.14 rad/s for 2 mm, 0.005 rad and a 50 ms window. The
  estimate has the noise of a finite difference but not its lag, so it is
  the same for a planner that looks every tick and one that looks every
  fourth.

Draws come only from the generator handed in, so the same seed gives the same
noise; the study gives it a stream of its own, apart from the environment's
``np_random`` that draws starts and targets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.entities import Ball, Frame


@dataclass
class VisionNoise:
    """Noisy perception of a frame; call it with the true frame, get the perceived one."""

    rng: np.random.Generator
    position_m: float
    """Standard deviation of each perceived position coordinate."""
    angle_rad: float
    """Standard deviation of each perceived heading."""
    velocity_window_s: float
    """Time between the two fixes the velocity estimate differences."""

    def __post_init__(self) -> None:
        for label in ("position_m", "angle_rad"):
            value = getattr(self, label)
            if not (value >= 0.0 and math.isfinite(value)):
                raise ValueError(f"VisionNoise.{label} must be non-negative and finite, got {value!r}")
        if not (self.velocity_window_s > 0.0 and math.isfinite(self.velocity_window_s)):
            raise ValueError(f"VisionNoise.velocity_window_s must be positive and finite, got {self.velocity_window_s!r}")

    @property
    def velocity_sigma_m_s(self) -> float:
        """Standard deviation of each perceived velocity coordinate."""
        return math.sqrt(2.0) * self.position_m / self.velocity_window_s

    @property
    def angular_velocity_sigma_rad_s(self) -> float:
        """Standard deviation of the perceived angular velocity."""
        return math.sqrt(2.0) * self.angle_rad / self.velocity_window_s

    def __call__(self, frame: Frame) -> Frame:
        robots = frame.blue + frame.yellow
        # One draw per body: x, y, heading now and the same three "then", for the finite difference.
        p, a, w = self.position_m, self.angle_rad, self.velocity_window_s
        robot_noise = self.rng.normal(0.0, 1.0, size=(len(robots), 6))
        ball_noise = self.rng.normal(0.0, 1.0, size=4)
        perceived = []
        for robot, (nx, ny, nt, mx, my, mt) in zip(robots, robot_noise.tolist(), strict=True):
            theta = math.remainder(robot.theta + a * nt, 2.0 * math.pi)
            perceived.append(robot._replace(
                x=robot.x + p * nx, y=robot.y + p * ny, theta=theta,
                v_x=robot.v_x + p * (nx - mx) / w, v_y=robot.v_y + p * (ny - my) / w,
                v_theta=robot.v_theta + a * (nt - mt) / w,
            ))
        nx, ny, mx, my = ball_noise.tolist()
        ball = frame.ball
        seen_ball = Ball(ball.x + p * nx, ball.y + p * ny, ball.v_x + p * (nx - mx) / w, ball.v_y + p * (ny - my) / w)
        n_blue = len(frame.blue)
        return frame._replace(ball=seen_ball, blue=tuple(perceived[:n_blue]), yellow=tuple(perceived[n_blue:]))
