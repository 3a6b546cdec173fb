# The simulated home's robot (sim/): a PR2/Fetch-like mobile manipulator with a head RGB-D camera.
# Its logs ingest the same without this profile (these are ingest's defaults); it is the example to copy
# for a real robot. Every key is optional; robots/README.md documents them.
description: the sim's mobile manipulator (tidykb sim record)
robot: sim-robot
frames:
  map: map
  base: base_link
topics:
  # Fast mode logs Detection3DArray on /detections; render mode Detection2DArray on /detections, with the
  # depth image registered to the RGB camera (same optical frame, same stamp).
  detections: [/detections]
  depth:
    /detections: /head_camera/depth/image_raw
labels:
  ids: none   # the sim's detector reports COCO names ("wine glass"), which the ontology knows
