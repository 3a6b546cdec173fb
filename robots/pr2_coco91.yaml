# A PR2 as a ROS 1 stack records it (tf frames odom_combined/base_footprint), with a detector that
# reports COCO category ids ("44" is a bottle) and a few labels of its own. robots/README.md documents
# every key.
description: PR2, ROS 1 bag, COCO-91 category ids
robot: pr2
frames:
  map: map
  base: base_footprint
topics:
  detections: [/detections]
labels:
  ids: coco91
  map:
    my_mug: cup            # a custom label -> a COCO name the ontology knows
    tea_cup: tidy:Cup      # or an ontology class directly
