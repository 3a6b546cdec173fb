"""Acceptance on the simulator's own fast-mode logs: every detection is accounted for, and placed
positions agree with the ground truth within the noise the sim injects (localization: 3 cm patrol bias
+ 1.2 cm per stop + odometry drift; detector: 1 cm lateral, 1 cm + 0.4 cm/m^2 in depth)."""
from __future__ import annotations

import numpy as np
import pytest

from kb.ingest import ingest
from kb.ingest.evaluate import position_errors

record = pytest.importorskip("sim.record")


def test_fast_mode_day_is_ingested_and_placed_within_the_noise(kb_store, tmp_path) -> None:
    summary = record.record_days(tmp_path / "sim", days=1, seed=0, mode="fast")
    reports = [ingest(kb_store, f) for f in summary.files]
    detections = sum(r.detections for r in reports)
    placed = sum(r.placed for r in reports)
    dropped = sum(sum(r.dropped.values()) for r in reports)
    assert detections == summary.detections
    assert placed + dropped == detections
    assert placed >= 0.99 * detections, [r.dropped for r in reports]
    errors = position_errors(kb_store, tmp_path / "sim", reports)
    assert len(errors.errors) + errors.false_positives == placed
    assert np.median(errors.errors) < 0.08 and np.percentile(errors.errors, 99) < 0.30, errors.summary()
