"""Driving the robot's position actuators and stepping physics (with a door grip applied, if any)."""
from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from sim import robot
from sim.env import HomeEnv

if TYPE_CHECKING:
    from reasoner.execution.motions.doors import HandleGrip

ARM_AND_TORSO = (robot.TORSO_JOINT,) + robot.ARM_JOINTS


def actuator(env: HomeEnv, joint: str) -> int:
    return mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{joint}_act")

def step(env: HomeEnv, n: int, grip: HandleGrip | None = None) -> None:
    """Step physics n times, applying the handle grip (if any) before each step."""
    if grip is None or not grip.held:
        env.step(n)
        return
    for _ in range(n):
        mujoco.mj_step(env.model, env.data)
        grip.check()
        if not grip.held:
            env.step(n - 1 - _)
            return


def seconds(env: HomeEnv, s: float) -> int:
    return max(1, int(round(s / env.model.opt.timestep)))


def ramp(env: HomeEnv, acts: Sequence[int], start: np.ndarray, goal: np.ndarray, n: int, chunk: int,
         grip: HandleGrip | None = None) -> None:
    """Move actuator targets ``acts`` from ``start`` to ``goal`` over ``n`` steps (a smoothstep, the
    targets updated every ``chunk`` steps), stepping physics."""
    chunk = max(1, chunk)
    for i in range(0, n, chunk):
        a = min(1.0, (i + chunk) / n)
        q = start + (goal - start) * (3 * a * a - 2 * a ** 3)
        for act, v in zip(acts, q):
            env.data.ctrl[act] = v
        step(env, chunk, grip)


def move_joints(env: HomeEnv, goal: Sequence[float], duration: float, grip: HandleGrip | None = None,
                hold: float = 0.15) -> None:
    """Drive torso + arm actuator targets from where they are to ``goal`` (smoothstep), stepping physics."""
    acts = [actuator(env, j) for j in ARM_AND_TORSO]
    start = np.array([env.data.ctrl[a] for a in acts])
    n = seconds(env, duration)
    ramp(env, acts, start, np.asarray(goal, dtype=float), n, n // 25, grip)
    step(env, seconds(env, hold), grip)


def gripper(env: HomeEnv, opening: float, duration: float = 0.25) -> None:
    env.set_gripper(opening, teleport=False)
    step(env, seconds(env, duration))
