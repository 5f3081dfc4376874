"""Angle and vector helpers: the one place angles are wrapped and differenced."""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi


def wrap_angle(angle_rad: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    wrapped = math.fmod(angle_rad + math.pi, TWO_PI)
    if wrapped <= 0.0:
        wrapped += TWO_PI
    return wrapped - math.pi


def smallest_angle_diff(from_rad: float, to_rad: float) -> float:
    """Signed smallest rotation taking ``from_rad`` to ``to_rad``, in (-pi, pi]."""
    return wrap_angle(to_rad - from_rad)


def smallest_angle_diffs(from_rad: np.ndarray, to_rad: np.ndarray) -> np.ndarray:
    """``smallest_angle_diff`` element-wise, bit for bit (``np.fmod`` is exact, as ``math.fmod`` is)."""
    wrapped = np.fmod((np.asarray(to_rad, dtype=float) - np.asarray(from_rad, dtype=float)) + math.pi, TWO_PI)
    return np.where(wrapped <= 0.0, wrapped + TWO_PI, wrapped) - math.pi


def field_to_robot(v_x: float, v_y: float, theta_rad: float) -> tuple[float, float]:
    """Rotate a field-frame vector into the frame of a robot facing ``theta_rad``."""
    cos_t = math.cos(theta_rad)
    sin_t = math.sin(theta_rad)
    return cos_t * v_x + sin_t * v_y, -sin_t * v_x + cos_t * v_y


def robot_to_field(v_x: float, v_y: float, theta_rad: float) -> tuple[float, float]:
    """Rotate a robot-frame vector into the field frame."""
    cos_t = math.cos(theta_rad)
    sin_t = math.sin(theta_rad)
    return cos_t * v_x - sin_t * v_y, sin_t * v_x + cos_t * v_y
