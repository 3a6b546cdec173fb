"""Physics: the home and its robot in MuJoCo, and the handful of operations other parts drive.

``HomeEnv`` owns an ``MjModel``/``MjData`` pair (``env.model``, ``env.data``) and offers:

* base motion: ``set_base_pose`` (teleport, for setting up a scene) and ``drive_base`` (position
  actuators, physics stepping), ``base_pose()``;
* torso and head: ``set_torso``, ``set_head``, ``look_at``; the arm: ``set_arm``, ``tuck_arm``,
  ``set_gripper``, ``grasp_site_pose``;
* the camera: ``camera_pose`` (ROS optical frame) and ``render`` (RGB, depth, segmentation by object);
* grasping: ``grasp(object_id)`` (a weld, the honest kinematic shortcut while holding), ``release()``;
* doors: ``door_angle(door_id)``, ``set_door``, ``door_handle_pose``;
* objects: ``place(placements)``, ``object_pose``; physics: ``step``, ``settle``, ``penetrations``.

Objects and doors always obey physics when ``step`` is called; ``set_*`` methods write joint positions
directly and are meant for setting up a state (the recorder uses them; so do tests).
"""
from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import mujoco
import numpy as np

from sim import robot
from sim.mjcf import GROUP_FURNITURE, GROUP_NEAR_WALLS, GROUP_OBJECTS, build_model, yaw_quat
from sim.world import Home, load_home

# From MuJoCo's camera frame (x right, y up, looking along -z) to the ROS optical frame (x right, y down, z forward).
CAM_TO_OPTICAL = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class Frame:
    """A rendered camera frame. ``segmentation`` holds an object index (into ``home.objects``) per pixel, -1 elsewhere."""

    rgb: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray  # (H, W) float32, metres along the optical axis
    segmentation: np.ndarray  # (H, W) int32


class HomeEnv:
    """The simulated home: a MuJoCo model of the apartment, its objects and the robot."""

    def __init__(self, home: Home | None = None, *, render_size: tuple[int, int] | None = None) -> None:
        self.home = home or load_home()
        self.model = build_model(self.home)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._jid = {m.joint(i).name: i for i in range(m.njnt)}
        self._qadr = {name: int(m.jnt_qposadr[j]) for name, j in self._jid.items()}
        self._dadr = {name: int(m.jnt_dofadr[j]) for name, j in self._jid.items()}
        self._act = {m.actuator(i).name[: -len("_act")]: i for i in range(m.nu)}
        self.object_index = {o.id: i for i, o in enumerate(self.home.objects)}
        self.object_body = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, o.id) for o in self.home.objects])
        self.object_geom = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{o.id}/geom")
                                     for o in self.home.objects])
        self._geom_to_object = np.full(m.ngeom, -1, dtype=np.int32)
        self._geom_to_object[self.object_geom] = np.arange(len(self.object_geom))
        self._obj_qadr = np.array([self._qadr[f"{o.id}/free"] for o in self.home.objects])
        self._obj_dadr = np.array([self._dadr[f"{o.id}/free"] for o in self.home.objects])
        self.camera_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, robot.CAMERA)
        self.grasp_site_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, robot.GRASP_SITE)
        self.gripper_body_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, robot.GRIPPER_BODY)
        self._weld = {o.id: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, f"grasp/{o.id}") for o in self.home.objects}
        self._doors = {d.id: d for d in self.home.doors}
        self.held: str | None = None
        self._render_size = render_size or (robot.INTRINSICS.height, robot.INTRINSICS.width)
        self._renderer: mujoco.Renderer | None = None
        self.reset()

    # -- state ------------------------------------------------------------------------------------------------
    def reset(self) -> None:
        """Robot at its dock with the arm tucked, doors shut, objects parked outside the room."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.eq_active[:] = 0
        self.held = None
        self.set_base_pose(*self.home.dock)
        self.set_torso(0.15)
        self.set_head(0.0, 0.3)
        self.tuck_arm()
        self.set_gripper(robot.GRIPPER_OPEN)
        mujoco.mj_forward(self.model, self.data)

    def _set_joint(self, name: str, value: float) -> None:
        self.data.qpos[self._qadr[name]] = value
        self.data.qvel[self._dadr[name]] = 0.0
        if name in self._act:
            self.data.ctrl[self._act[name]] = value

    def joint(self, name: str) -> float:
        """A joint's position (any hinge or slide joint of the model, by name)."""
        return float(self.data.qpos[self._qadr[name]])

    def joint_positions(self, names: Iterable[str] = robot.STATE_JOINTS) -> list[float]:
        return [float(self.data.qpos[self._qadr[n]]) for n in names]

    def forward(self) -> None:
        """Recompute positions (``mj_kinematics`` + camera/site poses) after ``set_*`` calls, without stepping."""
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    # -- robot ------------------------------------------------------------------------------------------------
    def set_base_pose(self, x: float, y: float, yaw: float) -> None:
        """Put the base at (x, y, yaw) in the map (a teleport; actuator targets follow)."""
        for name, v in zip(robot.BASE_JOINTS, (x, y, yaw)):
            self._set_joint(name, v)

    def base_pose(self) -> tuple[float, float, float]:
        return tuple(self.joint(n) for n in robot.BASE_JOINTS)  # type: ignore[return-value]

    def drive_base(self, x: float, y: float, yaw: float, *, duration: float = 3.0) -> tuple[float, float, float]:
        """Drive the base to (x, y, yaw) with its actuators along a straight line, stepping physics."""
        start = np.array(self.base_pose())
        goal = np.array([x, y, start[2] + math.remainder(yaw - start[2], 2 * math.pi)])
        steps = max(1, int(duration / self.model.opt.timestep))
        for i in range(steps):
            a = min(1.0, (i + 1) / (0.8 * steps))
            target = start + (goal - start) * (3 * a * a - 2 * a ** 3)
            for name, v in zip(robot.BASE_JOINTS, target):
                self.data.ctrl[self._act[name]] = v
            mujoco.mj_step(self.model, self.data)
        return self.base_pose()

    def set_torso(self, height: float) -> None:
        self._set_joint(robot.TORSO_JOINT, float(np.clip(height, *robot.TORSO_RANGE)))

    def set_head(self, pan: float, tilt: float) -> None:
        self._set_joint("head_pan_joint", pan)
        self._set_joint("head_tilt_joint", tilt)

    def set_arm(self, q: Iterable[float], *, teleport: bool = True) -> None:
        """Arm joint positions (``robot.ARM_JOINTS`` order). ``teleport=False`` only sets actuator targets."""
        for name, v in zip(robot.ARM_JOINTS, q):
            if teleport:
                self._set_joint(name, v)
            else:
                self.data.ctrl[self._act[name]] = v

    def tuck_arm(self) -> None:
        self.set_arm(robot.TUCKED_ARM)

    def set_gripper(self, opening: float, *, teleport: bool = True) -> None:
        """Finger opening per finger (0 closed .. ``robot.GRIPPER_OPEN``)."""
        for name in robot.FINGER_JOINTS:
            if teleport:
                self._set_joint(name, opening)
            else:
                self.data.ctrl[self._act[name]] = opening

    def look_at(self, target: Iterable[float]) -> tuple[float, float]:
        """Point the head at a map point (pan, tilt set from the current base and torso); returns them."""
        pan, tilt = head_angles_for(self.base_pose(), self.joint(robot.TORSO_JOINT), tuple(target))
        self.set_head(pan, tilt)
        return pan, tilt

    def grasp_site_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position (3,) and rotation matrix (3, 3) of the point between the fingertips, in the map."""
        return self.data.site_xpos[self.grasp_site_id].copy(), self.data.site_xmat[self.grasp_site_id].reshape(3, 3).copy()

    # -- camera -----------------------------------------------------------------------------------------------
    def camera_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position and rotation (columns = optical x right, y down, z forward) of the head camera in the map."""
        pos = self.data.cam_xpos[self.camera_id].copy()
        rot = self.data.cam_xmat[self.camera_id].reshape(3, 3) @ CAM_TO_OPTICAL
        return pos, rot

    def render(self, camera: str | int | None = None, *, hide_robot: bool = True,
               size: tuple[int, int] | None = None, segmentation: bool = True,
               hidden_groups: tuple[int, ...] = ()) -> Frame:
        """Render RGB, depth and per-object segmentation from the head camera (or a named camera)."""
        h, w = size or self._render_size
        if self._renderer is None or (self._renderer.height, self._renderer.width) != (h, w):
            os.environ.setdefault("MUJOCO_GL", "egl")
            if self._renderer is not None:
                self._renderer.close()
            self._renderer = mujoco.Renderer(self.model, h, w)
        r = self._renderer
        opt = mujoco.MjvOption()
        opt.geomgroup[3] = 0 if hide_robot else 1  # MuJoCo shows groups 0-2 only by default
        for g in hidden_groups:
            opt.geomgroup[g] = 0
        cam = self.camera_id if camera is None else camera
        r.update_scene(self.data, camera=cam, scene_option=opt)
        rgb = r.render().copy()
        r.enable_depth_rendering()
        r.update_scene(self.data, camera=cam, scene_option=opt)
        depth = r.render().astype(np.float32)
        r.disable_depth_rendering()
        seg = np.full((h, w), -1, dtype=np.int32)
        if segmentation:
            r.enable_segmentation_rendering()
            r.update_scene(self.data, camera=cam, scene_option=opt)
            raw = r.render()
            r.disable_segmentation_rendering()
            geom_ids, types = raw[..., 0], raw[..., 1]
            is_geom = (types == int(mujoco.mjtObj.mjOBJ_GEOM)) & (geom_ids >= 0)
            seg[is_geom] = self._geom_to_object[geom_ids[is_geom]]
        return Frame(rgb, depth, seg)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- objects ----------------------------------------------------------------------------------------------
    def place(self, placements: Mapping[str, object]) -> None:
        """Put objects at rest where ``placements`` say (``household.Placement`` or (pos, yaw) pairs)."""
        for object_id, p in placements.items():
            pos, yaw = (p.position, p.yaw) if hasattr(p, "position") else p  # type: ignore[union-attr]
            i = self.object_index[object_id]
            a, d = self._obj_qadr[i], self._obj_dadr[i]
            self.data.qpos[a:a + 3] = pos
            self.data.qpos[a + 3:a + 7] = yaw_quat(yaw)
            self.data.qvel[d:d + 6] = 0.0

    def object_positions(self) -> np.ndarray:
        """(n_objects, 3) centre positions, in ``home.objects`` order, from the joint state."""
        idx = self._obj_qadr[:, None] + np.arange(3)[None, :]
        return self.data.qpos[idx].copy()

    def object_pose(self, object_id: str) -> tuple[np.ndarray, np.ndarray]:
        """Position (3,) and (w, x, y, z) quaternion of an object."""
        a = self._obj_qadr[self.object_index[object_id]]
        return self.data.qpos[a:a + 3].copy(), self.data.qpos[a + 3:a + 7].copy()

    # -- grasping ---------------------------------------------------------------------------------------------
    def grasp(self, object_id: str, *, max_distance: float = 0.08) -> bool:
        """Hold ``object_id`` by welding it to the gripper where it is now, if it is within reach of the fingers."""
        if self.held is not None:
            return False
        mujoco.mj_forward(self.model, self.data)
        body = self.object_body[self.object_index[object_id]]
        site, _ = self.grasp_site_pose()
        if np.linalg.norm(self.data.xpos[body] - site) > max_distance + self.home.object(object_id).kind.footprint_radius:
            return False
        eq = self._weld[object_id]
        # The weld keeps the current relative pose: relpose = gripper^-1 * object.
        g_pos, g_quat = self.data.xpos[self.gripper_body_id], self.data.xquat[self.gripper_body_id]
        o_pos, o_quat = self.data.xpos[body], self.data.xquat[body]
        inv = np.zeros(4)
        mujoco.mju_negQuat(inv, g_quat)
        rel_pos = np.zeros(3)
        mujoco.mju_rotVecQuat(rel_pos, o_pos - g_pos, inv)
        rel_quat = np.zeros(4)
        mujoco.mju_mulQuat(rel_quat, inv, o_quat)
        self.model.eq_data[eq, 0:3] = 0.0
        self.model.eq_data[eq, 3:6] = rel_pos
        self.model.eq_data[eq, 6:10] = rel_quat
        self.model.eq_data[eq, 10] = 1.0
        self.data.eq_active[eq] = 1
        self.held = object_id
        return True

    def release(self) -> str | None:
        """Let go of the held object (it falls or rests under physics); returns its id."""
        held, self.held = self.held, None
        if held is not None:
            self.data.eq_active[self._weld[held]] = 0
        return held

    # -- doors ------------------------------------------------------------------------------------------------
    def door_angle(self, door_id: str) -> float:
        """Hinge angle of a door in radians: 0 shut, positive open."""
        return self.joint(self._doors[door_id].joint)

    def set_door(self, door_id: str, angle: float) -> None:
        lo, hi = self._doors[door_id].range
        self._set_joint(self._doors[door_id].joint, float(np.clip(angle, lo, hi)))

    def door_handle_pose(self, door_id: str) -> np.ndarray:
        sid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, self._doors[door_id].handle_site)
        return self.data.site_xpos[sid].copy()

    # -- physics ----------------------------------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        mujoco.mj_step(self.model, self.data, nstep=n)

    def settle(self, seconds: float = 1.0) -> None:
        """Let physics run with the robot holding still, so objects come to rest."""
        self.step(max(1, int(seconds / self.model.opt.timestep)))

    def penetrations(self, tolerance: float = 0.002) -> list[tuple[str, str, float]]:
        """Contacts deeper than ``tolerance`` (m): (geom, geom, depth) for each."""
        out = []
        for c in self.data.contact[: self.data.ncon]:
            if c.dist < -tolerance:
                out.append((self.model.geom(c.geom1).name, self.model.geom(c.geom2).name, -float(c.dist)))
        return out

    def ray_geomgroup(self) -> np.ndarray:
        """Geom groups that block the camera's view: furniture, walls and objects (not decor, not the robot)."""
        g = np.zeros(6, dtype=np.uint8)
        g[[GROUP_FURNITURE, GROUP_OBJECTS, GROUP_NEAR_WALLS]] = 1
        return g


def head_angles_for(base: tuple[float, float, float], torso: float, target: tuple[float, float, float]) -> tuple[float, float]:
    """Pan and tilt that point the head camera at ``target`` from a base pose and torso height (geometric)."""
    x, y, yaw = base
    c, s = math.cos(yaw), math.sin(yaw)
    px = x + c * robot.BASE_TO_TORSO[0] - s * robot.BASE_TO_TORSO[1]
    py = y + s * robot.BASE_TO_TORSO[0] + c * robot.BASE_TO_TORSO[1]
    pz = robot.BASE_TO_TORSO[2] + torso + robot.TORSO_TO_HEAD_PAN[2]
    dx, dy = target[0] - px, target[1] - py
    pan = math.remainder(math.atan2(dy, dx) - yaw, 2 * math.pi)
    horiz = math.hypot(dx, dy) - robot.HEAD_PAN_TO_TILT[0]
    tz = pz + robot.HEAD_PAN_TO_TILT[2] + robot.TILT_TO_CAMERA[2]
    tilt = math.atan2(tz - target[2], max(horiz, 0.05))
    return float(np.clip(pan, -2.8, 2.8)), float(np.clip(tilt, -0.8, 1.4))
