"""The simulated home: a MuJoCo apartment, its household, a patrolling robot and its ROS 2 MCAP logs.

See ``sim/README.md``. Modules: ``world`` (the description), ``furniture`` and ``mjcf`` (the model),
``robot``, ``env`` (physics), ``household`` (habits and residents), ``patrol``, ``perception``
(sensing and the detector's error model), ``mcaplog`` (logging), ``record`` (the recorder), ``reach`` (IK).
"""
from __future__ import annotations

import os

# Off-screen rendering without a display: EGL (CPU Mesa works). MuJoCo reads this when it is first imported,
# so it must be set before any module here imports mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")
