"""Cartesian impedance control of the Panda's tool-centre point, run at every physics step.

    tau = J^T [K_p e_p - D_p v ; K_r e_r - D_r w] + bias(q, qd) + N (k_n (q0 - q) - d_n qd)

``e_p`` / ``e_r`` are the position and rotation-vector errors to the setpoint, ``bias`` is MuJoCo's
gravity + Coriolis force, and ``N`` projects a posture term into the Jacobian's null space, so
the tool behaves like a spring-damper in Cartesian space: pressing 1 cm into a surface gives
``K_p`` x 1 cm of force, which is what makes contact forces gentle and readable. The errors are
clipped to ``max_position_error`` / ``max_rotation_error``, which bounds the force a setpoint driven
deep into an obstacle can build up (as a real arm's controller bounds its wrench), so that slipping
off an edge cannot fling the arm.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class ImpedanceGains:
    translation: tuple[float, float, float] = (2000.0, 2000.0, 1500.0)  # N/m
    rotation: float = 60.0  # N m / rad
    damping_ratio: float = 1.0
    null_stiffness: float = 10.0
    null_damping: float = 2.0
    max_position_error: float = 0.03  # m: at most 60 N sideways, 45 N vertically
    max_rotation_error: float = 0.3  # rad: at most 18 N m


class CartesianImpedance:
    """Torques for the arm's first ``n`` joints that pull site ``site`` towards a pose setpoint."""

    def __init__(
        self, model: mujoco.MjModel, site: str, q_home: np.ndarray, gains: ImpedanceGains = ImpedanceGains()
    ) -> None:
        self.model = model
        self.site = model.site(site).id
        self.n = len(q_home)
        self.q_home = np.asarray(q_home, dtype=np.float64)
        self.kp = np.array(gains.translation)
        self.kr = gains.rotation
        self.dp = 2 * gains.damping_ratio * np.sqrt(self.kp * 2.0)  # ~2 kg effective mass at the tool
        self.dr = 2 * gains.damping_ratio * np.sqrt(self.kr * 0.05)
        self.gains = gains
        self._jac = np.zeros((6, model.nv))  # rows: translational, rotational
        self._quat = np.zeros(4)
        self._regularizer = 1e-4 * np.eye(6)
        self._eye = np.eye(self.n)

    def torques(self, data: mujoco.MjData, target_pos: np.ndarray, target_quat: np.ndarray) -> np.ndarray:
        n = self.n
        mujoco.mj_jacSite(self.model, data, self._jac[:3], self._jac[3:], self.site)
        jac = self._jac[:, :n]  # [6, n]
        qd = data.qvel[:n]
        velocity = jac @ qd
        mujoco.mju_mat2Quat(self._quat, data.site_xmat[self.site])
        rotation = rotation_vector(target_quat, self._quat)
        wrench = np.empty(6)
        wrench[:3] = (
            self.kp * clip_norm(target_pos - data.site_xpos[self.site], self.gains.max_position_error)
            - self.dp * velocity[:3]
        )
        wrench[3:] = self.kr * clip_norm(rotation, self.gains.max_rotation_error) - self.dr * velocity[3:]
        posture = self.gains.null_stiffness * (self.q_home - data.qpos[:n]) - self.gains.null_damping * qd
        projector = self._eye - jac.T @ np.linalg.solve(jac @ jac.T + self._regularizer, jac)
        return jac.T @ wrench + data.qfrc_bias[:n] + projector @ posture


def clip_norm(vector: np.ndarray, limit: float) -> np.ndarray:
    """``vector`` scaled down to norm ``limit`` if it is longer."""
    norm = np.linalg.norm(vector)
    return vector * (limit / norm) if norm > limit else vector


def rotation_vector(target: np.ndarray, current: np.ndarray) -> np.ndarray:
    """The world-frame rotation vector [3] (rad) that turns quaternion ``current`` into ``target``."""
    conj, error, rotvec = np.zeros(4), np.zeros(4), np.zeros(3)
    mujoco.mju_negQuat(conj, current)
    mujoco.mju_mulQuat(error, target, conj)
    mujoco.mju_quat2Vel(rotvec, error, 1.0)
    return rotvec
