"""Which grasp fits an object, from its geometry alone, and whether this robot can carry it at all.

Pure: no physics. The geometry is a kind's (the KB's class geometry or the sim's kind): ``shape``
(``box``, ``cylinder`` or ``sphere``) and ``size``, the full extent (x, y, z) of its bounding box in
the pose it rests in (on its largest flat face); the short forms of ``object_kinds.yaml``
(cylinder: diameter, height; sphere: diameter) are read too. The hand is a two-finger parallel gripper (``sim.robot``): fingers close
across a gap of ``2 * (opening + FINGER_INNER)``, up to ``GRIPPER_WIDE`` per finger.

Three grasps, one for each way an object can be held and stood on the tray on the base:

* ``SIDE``: hand level, fingers horizontal, in from the shoulder's side and closing across the
  object near its top (bottles, cups, a clock on its base): what stands up and is narrow enough
  for the fingers' normal opening;
* ``WIDE``: the fingers opened wide: from the side for a box (a teddy bear, a clock turned
  broadside), from above across the middle for what is round and wider than a level hand can hold by
  its middle (bowls, cakes, a potted plant, a ball);
* ``TOP``: hand pointing down, a pinch from above across the footprint's narrow side (flat and long
  things: cutlery, scissors, a remote, a toothbrush, a book, a keyboard, a laptop, a banana), and
  for boxes too long to stand on the tray pointing forwards (the hand turns them across it).

A level hand keeps an object's yaw relative to the arm, so what is held from the side stands on the
tray with the side the fingers did not hold pointing forwards; held from above, the hand can turn
it, and it lies across the tray. ``can_carry`` says no for what no grasp and no way on the tray fits.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

from sim import robot

#: Room (m) the open fingers must at least leave on each side of the object on the way in, and the
#: room they leave when the hand opens that far (the arm tracks its path to a centimetre or so).
CLEARANCE = 0.005
ROOM = 0.02
#: A level hand's palm face (where the fingers start) must stay this far (m) off a wide object's near
#: side: the hand then holds a wide object nearer its near side than its middle.
PALM_GAP = 0.01
#: How far (m) each finger is told to close inside the object's face: the fingers press on it, both
#: of them even when the hand is a few millimetres off the middle; less on something thin lying
#: flat, which a hard pinch at its edges flips onto its side.
SQUEEZE = 0.006
SQUEEZE_THIN = 0.003
THIN = 0.025
#: A level hand needs this much object height (m): the palm's lower edge (it reaches below the
#: fingers) stays above the surface, and the fingers must still overlap the object by a useful band.
SIDE_MIN_HEIGHT = 0.045
#: Held from the side, this far (m) below its top (little of it above the hand: the forearm slopes
#: over it on the tray); the palm's half height, so a low object is held with its lower edge just
#: above the surface.
BELOW_TOP = 0.02
PALM_HALF = 0.03
#: From above, the fingertips go this far (m) down the object at most (the palm's face then stays
#: clear of its top), and stop this far above the surface it lies on.
TOP_DEPTH = 0.05
TIP_ABOVE_SURFACE = 0.004
#: A footprint this many times longer than wide is "long": held from above, across its middle.
LONG = 3.0
#: The tray (``sim.robot``): what stands on it must fit between the torso and the base's front edge
#: (forwards, m) and within the base's diameter (across, m): more would stick out past the round
#: base, which the route planner keeps clear of furniture, and sweep a table when it turns.
TRAY_DEPTH = 0.23
TRAY_ACROSS = 2 * robot.BASE_RADIUS
#: Standing up, an object must fit between the tray's side rims (m).
TRAY_INNER = 2 * (robot.TRAY_HALF[1] - 0.005) - 0.01
#: The most (kg) the arm lifts with the hand level at full reach.
PAYLOAD = 2.0


class GraspKind(Enum):
    SIDE = "side"
    WIDE = "wide"
    TOP = "top"


@dataclass(frozen=True)
class Grasp:
    """How to hold one object: the grasp, the finger opening to come in with and to close to (per
    finger, m), where the grasp site holds it (``hold``: height above the object's centre, m), and,
    for ``TOP``, the yaw of the fingers' closing direction in the object's own frame (0: along its
    x side; pi/2: across it, along y)."""

    kind: GraspKind
    width: float  # the object's extent between the fingers (m)
    opening: float
    close: float
    hold: float
    across: float = 0.0
    reason: str = ""
    from_above: bool = False  # the hand points down (TOP, and WIDE for what is round)

    @property
    def top(self) -> bool:
        """The hand points down, fingers vertical."""
        return self.from_above


class NoGrasp(ValueError):
    """No grasp of this hand fits the object (the message says why)."""


def footprint(shape: str, size: Sequence[float]) -> tuple[float, float, float]:
    """(length, width, height) of an object in its resting pose: length >= width across the footprint."""
    if shape not in ("box", "cylinder", "sphere"):
        raise ValueError(f"unknown shape {shape!r}")
    s = [float(v) for v in size]
    if len(s) < 3:  # the short forms: (diameter, height), (diameter,)
        s = [s[0], s[0], s[-1]]
    return max(s[0], s[1]), min(s[0], s[1]), s[2]


def finger_gap(opening: float) -> float:
    """The gap (m) between the fingers at a per-finger opening."""
    return 2 * (opening + robot.FINGER_INNER)


def opening_for(width: float) -> float:
    """The per-finger opening whose gap is ``width``."""
    return width / 2 - robot.FINGER_INNER


def side_hold(half_height: float) -> float:
    """Where a level hand holds an object (above its centre): near the top, but never with the palm
    below the surface it stands on."""
    return max(half_height - BELOW_TOP, PALM_HALF + 0.004 - half_height)


def top_hold(half_height: float) -> float:
    """Where a hand pointing down holds an object (grasp site above its centre): the fingertips
    ``TOP_DEPTH`` down from its top, or just above the surface it lies on if it is flatter."""
    tips = max(half_height - TOP_DEPTH, TIP_ABOVE_SURFACE - half_height)
    return tips + robot.FINGER_TIP


def fingers_for(width: float, height: float = 1.0, roomy: bool = False) -> tuple[float, float] | None:
    """(opening, close) for an object ``width`` across, or None when the hand does not open that far.
    ``roomy``: always come in with ``ROOM`` each side where the stroke allows (from above, the fingers
    go a long way down the object's sides)."""
    if opening_for(width + 2 * CLEARANCE) > robot.GRIPPER_WIDE:
        return None
    # The normal opening where it clears the object; wider, with ROOM each side where the stroke allows.
    if width + 2 * CLEARANCE <= finger_gap(robot.GRIPPER_OPEN) and not roomy:
        opening = robot.GRIPPER_OPEN
    else:
        opening = min(robot.GRIPPER_WIDE, max(robot.GRIPPER_OPEN, opening_for(width + 2 * ROOM)))
    return opening, max(0.0, opening_for(width) - (SQUEEZE_THIN if height < THIN else SQUEEZE))


def extent_along(shape: str, size: Sequence[float], angle: float) -> float:
    """The object's extent (m) along a horizontal direction ``angle`` (rad) from its own x axis: what
    fingers closing along that direction must span."""
    if shape != "box":
        return footprint(shape, size)[0]
    return abs(float(size[0]) * math.cos(angle)) + abs(float(size[1]) * math.sin(angle))


def side_fit(shape: str, size: Sequence[float], hold: float, depth: float, across: float) -> tuple[float, float]:
    """For a level hand coming in along a direction the object is ``depth`` deep along and ``across``
    wide across (m, at its yaw): how far short of the object's axis (towards the shoulder) the grasp
    site stops, so the palm's face stays ``PALM_GAP`` off its near side, and the width the fingers
    then close across (a round object's chord at the fingertips)."""
    _, _, height = footprint(shape, size)
    half_depth, half_across = depth / 2, across / 2
    if shape == "sphere":  # its section at the height it is held
        r = height / 2
        half_depth = half_across = math.sqrt(max(r * r - hold * hold, 1e-6))
    offset = max(0.0, half_depth + PALM_GAP - robot.PALM_FACE)
    if shape == "box":
        return offset, across
    tips = max(0.0, offset - robot.FINGER_TIP)  # the fingertips' distance from the axis
    return offset, 2 * math.sqrt(max(half_across ** 2 - tips ** 2, 0.0))


def choose_grasp(shape: str, size: Sequence[float], facing: float | None = None) -> Grasp:
    """The grasp for an object of this geometry (``NoGrasp`` when none fits; see the module doc).

    ``facing``: the angle (rad) between the arm's approach and the box's own x axis, where the robot
    sees it: a side grasp then closes across whatever faces the fingers, and stands the object on
    the tray that way round; a box turned so that does not fit the tray is pinched from above."""
    length, width, height = footprint(shape, size)
    h = height / 2
    flat = height < SIDE_MIN_HEIGHT
    long = shape == "box" and length >= LONG * max(width, height)
    # Side-held, a box stands on the tray with its length pointing forwards (module doc).
    fits_forwards = length <= TRAY_DEPTH or shape != "box"
    turned = False
    if shape == "box" and facing is not None:
        across, depth = extent_along(shape, size, facing + math.pi / 2), extent_along(shape, size, facing)
        turned = across > TRAY_INNER or depth > TRAY_DEPTH
        width, fits_forwards = across, not turned
    # Round and wider than a level hand holds by its middle (the palm's face would meet its near
    # side): the wide stroke from above, across the middle, lying on the tray like a plate.
    if shape != "box" and not flat and width / 2 + PALM_GAP > robot.PALM_FACE:
        fingers = fingers_for(width)
        if fingers is None:
            raise NoGrasp(f"{width:.2f} m across: wider than the hand opens")
        # A ball is held as deep as the fingers reach below the palm: nearer its widest.
        hold = top_hold(h) if shape == "cylinder" else h - min(h, robot.FINGER_LENGTH - 0.01) + robot.FINGER_TIP
        return Grasp(GraspKind.WIDE, width, fingers[0], fingers[1], hold, math.pi / 2,
                     "round, too wide to hold by its middle from the side: from above", from_above=True)
    if not flat and not long and fits_forwards:
        fingers = fingers_for(width)
        if fingers is not None:
            kind = GraspKind.SIDE if width + 2 * CLEARANCE <= finger_gap(robot.GRIPPER_OPEN) else GraspKind.WIDE
            why = "stands up, narrow enough for the fingers" if kind is GraspKind.SIDE else \
                "stands up, wider than the fingers' normal opening"
            # A ball is held nearer its widest: higher up the fingers would close on its curve.
            hold = min(side_hold(h), 0.4 * h) if shape == "sphere" else side_hold(h)
            return Grasp(kind, width, fingers[0], fingers[1], hold, reason=why)
    width = footprint(shape, size)[1]
    fingers = fingers_for(width, height, roomy=True)
    if fingers is None:
        raise NoGrasp(f"{width:.2f} m across its narrowest side: wider than the hand opens "
                      f"({finger_gap(robot.GRIPPER_WIDE) - 2 * CLEARANCE:.2f} m)")
    why = "flat" if flat else "long" if long else "turned too wide across for the tray" if turned else \
        f"too long ({length:.2f} m) to stand on the tray pointing forwards"
    # Across the footprint's narrow side: along y for a box whose x side is the longer, else along x.
    across = math.pi / 2 if shape != "box" or size[0] >= size[1] else 0.0
    return Grasp(GraspKind.TOP, width, fingers[0], fingers[1], top_hold(h), across, reason=why, from_above=True)


def can_carry(shape: str, size: Sequence[float], mass: float) -> tuple[bool, str]:
    """Whether this robot can pick the object up and carry it on its tray, and if not, why not."""
    if mass > PAYLOAD:
        return False, f"{mass:.1f} kg: heavier than the arm lifts ({PAYLOAD:.1f} kg)"
    try:
        grasp = choose_grasp(shape, size)
    except NoGrasp as err:
        return False, str(err)
    length, width, _ = footprint(shape, size)
    # Held from above it lies across the tray; from the side it stands with its length forwards.
    along, forwards = (length, width) if grasp.top else (width, length)
    if along > TRAY_ACROSS or forwards > TRAY_DEPTH:
        return False, (f"{length:.2f} x {width:.2f} m: does not fit on the tray (at most {TRAY_ACROSS:.2f} m "
                       f"across and {TRAY_DEPTH:.2f} m forwards, the base's footprint)")
    return True, f"{grasp.kind.value} grasp ({grasp.reason})"


def headroom(grasp: Grasp, shape: str, size: Sequence[float]) -> float:
    """The height (m) above the surface an object is set down on that the hand needs to set it down
    with this grasp: from the side, the object's top or the palm's top, whichever is higher, plus the
    forearm below a level wrist; from above, up past the palm and the wrist over the object."""
    _, _, height = footprint(shape, size)
    site = height / 2 + grasp.hold  # above the surface
    if grasp.top:
        return site + robot.HAND + 0.05  # the wrist above the site, and the forearm's radius
    return max(height, site + PALM_HALF) + 0.02
