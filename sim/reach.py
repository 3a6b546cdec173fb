"""Reaching: inverse kinematics of the torso and arm so the grasp site reaches a point in the map.

A damped least-squares solver on MuJoCo's site Jacobian, within the joint limits, with the base fixed.
It is what a planner needs to know whether (and how) a region is reachable from a base pose; the tidy
execution drives the arm to the returned joint values.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from sim import robot
from sim.env import HomeEnv

_JOINTS = (robot.TORSO_JOINT,) + robot.ARM_JOINTS


@dataclass(frozen=True)
class ReachResult:
    ok: bool
    error: float  # distance (m) left between the grasp site and the target
    torso: float
    arm: tuple[float, ...]  # robot.ARM_JOINTS order


def solve_reach(env: HomeEnv, target: tuple[float, float, float], *, tolerance: float = 0.02,
                iterations: int = 200, damping: float = 0.05) -> ReachResult:
    """Joint values (torso + arm) that bring the grasp site to ``target``; the env state is restored after."""
    m, d = env.model, env.data
    saved = d.qpos.copy()
    jids = [m.joint(n).id for n in _JOINTS]
    qadr = np.array([m.jnt_qposadr[j] for j in jids])
    dadr = np.array([m.jnt_dofadr[j] for j in jids])
    lo = np.array([m.jnt_range[j][0] for j in jids])
    hi = np.array([m.jnt_range[j][1] for j in jids])
    # Start from an arm stretched forward at mid height: the solver then rarely folds into a wrong branch.
    d.qpos[qadr] = np.clip([0.2, 0.0, 0.3, 0.3, 0.3, 0.0], lo, hi)
    jac = np.zeros((3, m.nv))
    goal = np.asarray(target, dtype=float)
    err = np.inf
    for _ in range(iterations):
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        delta = goal - d.site_xpos[env.grasp_site_id]
        err = float(np.linalg.norm(delta))
        if err < tolerance * 0.5:
            break
        mujoco.mj_jacSite(m, d, jac, None, env.grasp_site_id)
        J = jac[:, dadr]
        dq = J.T @ np.linalg.solve(J @ J.T + damping ** 2 * np.eye(3), delta)
        d.qpos[qadr] = np.clip(d.qpos[qadr] + np.clip(dq, -0.2, 0.2), lo, hi)
    q = d.qpos[qadr].copy()
    d.qpos[:] = saved
    mujoco.mj_kinematics(m, d)
    return ReachResult(err <= tolerance, err, float(q[0]), tuple(float(x) for x in q[1:]))


def robot_contacts(env: HomeEnv) -> list[tuple[str, str]]:
    """Contacts between the robot and anything else in the current state (after ``mj_forward``)."""
    m, d = env.model, env.data
    mujoco.mj_forward(m, d)
    out = []
    for c in d.contact[: d.ncon]:
        g1, g2 = int(c.geom1), int(c.geom2)
        r1, r2 = m.geom_group[g1] == 3, m.geom_group[g2] == 3
        if r1 != r2 and c.dist < 0:
            out.append((m.geom(g1).name, m.geom(g2).name))
    return out
