"""``tidykb sim``: record, truth and snapshot through the command line."""
from __future__ import annotations

import json

import cv2

from tidykb.cli import main


def test_record_then_truth(tmp_path, capsys):
    out = tmp_path / "logs"
    assert main(["-q", "sim", "record", "--days", "1", "--patrols-per-day", "2", "-o", str(out),
                 "--misplace", "bottle_2=dining_table_top"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["files"] == ["day00_2026-01-05.mcap"] and summary["detections"] > 0
    assert main(["sim", "truth", str(out)]) == 0
    truth = json.loads(capsys.readouterr().out)
    assert truth["final_misplacements"] == [{"object": "bottle_2", "region": "dining_table_top"}]
    assert "classes" in truth["habits"] and truth["localization"] == "realistic"
    assert main(["sim", "truth"]) == 0
    assert "bottle" in json.loads(capsys.readouterr().out)["habits"]["classes"]


def test_usage_errors(tmp_path, capsys):
    assert main(["-q", "sim", "record", "--days", "1", "-o", str(tmp_path), "--misplace", "nothing"]) == 2
    assert main(["-q", "sim", "record", "--days", "1", "-o", str(tmp_path), "--misplace", "bottle_1=moon"]) == 2
    assert main(["sim", "truth", str(tmp_path / "missing")]) == 2


def test_a_misplacement_into_a_full_region_is_one_line_and_leaves_no_half_written_day(tmp_path, capsys):
    """Five objects left on one small shelf top: the last patrol finds no room for one of them. The
    command says which, in one line, exits 2 (usage), and leaves only the complete days it wrote."""
    objects = ["book_1", "bowl_1", "cup_1", "remote_1", "banana_1", "laptop_1"]
    out = tmp_path / "logs"
    argv = ["-q", "sim", "record", "--days", "2", "--mode", "fast", "-o", str(out)]
    for obj in objects:
        argv += ["--misplace", f"{obj}=entrance_shelf_top"]
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert "entrance_shelf_top has no free spot for" in err and "choose another region" in err
    assert any(f"--misplace {o}=entrance_shelf_top" in err for o in objects)
    assert sorted(p.name for p in out.iterdir()) == ["day00_2026-01-05.mcap"]  # day 1 unfinished: removed
    from mcap.reader import make_reader

    with open(out / "day00_2026-01-05.mcap", "rb") as fh:
        assert make_reader(fh).get_summary() is not None  # the complete day still reads


def test_snapshot(tmp_path):
    png = tmp_path / "home.png"
    assert main(["-q", "sim", "snapshot", "-o", str(png), "--width", "320", "--height", "240"]) == 0
    img = cv2.imread(str(png))
    assert img.shape == (240, 320, 3)
    assert img.std() > 20  # a picture, not a blank frame
