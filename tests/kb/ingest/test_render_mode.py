"""Acceptance on the simulator's render-mode logs: 2D detections + rendered depth images, back-projected
through CameraInfo and TF, land where the objects are.

Issue #4's criterion (median within 5 cm of the ground truth for unoccluded objects) is checked literally
on a patrol recorded with ``localization="ideal"``: the logged pose is the true pose, so the error against
the absolute truth is ingest's own (depth, intrinsics, TF chain). Everything else of that patrol (docking,
placements, detector noise) is the same as in the default recording of the same seed.

With the default, realistic localization the log's TF carries the robot's localization estimate, which is off
by design (3 cm patrol bias + 1.2 cm per stop + odometry drift; this patrol's bias is large). So there the
back-projection is judged against the truth as seen from the robot's own pose estimate (the truth file keeps
the true and estimated base pose of every stop), which isolates depth + intrinsics + TF chain; and the error
against the plain truth is compared with the fast-mode log of the same patrol (same seed: same localization
error), where positions come straight from the sim with 1-2 cm noise. "Unoccluded": the detection's box is not
covered by another detection's box (see ``kb.ingest.evaluate``); the detector itself misses objects less than
25% visible.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pyoxigraph import RdfFormat

from kb import graphs
from kb.ingest import ingest
from kb.ingest.evaluate import position_errors
from kb.store import open_store

ROOT = Path(__file__).resolve().parents[3]

record = pytest.importorskip("sim.record")


@pytest.fixture(scope="module")
def patrol_errors(tmp_path_factory) -> dict:
    """One patrol recorded in both modes (~20 s, most of it rendering), each ingested into an on-disk store."""
    out = {}
    for mode in ("render", "fast"):
        root = tmp_path_factory.mktemp(mode)
        summary = record.record_days(root / "sim", days=1, seed=0, mode=mode, patrols_per_day=1)
        store = open_store(root / "store")
        try:
            store.load((ROOT / "ontologies" / "tidy.ttl").read_bytes(), RdfFormat.TURTLE, graph=graphs.ONTOLOGY)
            reports = [ingest(store, f) for f in summary.files]
            out[mode] = (summary, reports, position_errors(store, root / "sim", reports))
        finally:
            store.close()
    return out


@pytest.fixture(scope="module")
def ideal_errors(tmp_path_factory):
    """The render-mode patrol of ``patrol_errors`` again, with ideal localization (~20 s)."""
    root = tmp_path_factory.mktemp("ideal")
    summary = record.record_days(root / "sim", days=1, seed=0, mode="render", patrols_per_day=1,
                                 localization="ideal")
    assert record.load_truth(summary.truth)["localization"] == "ideal"
    store = open_store(root / "store")
    try:
        store.load((ROOT / "ontologies" / "tidy.ttl").read_bytes(), RdfFormat.TURTLE, graph=graphs.ONTOLOGY)
        reports = [ingest(store, f) for f in summary.files]
        return summary, position_errors(store, root / "sim", reports)
    finally:
        store.close()


def test_render_mode_detections_are_all_placed(patrol_errors) -> None:
    summary, reports, errors = patrol_errors["render"]
    assert sum(r.detections for r in reports) == summary.detections > 30
    assert sum(r.placed for r in reports) == summary.detections, [r.dropped for r in reports]
    assert len(errors.errors) + errors.false_positives == summary.detections


def test_render_mode_back_projection_within_5_cm_median(patrol_errors) -> None:
    _, _, errors = patrol_errors["render"]
    clear = errors.localized[~errors.occluded]
    assert len(clear) >= 0.6 * len(errors.localized)
    print(f"\nrender mode, unoccluded ({len(clear)}): median {np.median(clear) * 100:.1f} cm, "
          f"p95 {np.percentile(clear, 95) * 100:.1f} cm; all: {errors.summary()}")
    assert np.median(clear) < 0.05
    assert np.percentile(clear, 90) < 0.08
    assert np.median(errors.localized) < 0.05  # occluded ones included


def test_render_mode_is_as_good_as_fast_mode_against_the_plain_truth(patrol_errors) -> None:
    _, _, render = patrol_errors["render"]
    _, _, fast = patrol_errors["fast"]
    # Same patrol, same localization error: depth back-projection adds little to what the sim's 3D
    # detections (true centres + 1-2 cm noise) already show.
    assert np.median(render.errors[~render.occluded]) < np.median(fast.errors) + 0.02
    assert np.median(render.localized) < np.median(fast.localized) + 0.01


def test_render_mode_within_5_cm_median_of_ground_truth_with_ideal_localization(patrol_errors, ideal_errors) -> None:
    summary, errors = ideal_errors
    _, _, realistic = patrol_errors["render"]
    # The same patrol, only the TF differs: against the truth it is now what it was against the truth seen
    # from the pose estimate.
    assert summary.detections == patrol_errors["render"][0].detections
    assert np.allclose(errors.errors, realistic.localized, atol=1e-3)
    clear = errors.errors[~errors.occluded]
    assert len(clear) >= 0.6 * len(errors.errors)
    median, p90, p95 = np.percentile(clear, [50, 90, 95])
    was = np.percentile(realistic.errors[~realistic.occluded], [50, 90, 95])
    print(f"\nrender mode, unoccluded ({len(clear)}), against the ground truth: ideal localization median "
          f"{median * 100:.1f} cm, p90 {p90 * 100:.1f} cm, p95 {p95 * 100:.1f} cm; realistic localization median "
          f"{was[0] * 100:.1f} cm, p90 {was[1] * 100:.1f} cm, p95 {was[2] * 100:.1f} cm")
    assert median < 0.05
    assert p90 < 0.08
