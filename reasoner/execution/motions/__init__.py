"""Motion primitives of the tidy robot under MuJoCo physics.

Everything here moves the robot through its position actuators and steps physics; objects and doors
react to contacts, gravity, springs and joint limits. Two honest shortcuts, both confined to the
moment of holding, never to the outcome:

* holding an object is ``HomeEnv.grasp`` (a weld), made only when the grasp site is within a few
  centimetres of the object after the arm has physically reached for it;
* holding a door handle is a connect constraint (a ball joint) between the grasp site and the
  handle (``doors.HandleGrip``), made only once the hand has physically reached the handle; the arm pulls
  the door about its real hinge (the angle is read back from the joint). The grip slips when it has
  to pull too hard, so a door that will not move is not dragged along.

The robot has one arm and carries objects on a rimmed tray on its base top (``sim.robot``), so the
hand is free for doors while it carries. The hand stays level whenever it holds something
(``kinematics.solve_level``), so a bottle stays upright.

Modules: ``kinematics`` (closed-form level-hand IK, frames), ``actuation`` (actuator targets and
stepping), ``base`` (footprints, routes, driving), ``stance`` (where the base stands to work at a point), ``arm`` (reaching, tucking), ``grasping`` (holding,
the tray), ``doors`` (handles, sweeping a door about its hinge).
"""
