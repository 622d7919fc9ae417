"""Arm kinematics of the cell without the simulator: forward and inverse kinematics of the palm.

`ArmKinematics` loads the arm URDF (the generated text of `cell.urdf.cell_urdf`, or a file such
as urdf/cell.urdf) into its own PyBullet DIRECT client that never steps physics, and uses
PyBullet only as a kinematics library (link frames, Jacobians). A hardware motion controller
uses it exactly like the simulator does; `SimCell.inverse_kinematics` delegates to it, so
there is one IK implementation.

Units: metres, radians; quaternions (x, y, z, w). The tip frame is `palm_center` by default
(+z out of the palm, +x towards the fingertips); positions are in the URDF base frame (the
world frame of the cell).
"""

from __future__ import annotations

import math
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p

from affordance_ros.core.cell.config import SimCellConfig
from affordance_ros.core.cell.geometry import quaternion_angle, rotation_error
from affordance_ros.core.cell.hand import ARM_JOINT_NAMES, PALM_FRAME
from affordance_ros.core.cell.pybullet_client import PyBulletClientOwner
from affordance_ros.core.cell.urdf import cell_urdf

__all__ = ["ArmKinematics", "IKResult"]


def _frames(positions: np.ndarray, quaternions: np.ndarray) -> np.ndarray:
    """(N, 4, 4) homogeneous matrices of N poses: positions (N, 3), quaternions xyzw (N, 4)."""
    x, y, z, w = quaternions.T
    t = np.zeros((len(positions), 4, 4))
    t[:, 0, 0] = 1 - 2 * (y * y + z * z)
    t[:, 0, 1] = 2 * (x * y - z * w)
    t[:, 0, 2] = 2 * (x * z + y * w)
    t[:, 1, 0] = 2 * (x * y + z * w)
    t[:, 1, 1] = 1 - 2 * (x * x + z * z)
    t[:, 1, 2] = 2 * (y * z - x * w)
    t[:, 2, 0] = 2 * (x * z - y * w)
    t[:, 2, 1] = 2 * (y * z + x * w)
    t[:, 2, 2] = 1 - 2 * (x * x + y * y)
    t[:, :3, 3] = positions
    t[:, 3, 3] = 1.0
    return t


@dataclass(frozen=True)
class IKResult:
    """Outcome of one IK query: joint angles and the residual errors of the tip frame."""

    positions: np.ndarray  # (7,) [rad] arm joint angles, within the limits
    position_error: float  # [m]
    orientation_error: float  # [rad] (0 if no orientation was asked)

    def ok(self, position_tolerance: float = 0.01, orientation_tolerance: float = 0.05) -> bool:
        return (self.position_error <= position_tolerance
                and self.orientation_error <= orientation_tolerance)


class ArmKinematics(PyBulletClientOwner):
    """Kinematic model of the 7 arm joints up to a tip frame (default `palm_center`).

    Args:
        urdf: URDF text (starting with '<') or a path to a URDF file.
        joint_names: the chain's actuated joints, base to tip (other joints stay at 0).
        tip_link: link whose frame FK reports and IK places.
        rest_pose: null-space target of the IK and its first restart (default: all zeros).
        rng: generator for random IK restarts (default: seeded with 0, deterministic).
        orientation_weight: [m/rad] weight of orientation against position errors in IK.
    """

    def __init__(self, urdf: str | Path, joint_names: Sequence[str] = ARM_JOINT_NAMES,
                 tip_link: str = PALM_FRAME, rest_pose: Sequence[float] | None = None,
                 rng: np.random.Generator | None = None, orientation_weight: float = 0.3):
        self.joint_names: tuple[str, ...] = tuple(joint_names)
        self.tip_link = tip_link
        self.orientation_weight = float(orientation_weight)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self._tmpdir = None
        text = str(urdf)
        if text.lstrip().startswith("<"):
            self._tmpdir = tempfile.mkdtemp(prefix="affordance_kin_")
            path = Path(self._tmpdir) / "arm.urdf"
            path.write_text(text)
        else:
            path = Path(urdf)
            if not path.is_file():
                raise FileNotFoundError(f"URDF not found: {path}")
        c = self._connect()
        self.robot = p.loadURDF(str(path), useFixedBase=True, physicsClientId=c)
        if self._tmpdir is not None:
            shutil.rmtree(self._tmpdir, ignore_errors=True)
            self._tmpdir = None

        self._link_index: dict[str, int] = {"base_link": -1}
        joint_index: dict[str, int] = {}
        limits: dict[str, tuple[float, float, float]] = {}
        self._movable: list[int] = []  # PyBullet DoF order (what IK/Jacobian arrays index)
        for j in range(p.getNumJoints(self.robot, physicsClientId=c)):
            info = p.getJointInfo(self.robot, j, physicsClientId=c)
            name, link = info[1].decode(), info[12].decode()
            self._link_index[link] = j
            if info[2] != p.JOINT_FIXED:
                joint_index[name] = j
                self._movable.append(j)
                limits[name] = (info[8], info[9], info[11])
        missing = [n for n in self.joint_names if n not in joint_index]
        if missing:
            raise ValueError(f"URDF lacks joints {missing}")
        if tip_link not in self._link_index:
            raise ValueError(f"URDF lacks link {tip_link!r}")
        self._joints = [joint_index[n] for n in self.joint_names]
        self._all_joints = joint_index  # every movable joint (arm and hand), by name
        self._tip = self._link_index[tip_link]
        self.lower = np.array([limits[n][0] for n in self.joint_names])
        self.upper = np.array([limits[n][1] for n in self.joint_names])
        self.velocity_limits = np.array([limits[n][2] for n in self.joint_names])
        n = len(self.joint_names)
        self.rest_pose = (np.zeros(n) if rest_pose is None
                          else np.clip(np.asarray(rest_pose, float), self.lower, self.upper))
        if self.rest_pose.shape != (n,):
            raise ValueError(f"rest_pose needs {n} values")
        dof_pos = {j: k for k, j in enumerate(self._movable)}
        self._dofs = [dof_pos[j] for j in self._joints]
        name_of = {j: n for n, j in joint_index.items()}
        all_lo = [limits[name_of[j]][0] for j in self._movable]
        all_hi = [limits[name_of[j]][1] for j in self._movable]
        rest_full = [0.0] * len(self._movable)
        for k, d in enumerate(self._dofs):
            rest_full[d] = float(self.rest_pose[k])
        self._pb_ik = dict(lowerLimits=all_lo, upperLimits=all_hi,
                           jointRanges=[u - lo for lo, u in zip(all_lo, all_hi)],
                           restPoses=rest_full)
        self._q_cache: np.ndarray | None = None
        self._frame_links: list[str] | None = None  # link_frames' link order (lazy)

    @classmethod
    def from_sim_config(cls, config=None, **kwargs) -> ArmKinematics:
        """Kinematics of the generated cell URDF for a SimCellConfig (default: defaults);
        rest_pose defaults to the config's arm rest pose."""

        config = config or SimCellConfig()
        kwargs.setdefault("rest_pose", config.arm.rest_pose)
        return cls(cell_urdf(config), **kwargs)

    def reset_state(self, rng: np.random.Generator | None = None) -> None:
        """Back to the state of a newly loaded model: every movable joint at 0 (PyBullet's IK
        starts from the model's current joint state), restarts drawn from `rng` (default:
        seeded with 0). A model shared by consecutive owners then answers each of them as a
        fresh one would."""
        c = self.client
        for j in self._movable:
            p.resetJointState(self.robot, j, 0.0, 0.0, physicsClientId=c)
        self._q_cache = None
        self.rng = rng if rng is not None else np.random.default_rng(0)

    # ------------------------------------------------------------------ queries
    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    @property
    def movable_joint_names(self) -> tuple[str, ...]:
        """Every non-fixed joint of the URDF (the chain's and others, e.g. the hand's)."""
        return tuple(self._all_joints)

    @property
    def link_names(self) -> tuple[str, ...]:
        return tuple(self._link_index)

    def within_limits(self, q: Sequence[float], tol: float = 1e-9) -> bool:
        q = np.asarray(q, float)
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

    def clip(self, q: Sequence[float]) -> np.ndarray:
        return np.clip(np.asarray(q, float), self.lower, self.upper)

    def _set(self, q) -> None:
        q = np.asarray(q, float).reshape(-1)
        if q.shape != (self.num_joints,):
            raise ValueError(f"expected {self.num_joints} joint angles, got {q.size}")
        if self._q_cache is not None and np.array_equal(q, self._q_cache):
            return
        for j, qj in zip(self._joints, q):
            p.resetJointState(self.robot, j, float(qj), physicsClientId=self.client)
        self._q_cache = q.copy()

    def forward_kinematics(self, q: Sequence[float],
                           link: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Pose (position [m], quaternion xyzw) of `link` (default: the tip) for arm angles q."""
        self._set(q)
        name = self.tip_link if link is None else link
        if name not in self._link_index:
            raise ValueError(f"unknown link {name!r}")
        li = self._link_index[name]
        if li < 0:
            return self._base_pose()
        s = p.getLinkState(self.robot, li, computeForwardKinematics=1,
                           physicsClientId=self.client)
        return np.array(s[4]), np.array(s[5])

    def link_frames(self, positions: Mapping[str, float]) -> dict[str, np.ndarray]:
        """4x4 frames (URDF base frame <- link frame) of every link, for joint positions [rad]
        given by name: the arm's and any other movable joint of the URDF (the hand's). Joints
        not given keep the model's last value (initially 0); unknown names raise ValueError."""
        unknown = [n for n in positions if n not in self._all_joints]
        if unknown:
            raise ValueError(f"URDF lacks joints {unknown}")
        c = self.client
        if positions:
            names = list(positions)
            p.resetJointStatesMultiDof(self.robot, [self._all_joints[n] for n in names],
                                       targetValues=[[float(positions[n])] for n in names],
                                       physicsClientId=c)
            self._q_cache = None  # the arm may have moved: _set must reset it next time
        if self._frame_links is None:
            self._frame_links = [n for n in self._link_index if self._link_index[n] >= 0]
            self._frame_indices = [self._link_index[n] for n in self._frame_links]
            self._root_link = p.getBodyInfo(self.robot, physicsClientId=c)[0].decode()
            self._base_frame = _frames(*(np.array([v]) for v in self._base_pose()))[0]
        states = p.getLinkStates(self.robot, self._frame_indices, computeForwardKinematics=1,
                                 physicsClientId=c)
        frames = _frames(np.array([s[4] for s in states]), np.array([s[5] for s in states]))
        out = dict(zip(self._frame_links, frames))
        out[self._root_link] = self._base_frame.copy()
        return out

    def _base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """PyBullet reports the base's inertial frame; undo its local offset."""
        com = p.getBasePositionAndOrientation(self.robot, physicsClientId=self.client)
        info = p.getDynamicsInfo(self.robot, -1, physicsClientId=self.client)
        inv = p.invertTransform(info[3], info[4])
        pos, orn = p.multiplyTransforms(com[0], com[1], inv[0], inv[1])
        return np.array(pos), np.array(orn)

    def jacobian(self, q: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """(linear (3, 7) [m/rad], angular (3, 7)) Jacobian of the tip frame origin at q."""
        self._set(q)
        full = [0.0] * len(self._movable)
        for k, d in enumerate(self._dofs):
            full[d] = float(q[k])
        zeros = [0.0] * len(self._movable)
        jl, ja = p.calculateJacobian(self.robot, self._tip, [0, 0, 0], full, zeros, zeros,
                                     physicsClientId=self.client)
        return np.asarray(jl)[:, self._dofs], np.asarray(ja)[:, self._dofs]

    def tip_velocity(self, q: Sequence[float], qdot: Sequence[float]) -> np.ndarray:
        """Linear velocity [m/s] of the tip frame for joint velocities qdot [rad/s]."""
        jl, _ = self.jacobian(q)
        return jl @ np.asarray(qdot, float)

    def pose_error(self, q: Sequence[float], target_position: Sequence[float],
                   target_orientation: Sequence[float] | None = None) -> tuple[float, float]:
        """(position error [m], orientation error [rad]) of the tip for arm angles q."""
        pos, orn = self.forward_kinematics(q)
        pe = float(np.linalg.norm(np.asarray(target_position, float) - pos))
        oe = 0.0 if target_orientation is None else quaternion_angle(orn, target_orientation)
        return pe, oe

    # ------------------------------------------------------------------ inverse kinematics
    def _errors(self, q, tp, to):
        pos, orn = self.forward_kinematics(q)
        perr = tp - pos
        oerr = np.zeros(3) if to is None else rotation_error(to, orn)
        return perr, oerr

    def _dls_refine(self, q, tp, to, iters: int, ptol: float, otol: float) -> np.ndarray:
        """Damped least squares on PyBullet's Jacobian with clamped limits and a null-space
        pull to the rest pose (PyBullet's own IK ignores limits or stops millimetres short)."""
        w_rot = self.orientation_weight
        lo, hi = self.lower, self.upper
        for _ in range(iters):
            perr, oerr = self._errors(q, tp, to)
            if np.linalg.norm(perr) < ptol and np.linalg.norm(oerr) < otol:
                break
            jl, ja = self.jacobian(q)
            jac, err = jl, perr
            if to is not None:
                jac = np.vstack([jl, w_rot * ja])
                err = np.concatenate([perr, w_rot * oerr])
            # Joints pinned at a limit and pushed outwards leave the active set.
            push = jac.T @ err
            free = ~(((q <= lo + 1e-6) & (push < 0)) | ((q >= hi - 1e-6) & (push > 0)))
            jf = jac[:, free]
            lam2 = 1e-4 + 0.05 * float(err @ err)
            dq = np.zeros(self.num_joints)
            inv = np.linalg.solve(jf @ jf.T + lam2 * np.eye(jf.shape[0]), np.eye(jf.shape[0]))
            dq[free] = jf.T @ (inv @ err)
            null = np.eye(int(free.sum())) - jf.T @ inv @ jf
            dq[free] += 0.05 * (null @ (self.rest_pose - q)[free])
            step = np.linalg.norm(dq)
            if step > 0.3:
                dq *= 0.3 / step
            q = np.clip(q + dq, lo, hi)
        return q

    def solve(self, target_position: Sequence[float],
              target_orientation: Sequence[float] | None = None,
              seed_configuration: Sequence[float] | None = None, restarts: int = 6,
              position_tolerance: float = 1e-3, orientation_tolerance: float = 0.01,
              iterations: int = 60) -> IKResult:
        """Arm angles placing the tip at `target_position` [m] (and, if given,
        `target_orientation` xyzw), within the joint limits.

        PyBullet's null-space IK (limits, pull to the rest pose) from the seed, then
        damped-least-squares refinement; if that misses the tolerances [m, rad], restarted
        from the rest pose and from random poses (from `rng`). Returns the best solution found
        with its residual errors (an unreachable target gives the closest pose found)."""
        tp = np.asarray(target_position, float).reshape(3)
        if not np.all(np.isfinite(tp)):
            raise ValueError("target position must be finite")
        to = None
        if target_orientation is not None:
            to = np.asarray(target_orientation, float).reshape(4)
            to = to / np.linalg.norm(to)
        seeds = [self.rest_pose if seed_configuration is None
                 else np.asarray(seed_configuration, float), self.rest_pose]
        best, best_cost, best_err = None, math.inf, (math.inf, math.inf)
        kwargs = dict(self._pb_ik, maxNumIterations=50, residualThreshold=1e-5,
                      physicsClientId=self.client)
        for attempt in range(2 + int(restarts)):
            if attempt == 1 and seed_configuration is None:
                continue  # the rest pose was already the first seed
            q = seeds[attempt] if attempt < 2 else self.rng.uniform(self.lower * 0.8,
                                                                    self.upper * 0.8)
            q = self.clip(q)
            self._set(q)  # PyBullet's IK starts from the model's current joint state
            args = (self.robot, self._tip, tp.tolist())
            if to is not None:
                args += (to.tolist(),)
            sol = p.calculateInverseKinematics(*args, **kwargs)
            q = self.clip([sol[d] for d in self._dofs])
            q = self._dls_refine(q, tp, to, iterations, position_tolerance,
                                 orientation_tolerance)
            perr, oerr = self._errors(q, tp, to)
            pe, oe = float(np.linalg.norm(perr)), float(np.linalg.norm(oerr))
            cost = pe + self.orientation_weight * oe
            if cost < best_cost:
                best, best_cost, best_err = q, cost, (pe, oe)
            if pe < position_tolerance and oe < orientation_tolerance:
                break
        return IKResult(best, *best_err)

    def track(self, seed_configuration: Sequence[float], target_position: Sequence[float],
              target_orientation: Sequence[float] | None = None, iterations: int = 30,
              position_tolerance: float = 1e-4, orientation_tolerance: float = 1e-3
              ) -> IKResult:
        """Local IK for a target near the seed's pose (resolved-rate continuation along a
        path): damped least squares from the seed only, no restarts, so successive targets
        give a continuous joint path."""
        tp = np.asarray(target_position, float).reshape(3)
        to = None
        if target_orientation is not None:
            to = np.asarray(target_orientation, float).reshape(4)
            to = to / np.linalg.norm(to)
        q = self._dls_refine(self.clip(seed_configuration), tp, to, int(iterations),
                             position_tolerance, orientation_tolerance)
        perr, oerr = self._errors(q, tp, to)
        return IKResult(q, float(np.linalg.norm(perr)), float(np.linalg.norm(oerr)))

    def joint_velocities(self, q: Sequence[float], linear_velocity: Sequence[float],
                         angular_velocity: Sequence[float] | None = None) -> np.ndarray:
        """Minimum-norm joint velocities [rad/s] giving the tip twist (linear [m/s], angular
        [rad/s], default 0) at q (least squares on the 6 x 7 Jacobian)."""
        jl, ja = self.jacobian(q)
        w = np.zeros(3) if angular_velocity is None else np.asarray(angular_velocity, float)
        twist = np.concatenate([np.asarray(linear_velocity, float), w])
        return np.linalg.lstsq(np.vstack([jl, ja]), twist, rcond=None)[0]

    def inverse_kinematics(self, target_position: Sequence[float],
                           target_orientation: Sequence[float] | None = None,
                           seed_configuration: Sequence[float] | None = None,
                           **kwargs) -> np.ndarray:
        """`solve(...)`.positions: 7 arm angles [rad] (check reachability with pose_error)."""
        return self.solve(target_position, target_orientation, seed_configuration,
                          **kwargs).positions
