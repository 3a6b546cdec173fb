"""A picture of the home: an overview render with the household's morning placement and the robot at its dock."""
from __future__ import annotations

from datetime import datetime, timezone

import numpy as np

from sim.env import HomeEnv
from sim.household import Habits, Household
from sim.mjcf import GROUP_NEAR_WALLS
from sim.world import load_home


def render_snapshot(size: tuple[int, int] = (960, 1280), seed: int = 0, camera: str = "overview") -> np.ndarray:
    """An RGB image (H, W, 3) of the home from the ``overview`` camera; the two near walls are left out."""
    home = load_home()
    household = Household(home, Habits.load(), np.random.default_rng(seed))
    household.settle_initial(datetime(2026, 1, 5, 8, 0, tzinfo=timezone.utc))
    env = HomeEnv(home)
    env.place(household.placements)
    env.set_door("fridge_door", 1.2)  # an open fridge door shows the shelves (and says "kitchen")
    env.forward()
    try:
        frame = env.render(camera, hide_robot=False, size=size, segmentation=False, hidden_groups=(GROUP_NEAR_WALLS,))
    finally:
        env.close()
    return frame.rgb


def encode_png(rgb: np.ndarray) -> bytes:
    import cv2

    ok, buf = cv2.imencode(".png", rgb[:, :, ::-1])
    if not ok:
        raise RuntimeError("PNG encoding failed")
    return buf.tobytes()
