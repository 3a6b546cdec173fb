# The robot's routine: when it patrols, where it goes and how it looks around. (Data, read by sim/patrol.py.)
times: ["08:00", "12:30", "17:30", "21:00"]      # local time of each daily patrol start
route: [entrance_shelf, dining_table, cupboard, fridge, counter, sink, bin, tv_stand, bookshelf, desk, coffee_table, sofa]
views:
  dwell: 2.0            # seconds the head holds still per view (TF is logged at both ends, detections in the middle)
  glances: [-0.75, 0.75] # extra head pans (rad, about the direction of the furniture) at every stop
  glance_tilt: 0.45
  high_torso: 0.35      # torso lift for regions above high_region_z
  low_torso: 0.12
  high_region_z: 1.2
motion:
  speed: 0.5            # m/s
  turn_rate: 1.0        # rad/s
  door_open_angle: 1.75 # rad, the robot opens fridge and cupboard doors to look inside
  door_time: 4.0        # s to open (and again to close) a door
localization:           # the logged map->odom carries these errors (zeroed by localization="ideal"); truth: truth.json
  patrol_bias_xy: 0.03  # m, per patrol (AMCL-like slowly varying error)
  patrol_bias_yaw: 0.012
  stop_xy: 0.012        # m, per stop
  stop_yaw: 0.006
  odom_drift_xy: 0.02   # m per stop, random walk of odom against map
  odom_drift_yaw: 0.006
docking:                # where the base really stops around its approach pose
  xy: 0.02
  yaw: 0.02
