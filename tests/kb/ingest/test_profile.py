"""Robot profiles: a bag with another robot's frame names and a detector of numeric class ids ingests with
its profile (the shipped robots/pr2_coco91.yaml) and fails clearly without one."""
from __future__ import annotations

from pathlib import Path

import pytest

from kb.errors import UsageError
from kb.ingest import IngestOptions, build_log_graph
from kb.ingest.profile import COCO80, COCO91_IDS, load_profile
from kb.ingest.reader import LogError
from kb.ingest.testing import write_bag

ROOT = Path(__file__).resolve().parents[3]
PR2 = ROOT / "robots" / "pr2_coco91.yaml"


@pytest.fixture(scope="module")
def pr2_bag(sim_log, tmp_path_factory) -> Path:
    """The sim's messages as a PR2's ROS 1 bag: base frame base_footprint, COCO category ids for labels,
    and the detector's own label for cups."""
    ids = {name: str(i) for i, name in zip(COCO91_IDS, COCO80)}
    ids["cup"] = "my_mug"
    return write_bag(sim_log, tmp_path_factory.mktemp("pr2") / "pr2.bag", ros1=True,
                     frames={"base_link": "base_footprint"}, labels=ids)


def as_robot(built, robot: str) -> set[str]:
    r = built.report
    text = built.ntriples.decode().replace(r.log_id, "LOG").replace(f"/robot/{robot}>", "/robot/ROBOT>")
    return {line for line in text.splitlines() if "#logFile>" not in line and not line.startswith(
        "<https://w3id.org/tidykb/id/robot/ROBOT> <http://www.w3.org/2000/01/rdf-schema#label>")}


def test_coco_tables() -> None:
    coco91 = dict(zip(COCO91_IDS, COCO80))
    assert (coco91[1], coco91[44], coco91[47], coco91[90]) == ("person", "bottle", "cup", "toothbrush")
    assert (COCO80[0], COCO80[39], COCO80[79]) == ("person", "bottle", "toothbrush")
    assert 12 not in coco91 and 91 not in coco91


def test_a_pr2_bag_fails_clearly_without_its_profile(pr2_bag, labels) -> None:
    with pytest.raises(LogError) as caught:
        build_log_graph(pr2_bag, labels)
    text = str(caught.value)
    assert "'base_link' never in its TF" in text and "base_footprint" in text
    with pytest.raises(LogError) as caught:  # the frame given, the labels still unknown
        build_log_graph(pr2_bag, labels, IngestOptions(base_frame="base_footprint"))
    text = str(caught.value)
    assert "labels no ontology class has: '" in text and "'44'" in text and "--profile" in text


def test_a_pr2_bag_ingests_with_its_profile_as_the_sim_log(pr2_bag, sim_log, labels) -> None:
    profile = load_profile(PR2)
    built = build_log_graph(pr2_bag, profile.labels(labels), profile.options(IngestOptions()))
    reference = build_log_graph(sim_log, labels)
    assert built.report.placed == reference.report.placed > 50 and not built.report.unknown_labels
    assert "<https://w3id.org/tidykb/id/robot/pr2>" in built.ntriples.decode()
    assert as_robot(built, "pr2") == as_robot(reference, "robot")


def test_the_sim_profile_changes_only_the_robot(sim_log, labels) -> None:
    profile = load_profile(ROOT / "robots" / "sim.yaml")
    built = build_log_graph(sim_log, profile.labels(labels), profile.options(IngestOptions()))
    reference = build_log_graph(sim_log, labels)
    assert as_robot(built, "sim-robot") == as_robot(reference, "robot")


def test_a_profile_reading_other_topics_skips_the_detections(sim_log, labels, tmp_path) -> None:
    path = tmp_path / "p.yaml"
    path.write_text("topics:\n  detections: [/front_camera/detections]\n")
    profile = load_profile(path)
    built = build_log_graph(sim_log, profile.labels(labels), profile.options(IngestOptions()))
    assert built.report.detections == 0 and built.report.unknown_topics["/detections"] > 0


@pytest.mark.parametrize("text, complaint", [
    ("frame:\n  map: map\n", "unknown key frame"),
    ("frames:\n  bases: base_footprint\n", "unknown key frames.bases"),
    ("labels:\n  ids: coco90\n", "labels.ids is 'coco90'"),
    ("labels:\n  map:\n    my_mug: mug_of_tea\n", "'my_mug' -> 'mug_of_tea'"),
    ("labels:\n  map:\n    my_mug: tidy:NoSuchClass\n", "neither a COCO name nor an ontology class"),
    ("frames: [map]\n", "frames must be a mapping"),
    ("- a list\n", "a YAML mapping"),
])
def test_a_bad_profile_is_an_error_naming_the_key(tmp_path, labels, text, complaint) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(UsageError, match=complaint.replace("(", r"\(").replace("[", r"\[")):
        load_profile(path).labels(labels)


def test_the_cli_takes_a_profile_and_explicit_flags_override_it(pr2_bag, tmp_path) -> None:
    import subprocess
    import sys

    def cli(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "tidykb.cli", "--store", str(tmp_path / "store"), *args],
                              cwd=ROOT, capture_output=True, text=True, timeout=300)

    refused = cli("ingest", str(pr2_bag))
    assert refused.returncode == 1 and "never in its TF" in refused.stderr
    overridden = cli("ingest", "--profile", str(PR2), "--base-frame", "base_link", str(pr2_bag))
    assert overridden.returncode == 1 and "'base_link' never in its TF" in overridden.stderr
    done = cli("ingest", "--profile", str(PR2), str(pr2_bag))
    assert done.returncode == 0, done.stderr
    assert "unknown labels" not in done.stderr
    bad = cli("ingest", "--profile", str(tmp_path / "missing.yaml"), str(pr2_bag))
    assert bad.returncode == 2 and "cannot read the robot profile" in bad.stderr


def test_a_depth_topic_paired_with_a_detection_stream(render_log, labels, tmp_path) -> None:
    """The depth image registered to the RGB camera but stamped with a frame of its own: unpaired, no
    detection finds its depth image; paired by the profile, every one is placed as in the original."""
    path, truth = render_log
    reference = build_log_graph(path, labels)
    assert reference.report.placed == len(truth.detections) - reference.report.dropped["unknown label"] > 0
    bag = write_bag(path, tmp_path / "depth", topic_frames={
        "/camera/depth/image_raw": {"camera_optical_frame": "camera_depth_optical_frame"}})
    with pytest.raises(LogError, match="no depth image at its time"):
        build_log_graph(bag, labels)
    profile_path = tmp_path / "paired.yaml"
    profile_path.write_text("topics:\n  depth:\n    /detections: /camera/depth/image_raw\n")
    profile = load_profile(profile_path)
    built = build_log_graph(bag, profile.labels(labels), profile.options(IngestOptions()))
    assert built.report.placed == reference.report.placed
    assert as_robot(built, "robot") == as_robot(reference, "robot")
