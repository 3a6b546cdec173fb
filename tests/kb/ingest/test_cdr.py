"""The hand-written CDR decoders give exactly what mcap_ros2's generic decoder gives, on every message of
logs written by the real writers (the sim's fast-mode day, test logs in 3D and 2D/depth mode), and refuse
what does not decode; a non-standard schema takes the generic path."""
from __future__ import annotations

from pathlib import Path

import pytest
from mcap_ros2.decoder import DecoderFactory

from kb.ingest import cdr, msgdefs
from kb.ingest.reader import LogReader
from kb.ingest.testing import Patrol, write_patrol_log
from tests.kb.ingest.conftest import OBJECTS


def _both(path: Path) -> tuple[int, dict[str, int]]:
    """Decode every message of a log both ways and compare; returns (messages, per-type counts)."""
    reader, factory, seen = LogReader(path), DecoderFactory(), {}
    for msg in reader:
        name = cdr.canonical(msg.type)
        if name not in cdr.FAST:
            continue
        schema = reader.schemas[reader.channels[msg.channel_id].schema_id]
        assert cdr.fits(name, schema.data.decode()), name
        generic = factory.decoder_for("cdr", schema)(msg.data)
        fast = cdr.FAST[name](msg.data)
        if name in cdr.CONVERT:
            assert fast == cdr.CONVERT[name](generic), (name, msg.index)
        else:  # CameraInfo, Image: the fields ingest reads
            assert fast.header.frame_id == generic.header.frame_id
            assert (fast.header.stamp.sec, fast.header.stamp.nanosec) == (generic.header.stamp.sec,
                                                                         generic.header.stamp.nanosec)
            fields = ("height", "width", "distortion_model", "d", "k", "r", "p") if name.endswith("CameraInfo") \
                else ("height", "width", "encoding", "is_bigendian", "step", "data")
            for f in fields:
                a, b = getattr(fast, f), getattr(generic, f)
                assert (bytes(a) if f == "data" else list(a) if f in "dkrp" else a) == \
                       (bytes(b) if f == "data" else list(b) if f in "dkrp" else b), (name, f)
        assert reader.values(msg) == fast or name not in cdr.CONVERT
        seen[name] = seen.get(name, 0) + 1
    return sum(seen.values()), seen


def test_fast_decoders_match_mcap_ros2_on_test_logs(tmp_path: Path) -> None:
    fast3d, render = tmp_path / "fast.mcap", tmp_path / "render.mcap"
    write_patrol_log(fast3d, OBJECTS, mode="3d")
    write_patrol_log(render, OBJECTS[:3], mode="2d", patrol=Patrol(duration_s=6.0))
    _, seen3d = _both(fast3d)
    _, seen2d = _both(render)
    assert {"tf2_msgs/msg/TFMessage", "vision_msgs/msg/Detection3DArray"} <= set(seen3d)
    assert {"vision_msgs/msg/Detection2DArray", "sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo"} <= set(seen2d)


def test_fast_decoders_match_mcap_ros2_on_a_sim_day(tmp_path: Path) -> None:
    record = pytest.importorskip("sim.record")
    summary = record.record_days(tmp_path / "sim", days=1, seed=0, mode="fast")
    total = 0
    for f in summary.files:
        n, seen = _both(Path(f))
        total += n
        assert {"tf2_msgs/msg/TFMessage", "vision_msgs/msg/Detection3DArray", "std_msgs/msg/String",
                "sensor_msgs/msg/CameraInfo"} <= set(seen)
    assert total > 100


@pytest.mark.parametrize("name", sorted(cdr.FAST))
def test_truncated_payloads_raise(name: str, tmp_path: Path) -> None:
    path = tmp_path / "log.mcap"
    write_patrol_log(path, OBJECTS, mode="2d" if name.endswith(("2DArray", "Image", "CameraInfo")) else "3d",
                     patrol=Patrol(duration_s=6.0))
    reader = LogReader(path)
    payload = next((m.data for m in reader if cdr.canonical(m.type) == name), None)
    if payload is None:
        pytest.skip(f"no {name} in the test log")
    cut = False
    for end in range(4, len(payload), max(1, len(payload) // 50)):
        try:
            cdr.FAST[name](payload[:end])
        except Exception:  # noqa: BLE001 - struct.error or a UnicodeDecodeError, as the generic decoder
            cut = True
    assert cut


def test_schema_check_accepts_the_standard_layout_and_refuses_others() -> None:
    text = msgdefs.schema_text("vision_msgs/msg/Detection3DArray")
    assert cdr.fits("vision_msgs/msg/Detection3DArray", text)
    commented = "# a comment\n" + text.replace("float64 score", "float64 score  # confidence")
    assert cdr.fits("vision_msgs/msg/Detection3DArray", commented)
    # vision_msgs 3.x: no nested hypothesis -> a different layout, decoded generically
    older = text.replace("ObjectHypothesis hypothesis", "string id\nfloat64 score")
    assert not cdr.fits("vision_msgs/msg/Detection3DArray", older)
    assert not cdr.fits("sensor_msgs/msg/JointState", msgdefs.schema_text("sensor_msgs/msg/JointState"))


def test_big_endian_payload_goes_the_generic_way() -> None:
    with pytest.raises(ValueError):
        cdr.decode_string(b"\x00\x00\x00\x00\x00\x00\x00\x03hi\x00")
