"""Build the MuJoCo model (MJCF text) of the home from its description in ``sim.world``.

Geom groups (used by renders and ray casts): 0 furniture and walls, 1 objects, 2 decor (visual only),
3 robot, 4 the two walls nearest the snapshot camera (hidden in ``tidykb sim snapshot``).
Objects start parked in a row outside the room; ``HomeEnv.place`` moves them where the household puts them.
"""
from __future__ import annotations

import functools
import math

import mujoco

from sim import furniture as furniture_templates
from sim import robot
from sim.world import Furniture, Home, load_home

GROUP_FURNITURE, GROUP_OBJECTS, GROUP_DECOR, GROUP_ROBOT, GROUP_NEAR_WALLS = 0, 1, 2, 3, 4
PARK_ORIGIN = (9.5, 0.5)
#: Hinge friction (N m) of the doors, above the shutting spring's pull when wide open (0.8 N m/rad at
#: 95 degrees is 1.3 N m): like a real fridge door's hold-open hinge, a door left open stays open, and
#: a door pushed shut stays shut (against its joint limit).
DOOR_FRICTION = 1.5  # outside the room (x > 8): where unplaced objects wait


def _v(p) -> str:
    return " ".join(f"{float(x):.6g}" for x in p)


def object_geom_name(object_id: str) -> str:
    return f"{object_id}/geom"


def parked_position(index: int, half_height: float) -> tuple[float, float, float]:
    return (PARK_ORIGIN[0] + (index % 8) * 0.7, PARK_ORIGIN[1] + (index // 8) * 0.7, half_height + 0.001)


def _furniture_xml(f: Furniture) -> str:
    tpl = furniture_templates.build(f.template, f.size, f.params)
    x, y, yaw = f.pose
    lines = [f'    <body name="{f.id}" pos="{_v((x, y, 0))}" euler="0 0 {yaw:.6f}">']
    for g in tpl.geoms:
        size = g.size if g.type == "box" else g.size[:2]
        lines.append(f'      <geom name="{f.id}/{g.name}" type="{g.type}" size="{_v(size)}" pos="{_v(g.pos)}" '
                     f'rgba="{_v(g.rgba)}" group="{GROUP_FURNITURE}"/>')
    if f.door is not None:
        d = f.door
        w, depth, h = f.size
        side = 1.0 if d.axis[2] > 0 else -1.0
        t = d.thickness
        # The door panel hangs from the hinge towards the other side; a small gap keeps it off the carcass.
        lines.append(f'      <body name="{d.body}" pos="{_v(d.hinge_local)}">')
        lines.append(f'        <joint name="{d.joint}" type="hinge" axis="{_v(d.axis)}" range="{_v(d.range)}" '
                     f'limited="true" damping="1.5" stiffness="0.8" springref="0" armature="0.05" '
                     f'frictionloss="{DOOR_FRICTION:g}"/>')
        lines.append(f'        <geom name="{d.id}/panel" type="box" size="{_v((w / 2 - 0.003, t / 2, h / 2 - 0.006))}" '
                     f'pos="{_v((-side * w / 2, -t / 2, h / 2))}" rgba="{_v(d.rgba)}" mass="{4.0 * w:.3f}" '
                     f'group="{GROUP_FURNITURE}"/>')
        hx = -side * (w - 0.06)
        hz = min(1.05, h * 0.55)
        lines.append(f'        <geom name="{d.id}/handle" type="box" size="0.012 0.012 0.13" '
                     f'pos="{_v((hx, -t - 0.035, hz))}" rgba="0.55 0.56 0.6 1" mass="0.1" group="{GROUP_FURNITURE}"/>')
        for dz in (-0.11, 0.11):
            lines.append(f'        <geom name="{d.id}/handle_post{"ab"[dz > 0]}" type="box" size="0.01 0.0125 0.01" '
                         f'pos="{_v((hx, -t - 0.012, hz + dz))}" rgba="0.55 0.56 0.6 1" mass="0.02" group="{GROUP_FURNITURE}"/>')
        lines.append(f'        <site name="{d.handle_site}" pos="{_v((hx, -t - 0.035, hz))}" size="0.015" group="3"/>')
        lines.append("      </body>")
    lines.append("    </body>")
    return "\n".join(lines)


def _walls_xml(home: Home) -> str:
    W, D = home.room_size
    H, T = float(home.room["wall_height"]), float(home.room["wall_thickness"])
    rgba = _v(home.room["wall_rgba"])
    door = home.room.get("doorway", {})
    walls = [("wall_north", (W / 2, D + T / 2, H / 2), (W / 2 + T, T / 2, H / 2), GROUP_FURNITURE),
             ("wall_east", (W + T / 2, D / 2, H / 2), (T / 2, D / 2, H / 2), GROUP_NEAR_WALLS),
             ("wall_south", (W / 2, -T / 2, H / 2), (W / 2 + T, T / 2, H / 2), GROUP_NEAR_WALLS)]
    if door.get("wall") == "west":
        a, b = float(door["from"]), float(door["to"])
        walls += [("wall_west_a", (-T / 2, a / 2, H / 2), (T / 2, a / 2, H / 2), GROUP_FURNITURE),
                  ("wall_west_b", (-T / 2, (b + D) / 2, H / 2), (T / 2, (D - b) / 2, H / 2), GROUP_FURNITURE),
                  ("wall_west_lintel", (-T / 2, (a + b) / 2, H - 0.2), (T / 2, (b - a) / 2, 0.2), GROUP_FURNITURE)]
    else:
        walls.append(("wall_west", (-T / 2, D / 2, H / 2), (T / 2, D / 2, H / 2), GROUP_FURNITURE))
    return "\n".join(f'    <geom name="{n}" type="box" pos="{_v(p)}" size="{_v(s)}" rgba="{rgba}" group="{g}"/>'
                     for n, p, s, g in walls)


def _object_xml(home: Home) -> str:
    lines = []
    for i, o in enumerate(home.objects):
        k = o.kind
        pos = parked_position(i, k.half_height)
        if k.shape == "box":
            geom = f'type="box" size="{_v(s / 2 for s in k.size)}"'
        elif k.shape == "cylinder":
            geom = f'type="cylinder" size="{k.size[0] / 2:.6g} {k.size[2] / 2:.6g}"'
        else:
            # Rolling friction keeps balls and fruit where they are put, as on a real (slightly soft) surface.
            geom = f'type="sphere" size="{k.size[0] / 2:.6g}" condim="6" friction="1 0.02 0.02"'
        lines.append(f'    <body name="{o.id}" pos="{_v(pos)}">\n      <freejoint name="{o.id}/free"/>\n'
                     f'      <geom name="{object_geom_name(o.id)}" {geom} mass="{k.mass:.6g}" rgba="{_v(o.colour)}" '
                     f'group="{GROUP_OBJECTS}"/>\n    </body>')
    return "\n".join(lines)


def build_xml(home: Home | None = None) -> str:
    """The complete MJCF of the home with the robot at its dock and the objects parked outside."""
    home = home or load_home()
    W, D = home.room_size
    dx, dy, dyaw = home.dock
    furniture = "\n".join(_furniture_xml(f) for f in home.furniture)
    decor = "\n".join(f'    <geom name="decor/{d.name}" type="box" pos="{_v(d.pose)}" size="{_v(d.half)}" '
                      f'rgba="{_v(d.rgba)}" contype="0" conaffinity="0" group="{GROUP_DECOR}"/>' for d in home.decor)
    welds = "\n".join(f'    <weld name="grasp/{o.id}" body1="{robot.GRIPPER_BODY}" body2="{o.id}" active="false" '
                      f'solref="0.01 1"/>' for o in home.objects)
    # Holding a door handle: a ball joint between the grasp point and the handle, made only while the
    # fingers are closed on it (the executor sets both anchors when it activates one).
    welds += "\n" + "\n".join(f'    <connect name="grip/{d.id}" body1="{robot.GRIPPER_BODY}" body2="{d.body}" '
                               f'anchor="{robot.HAND} 0 0" active="false" solref="0.01 1"/>' for d in home.doors)
    floor_rgb = _v(home.room["floor_rgba"][:3])
    return f"""<mujoco model="{home.name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.004" integrator="implicitfast" cone="elliptic" impratio="5"/>
  <visual>
    <global offwidth="1600" offheight="1200"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.35 0.35 0.35" specular="0.05 0.05 0.05"/>
    <map znear="0.02" zfar="30"/>
  </visual>
  <asset>
    <texture name="floor_tex" type="2d" builtin="checker" width="512" height="512" rgb1="{floor_rgb}"
             rgb2="{_v(min(1.0, c * 1.12) for c in home.room['floor_rgba'][:3])}"/>
    <material name="floor_mat" texture="floor_tex" texrepeat="12 9" reflectance="0.05"/>
  </asset>
  <default>
    <geom friction="0.9 0.01 0.001" solref="0.004 1" solimp="0.95 0.99 0.001"/>
  </default>
  <worldbody>
    <light name="sun" directional="true" pos="2 1 6" dir="0.2 0.4 -1" diffuse="0.45 0.45 0.42" castshadow="true"/>
    <light name="kitchen_lamp" pos="2.0 4.5 2.3" dir="0 0 -1" diffuse="0.35 0.34 0.3" attenuation="1 0.1 0.02" castshadow="false"/>
    <light name="living_lamp" pos="6.2 2.5 2.3" dir="0 0 -1" diffuse="0.35 0.33 0.28" attenuation="1 0.1 0.02" castshadow="false"/>
    <geom name="floor" type="plane" pos="{W / 2} {D / 2} 0" size="{W / 2 + 0.1} {D / 2 + 0.1} 0.1" material="floor_mat" group="{GROUP_FURNITURE}"/>
    <geom name="parking" type="box" pos="{PARK_ORIGIN[0] + 2.5} {PARK_ORIGIN[1] + 2.5} -0.05" size="3 3 0.05" rgba="0.3 0.3 0.3 1" group="{GROUP_NEAR_WALLS}"/>
{_walls_xml(home)}
{decor}
{furniture}
    <camera name="overview" pos="{W / 2} -2.5 6.2" xyaxes="1 0 0 0 0.728 0.685" fovy="60"/>
{robot.mjcf_body(dx, dy, dyaw)}
{_object_xml(home)}
  </worldbody>
  <equality>
{welds}
  </equality>
  <actuator>
{robot.mjcf_actuators()}
  </actuator>
</mujoco>
"""


@functools.lru_cache(maxsize=2)
def _compiled(xml: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(xml)


def build_model(home: Home | None = None) -> mujoco.MjModel:
    """A fresh compiled ``MjModel`` (a copy, so callers may change it) of the home."""
    return _copy(_compiled(build_xml(home)))


def _copy(model: mujoco.MjModel) -> mujoco.MjModel:
    import copy
    return copy.copy(model)


def yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    """MuJoCo (w, x, y, z) quaternion of a rotation by ``yaw`` about z."""
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
