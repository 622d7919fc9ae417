"""Small rigid-body helpers (numpy only). Quaternions are (x, y, z, w) like PyBullet and ROS."""

from __future__ import annotations

import numpy as np


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rpy_to_matrix(rpy) -> np.ndarray:
    """URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    return rot_z(y) @ rot_y(p) @ rot_x(r)


def matrix_to_rpy(m: np.ndarray) -> tuple[float, float, float]:
    """Inverse of `rpy_to_matrix` (pitch in [-pi/2, pi/2])."""
    m = np.asarray(m, dtype=float)
    sy = -m[2, 0]
    pitch = float(np.arcsin(np.clip(sy, -1.0, 1.0)))
    if abs(sy) < 1.0 - 1e-9:
        roll = float(np.arctan2(m[2, 1], m[2, 2]))
        yaw = float(np.arctan2(m[1, 0], m[0, 0]))
    else:  # gimbal lock: put everything in yaw
        roll = 0.0
        yaw = float(np.arctan2(-m[0, 1], m[1, 1]))
    return roll, pitch, yaw


def matrix_to_quaternion(m: np.ndarray) -> np.ndarray:
    """Rotation matrix -> unit quaternion (x, y, z, w), w >= 0."""
    m = np.asarray(m, dtype=float)
    tr = np.trace(m)
    if tr > 0.0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4, (m[1, 0] - m[0, 1]) / s]
    q = np.asarray(q)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def quaternion_to_matrix(q) -> np.ndarray:
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def quaternion_angle(q1, q2) -> float:
    """Rotation angle [rad] between two orientations."""
    d = abs(float(np.dot(np.asarray(q1, float), np.asarray(q2, float))))
    d /= np.linalg.norm(q1) * np.linalg.norm(q2)
    return 2.0 * float(np.arccos(np.clip(d, -1.0, 1.0)))


def frame_from_axes(z_axis, x_hint) -> np.ndarray:
    """Right-handed rotation whose z is `z_axis` and whose x is `x_hint` made orthogonal."""
    z = np.asarray(z_axis, dtype=float)
    z = z / np.linalg.norm(z)
    x = np.asarray(x_hint, dtype=float)
    x = x - np.dot(x, z) * z
    n = np.linalg.norm(x)
    if n < 1e-9:
        raise ValueError("x_hint is parallel to z_axis")
    x /= n
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def look_at_optical(position, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Optical frame (REP 103: z forward, x right, y down) looking from `position` at `target`.

    Returns the 3x3 rotation world <- optical."""
    z = np.asarray(target, float) - np.asarray(position, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, float))  # right = forward x up
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("camera looks along the up vector")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)  # down
    return np.column_stack([x, y, z])


# Body frame (REP 103: x forward, y left, z up) -> optical frame, the usual URDF joint rpy.
OPTICAL_RPY_IN_BODY = (-np.pi / 2, 0.0, -np.pi / 2)


def box_inertia(mass: float, size) -> tuple[float, float, float]:
    """Principal moments [kg m^2] of a solid box with full edge lengths `size` (x, y, z)."""
    x, y, z = size
    return (mass * (y * y + z * z) / 12, mass * (x * x + z * z) / 12, mass * (x * x + y * y) / 12)


def cylinder_inertia(mass: float, radius: float, length: float) -> tuple[float, float, float]:
    """Principal moments of a solid cylinder whose axis is z."""
    ixx = mass * (3 * radius * radius + length * length) / 12
    return (ixx, ixx, mass * radius * radius / 2)


def sphere_inertia(mass: float, radius: float) -> tuple[float, float, float]:
    i = 2 * mass * radius * radius / 5
    return (i, i, i)


def rotation_error(q_target, q_current) -> np.ndarray:
    """Axis-angle vector [rad] (world frame) rotating `q_current` onto `q_target`."""
    r = quaternion_to_matrix(q_target) @ quaternion_to_matrix(q_current).T
    angle = float(np.arccos(np.clip((np.trace(r) - 1.0) / 2.0, -1.0, 1.0)))
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    n = np.linalg.norm(axis)
    if angle < 1e-9:
        return np.zeros(3)
    if n < 1e-9:  # angle ~ pi: axis from the symmetric part
        w, v = np.linalg.eigh((r + np.eye(3)) / 2.0)
        return v[:, -1] * angle
    return axis / n * angle
