"""The robot: a PR2/Fetch-like mobile manipulator, as an MJCF fragment plus the names other modules use.

Planar base (slide x, slide y, hinge yaw), a torso lift, head pan/tilt carrying an RGB-D camera, one
five-joint arm with a two-finger gripper. All joints are real MuJoCo joints driven by position actuators
named like the joint with ``_act``. Robot geoms collide with the world but not with each other
(contype 2 / conaffinity 1); they are in geom group 3 so ray casts and renders can leave the robot out.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

BASE_JOINTS = ("base_x", "base_y", "base_yaw")
TORSO_JOINT = "torso_lift_joint"
HEAD_JOINTS = ("head_pan_joint", "head_tilt_joint")
ARM_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_flex_joint", "wrist_flex_joint", "wrist_roll_joint")
FINGER_JOINTS = ("l_gripper_finger_joint", "r_gripper_finger_joint")
ALL_JOINTS = BASE_JOINTS + (TORSO_JOINT,) + HEAD_JOINTS + ARM_JOINTS + FINGER_JOINTS
# Joints published on /joint_states (the base is in /tf, as on a real robot).
STATE_JOINTS = (TORSO_JOINT,) + HEAD_JOINTS + ARM_JOINTS + FINGER_JOINTS

BASE_RADIUS = 0.25
# The tray on the base top, in front of the torso, where the robot carries what it tidies so its one hand
# is free for doors: a plate (top at TRAY_TOP) with a rim at the front and sides (TRAY_RIM high), as on a
# delivery robot's tray; the torso closes it at the back. TRAY_SPOT is where a carried object stands.
TRAY_TOP = 0.315
TRAY_RIM = 0.02
TRAY_SPOT = (0.17, 0.0)
# Damping (N s/m) of the base's planar joints: near critical for its position actuators (ACTUATOR_GAINS),
# as a wheeled base holds still. At 200 the arm folding overhead shook the base 2 cm each way, and a
# bottle just set on the tray slid off it.
BASE_DAMPING = 800
TORSO_FRONT = 0.04  # the front face of the torso column behind the tray (base frame x, m)
TRAY_HALF = (0.095, 0.1)  # plate half extents (x, y) about (TRAY_SPOT[0] - 0.01, 0)
TORSO_RANGE = (0.0, 0.4)
# The arm folded beside the torso: inside the base footprint, so the base can drive up to furniture.
TUCKED_ARM = (0.0, 1.55, -2.9, 1.2, 0.0)
GRIPPER_OPEN = 0.045
# The fingers' full stroke (per finger): a wide-stroke parallel gripper, opened this far only to take
# something wide (a bowl, a cake, a book from above); it rests and drives at GRIPPER_OPEN.
GRIPPER_WIDE = 0.125
# Finger geometry (the MJCF below): each finger's inner face sits FINGER_INNER beyond its joint value
# from the hand's mid-plane, so the gap between the fingers is 2 * (opening + FINGER_INNER); the
# fingertips reach FINGER_TIP beyond the grasp site along the hand, and the fingers are FINGER_WIDTH
# wide (across the hand, at right angles to the gap) and FINGER_LENGTH long.
FINGER_INNER = 0.001
FINGER_OUTER = 0.015  # and its outer face this far beyond it
FINGER_TIP = 0.02
FINGER_WIDTH = 0.036
FINGER_LENGTH = 0.09
# How far the palm's face (where the fingers start) is behind the grasp site along the hand.
PALM_FACE = 0.07
# The wrist flexes +-160 degrees (a continuous-rotation-style wrist, as on Kinova or UR arms): with the hand
# level, that is what lets it rise straight up from the base top right in front of the torso, so an object
# set down there can be let go of and cleared without knocking it over.
WRIST_FLEX_RANGE = (-2.8, 2.8)
GRASP_SITE = "grasp_site"
GRIPPER_BODY = "gripper_link"
CAMERA = "head_camera"

# Kinematic offsets (metres), shared by the MJCF below and the TF tree in the logs.
BASE_TO_TORSO = (-0.05, 0.0, 0.65)       # base_link -> torso_lift_link at lift 0
TORSO_TO_HEAD_PAN = (0.0, 0.0, 0.5)      # torso_lift_link -> head_pan_link
HEAD_PAN_TO_TILT = (0.06, 0.0, 0.06)     # head_pan_link -> head_tilt_link
TILT_TO_CAMERA = (0.09, 0.0, 0.03)       # head_tilt_link -> head_camera_link (x forward)
TORSO_TO_SHOULDER = (0.2, 0.0, 0.15)     # torso_lift_link -> shoulder_pan_link
UPPER_ARM, FOREARM, HAND = 0.42, 0.38, 0.14   # shoulder->elbow, elbow->wrist, wrist->grasp site
ARM_REACH = UPPER_ARM + FOREARM + HAND


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of the head camera (a Kinect-like RGB-D sensor), ROS conventions."""

    width: int = 640
    height: int = 480
    fx: float = 525.0
    fy: float = 525.0

    @property
    def cx(self) -> float:
        return (self.width - 1) / 2

    @property
    def cy(self) -> float:
        return (self.height - 1) / 2

    @property
    def fovy_deg(self) -> float:
        return math.degrees(2 * math.atan(self.height / 2 / self.fy))

    @property
    def K(self) -> list[float]:
        return [self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0]


INTRINSICS = CameraIntrinsics()
DEPTH_RANGE = (0.3, 6.0)


def _v(p: tuple[float, ...]) -> str:
    return " ".join(f"{x:g}" for x in p)


def mjcf_body(x: float, y: float, yaw: float) -> str:
    """The robot's body tree, with its base at (x, y, yaw)."""
    dark, light, grey = "0.2 0.2 0.22 1", "0.85 0.85 0.88 1", "0.5 0.52 0.55 1"
    col = 'group="3" contype="2" conaffinity="1"'
    return f"""
    <body name="base_link" pos="0 0 0">
      <joint name="base_x" type="slide" axis="1 0 0" damping="{BASE_DAMPING}" pos="0 0 0"/>
      <joint name="base_y" type="slide" axis="0 1 0" damping="{BASE_DAMPING}" pos="0 0 0"/>
      <joint name="base_yaw" type="hinge" axis="0 0 1" damping="100" pos="0 0 0"/>
      <inertial pos="0 0 0.15" mass="40" diaginertia="1.2 1.2 1.2"/>
      <geom name="base_geom" type="cylinder" size="{BASE_RADIUS} 0.15" pos="0 0 0.16" rgba="{light}" {col}/>
      <geom name="base_bumper" type="cylinder" size="{BASE_RADIUS + 0.005} 0.02" pos="0 0 0.05" rgba="{dark}" {col}/>
      <geom name="tray_plate" type="box" size="{TRAY_HALF[0]} {TRAY_HALF[1]} 0.0025" pos="{TRAY_SPOT[0] - 0.01} 0 {TRAY_TOP - 0.0025}" rgba="{grey}" friction="1.2 0.02 0.001" {col}/>
      <geom name="tray_rim_front" type="box" size="0.005 {TRAY_HALF[1]} {TRAY_RIM / 2}" pos="{TRAY_SPOT[0] - 0.01 + TRAY_HALF[0]} 0 {TRAY_TOP + TRAY_RIM / 2}" rgba="{dark}" {col}/>
      <geom name="tray_rim_left" type="box" size="{TRAY_HALF[0]} 0.005 {TRAY_RIM / 2}" pos="{TRAY_SPOT[0] - 0.01} {TRAY_HALF[1]} {TRAY_TOP + TRAY_RIM / 2}" rgba="{dark}" {col}/>
      <geom name="tray_rim_right" type="box" size="{TRAY_HALF[0]} 0.005 {TRAY_RIM / 2}" pos="{TRAY_SPOT[0] - 0.01} {-TRAY_HALF[1]} {TRAY_TOP + TRAY_RIM / 2}" rgba="{dark}" {col}/>
      <geom name="torso_column" type="box" size="0.09 0.12 0.3" pos="{TORSO_FRONT - 0.09} 0 0.6" rgba="{grey}" {col}/>
      <body name="torso_lift_link" pos="{_v(BASE_TO_TORSO)}" gravcomp="1">
        <joint name="torso_lift_joint" type="slide" axis="0 0 1" range="{TORSO_RANGE[0]} {TORSO_RANGE[1]}" damping="500"/>
        <inertial pos="0 0 0.2" mass="10" diaginertia="0.3 0.3 0.3"/>
        <geom name="torso_geom" type="box" size="0.11 0.15 0.2" pos="0 0 0.2" rgba="{light}" {col}/>
        <body name="head_pan_link" pos="{_v(TORSO_TO_HEAD_PAN)}" gravcomp="1">
          <joint name="head_pan_joint" type="hinge" axis="0 0 1" range="-2.8 2.8" damping="2"/>
          <inertial pos="0 0 0.03" mass="1" diaginertia="0.01 0.01 0.01"/>
          <geom name="neck_geom" type="cylinder" size="0.04 0.04" pos="0 0 0.03" rgba="{dark}" {col}/>
          <body name="head_tilt_link" pos="{_v(HEAD_PAN_TO_TILT)}" gravcomp="1">
            <joint name="head_tilt_joint" type="hinge" axis="0 1 0" range="-0.8 1.4" damping="2"/>
            <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
            <geom name="head_geom" type="box" size="0.06 0.13 0.05" pos="0 0 0.01" rgba="{dark}" {col}/>
            <geom name="camera_geom" type="box" size="0.02 0.1 0.02" pos="{_v(TILT_TO_CAMERA)}" rgba="0.05 0.05 0.05 1" {col}/>
            <camera name="{CAMERA}" pos="{_v(TILT_TO_CAMERA)}" xyaxes="0 -1 0 0 0 1" fovy="{INTRINSICS.fovy_deg:.6f}"/>
          </body>
        </body>
        <body name="shoulder_pan_link" pos="{_v(TORSO_TO_SHOULDER)}" gravcomp="1">
          <joint name="shoulder_pan_joint" type="hinge" axis="0 0 1" range="-1.8 1.8" damping="5"/>
          <inertial pos="0 0 0" mass="1.5" diaginertia="0.01 0.01 0.01"/>
          <geom name="shoulder_geom" type="sphere" size="0.07" rgba="{dark}" {col}/>
          <body name="shoulder_lift_link" gravcomp="1">
            <joint name="shoulder_lift_joint" type="hinge" axis="0 1 0" range="-1.5 1.7" damping="5"/>
            <inertial pos="{UPPER_ARM / 2} 0 0" mass="1.5" diaginertia="0.02 0.02 0.005"/>
            <geom name="upper_arm_geom" type="capsule" fromto="0 0 0 {UPPER_ARM} 0 0" size="0.045" rgba="{light}" {col}/>
            <body name="elbow_flex_link" pos="{UPPER_ARM} 0 0" gravcomp="1">
              <joint name="elbow_flex_joint" type="hinge" axis="0 1 0" range="-3.0 3.0" damping="3"/>
              <inertial pos="{FOREARM / 2} 0 0" mass="1.0" diaginertia="0.015 0.015 0.004"/>
              <geom name="forearm_geom" type="capsule" fromto="0 0 0 {FOREARM} 0 0" size="0.04" rgba="{grey}" {col}/>
              <body name="wrist_flex_link" pos="{FOREARM} 0 0" gravcomp="1">
                <joint name="wrist_flex_joint" type="hinge" axis="0 1 0" range="{_v(WRIST_FLEX_RANGE)}" damping="1"/>
                <inertial pos="0 0 0" mass="0.3" diaginertia="0.002 0.002 0.002"/>
                <body name="wrist_roll_link" gravcomp="1">
                  <joint name="wrist_roll_joint" type="hinge" axis="1 0 0" range="-3.1 3.1" damping="1"/>
                  <body name="{GRIPPER_BODY}" gravcomp="1">
                    <inertial pos="0.04 0 0" mass="0.4" diaginertia="0.002 0.002 0.002"/>
                    <geom name="palm_geom" type="box" size="0.035 0.055 0.03" pos="0.035 0 0" rgba="{dark}" {col}/>
                    <site name="{GRASP_SITE}" pos="{HAND} 0 0" size="0.01" rgba="1 0 0 0.5" group="3"/>
                    <body name="l_gripper_finger_link" pos="0.07 0.0 0" gravcomp="1">
                      <joint name="l_gripper_finger_joint" type="slide" axis="0 1 0" range="0 {GRIPPER_WIDE + 0.005}" damping="2"/>
                      <inertial pos="0.04 0 0" mass="0.05" diaginertia="0.0001 0.0001 0.0001"/>
                      <geom name="l_finger_geom" type="box" size="0.045 0.007 0.018" pos="0.045 0.008 0" rgba="{grey}" friction="1.5 0.02 0.001" {col}/>
                    </body>
                    <body name="r_gripper_finger_link" pos="0.07 0.0 0" gravcomp="1">
                      <joint name="r_gripper_finger_joint" type="slide" axis="0 -1 0" range="0 {GRIPPER_WIDE + 0.005}" damping="2"/>
                      <inertial pos="0.04 0 0" mass="0.05" diaginertia="0.0001 0.0001 0.0001"/>
                      <geom name="r_finger_geom" type="box" size="0.045 0.007 0.018" pos="0.045 -0.008 0" rgba="{grey}" friction="1.5 0.02 0.001" {col}/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>"""


ACTUATOR_GAINS = {"base_x": 6000, "base_y": 6000, "base_yaw": 3000, TORSO_JOINT: 20000,
                  "head_pan_joint": 60, "head_tilt_joint": 60, "shoulder_pan_joint": 400,
                  "shoulder_lift_joint": 400, "elbow_flex_joint": 300, "wrist_flex_joint": 100,
                  "wrist_roll_joint": 50, "l_gripper_finger_joint": 300, "r_gripper_finger_joint": 300}


def mjcf_actuators() -> str:
    lines = []
    for joint, kp in ACTUATOR_GAINS.items():
        limited = "" if joint in ("base_x", "base_y", "base_yaw") else ' ctrllimited="false"'
        lines.append(f'    <position name="{joint}_act" joint="{joint}" kp="{kp}"{limited}/>')
    return "\n".join(lines)
