# The detector's error model (sim/perception.py). Probabilities are per object per view.
max_range: 5.5          # m: nothing is detected beyond this
p_max: 0.93             # detection probability of a large, close, fully visible object
size_px_mid: 16.0       # apparent size (px) at which size halves the detection probability
size_px_scale: 5.0
range_mid: 4.2          # m at which distance halves it
range_scale: 0.45
visible_min: 0.25       # visible fraction below which an object is missed (occlusion)
visible_full: 0.8       # fraction from which occlusion no longer matters
truncation_min: 0.35    # fraction of the box inside the image below which it is missed
score_threshold: 0.3    # detections below this score are dropped, as a real detector would
score_noise: 0.08
confusion_rate: 0.05    # chance a detection reports a look-alike class (more when the view is poor)
false_positives_per_view: 0.03
position_noise: {lateral: 0.01, depth_base: 0.01, depth_quadratic: 0.004}
size_noise: 0.08        # relative
# Look-alike classes a detector confuses (symmetric).
confusions:
  - [cup, wine glass]
  - [bottle, vase]
  - [apple, orange]
  - [orange, sports ball]
  - [donut, cake]
  - [fork, knife]
  - [knife, spoon]
  - [fork, spoon]
  - [remote, mouse]
  - [backpack, handbag]
  - [laptop, keyboard]
  - [book, laptop]
  - [hair drier, toothbrush]
  - [teddy bear, baseball glove]
