"""Headless drawing of a frame: field, robots, ball, target pose and velocity.

Pillow (a dependency of matplotlib) draws into an RGB array; no window, no
display server. Imported lazily by the environment's ``render``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from PIL import Image, ImageDraw

from sim.entities import Frame, Target
from sim.field import Field
from sim.world import BALL_RADIUS_M

GRASS = (30, 110, 45)
LINE = (235, 235, 235)
WALL = (60, 60, 60)
BLUE = (40, 90, 230)
YELLOW = (240, 210, 40)
BALL = (255, 140, 0)
TARGET = (255, 120, 0)
TARGET_ANGLE = (220, 30, 30)
TARGET_VELOCITY = (255, 240, 60)
TRAIL = (250, 60, 250)
CONTROL_TARGET = (170, 170, 255)
VELOCITY_ARROW_S = 0.4  # a velocity arrow is as long as the distance covered in 0.4 s


def draw_frame(
    field: Field,
    frame: Frame,
    target: Target | None = None,
    *,
    robot_radius_m: float = 0.09,
    pixels_per_m: float = 100.0,
    trail: Sequence[tuple[float, float]] = (),
    control_target: Target | None = None,
) -> np.ndarray:
    """Draw ``frame`` on ``field`` and return an (H, W, 3) uint8 array."""
    half_x, half_y = field.wall_half_length_m, field.wall_half_width_m
    width_px = int(round(2 * half_x * pixels_per_m))
    height_px = int(round(2 * half_y * pixels_per_m))

    def px(x: float, y: float) -> tuple[float, float]:
        return (x + half_x) * pixels_per_m, (half_y - y) * pixels_per_m

    def circle(x: float, y: float, radius_m: float, **style: object) -> None:
        cx, cy = px(x, y)
        r = radius_m * pixels_per_m
        draw.ellipse((cx - r, cy - r, cx + r, cy + r), **style)

    def arrow(x: float, y: float, dx: float, dy: float, color: tuple[int, int, int]) -> None:
        if math.hypot(dx, dy) < 1e-6:
            return
        start, end = px(x, y), px(x + dx, y + dy)
        draw.line((start, end), fill=color, width=3)
        heading = math.atan2(start[1] - end[1], start[0] - end[0])
        for side in (-0.4, 0.4):
            tip = (end[0] + 10 * math.cos(heading + side), end[1] + 10 * math.sin(heading + side))
            draw.line((end, tip), fill=color, width=3)

    image = Image.new("RGB", (width_px, height_px), GRASS)
    draw = ImageDraw.Draw(image)
    draw.rectangle((0, 0, width_px - 1, height_px - 1), outline=WALL, width=4)
    hl, hw = field.half_length_m, field.half_width_m
    draw.rectangle((*px(-hl, hw), *px(hl, -hw)), outline=LINE, width=2)
    draw.line((px(0, hw), px(0, -hw)), fill=LINE, width=2)
    circle(0.0, 0.0, 0.5, outline=LINE, width=2)
    for side in (-1.0, 1.0):
        depth_x = side * (hl - field.penalty_depth_m)
        pw = field.penalty_width_m / 2
        box = (px(min(side * hl, depth_x), pw), px(max(side * hl, depth_x), -pw))
        draw.rectangle((*box[0], *box[1]), outline=LINE, width=2)
        gx = side * (hl + field.goal_depth_m)
        gw = field.goal_width_m / 2
        draw.line((px(side * hl, gw), px(gx, gw), px(gx, -gw), px(side * hl, -gw)), fill=WALL, width=4)

    if len(trail) > 1:
        draw.line([px(x, y) for x, y in trail], fill=TRAIL, width=2)
    if control_target is not None:
        circle(control_target.x, control_target.y, 0.04, outline=CONTROL_TARGET, width=2)
    if target is not None:
        circle(target.x, target.y, robot_radius_m, outline=TARGET, width=3)
        length = robot_radius_m * 2.5
        arrow(target.x, target.y, length * math.cos(target.theta), length * math.sin(target.theta), TARGET_ANGLE)
        arrow(target.x, target.y, target.v_x * VELOCITY_ARROW_S, target.v_y * VELOCITY_ARROW_S, TARGET_VELOCITY)

    circle(frame.ball.x, frame.ball.y, max(BALL_RADIUS_M, 0.03), fill=BALL)
    for robot in frame.blue + frame.yellow:
        color = YELLOW if robot.yellow else BLUE
        circle(robot.x, robot.y, robot_radius_m, fill=color, outline=(0, 0, 0), width=1)
        nose = (robot.x + robot_radius_m * math.cos(robot.theta), robot.y + robot_radius_m * math.sin(robot.theta))
        draw.line((px(robot.x, robot.y), px(*nose)), fill=(0, 0, 0), width=3)
    return np.asarray(image, dtype=np.uint8)
