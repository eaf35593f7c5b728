"""The `falter` console script."""

from __future__ import annotations

import re

import pytest

from falter_gym.cli import build_parser, main


def test_demo_prints_episode_metrics(capsys):
    assert main(["demo", "--episodes", "2", "--config", "easy"]) == 0
    out = capsys.readouterr().out
    assert len(re.findall(r"^ *100000[01] ", out, flags=re.M)) == 2
    m = re.search(r"mean: success ([0-9.]+), collision ([0-9.]+)", out)
    assert m and 0.0 <= float(m.group(1)) <= 1.0 and float(m.group(1)) + float(m.group(2)) <= 1.0


def test_expert_command_reports_spl(capsys):
    assert main(["expert", "--episodes", "1", "--config", "easy"]) == 0
    out = capsys.readouterr().out
    m = re.search(r"mean over 1: success ([0-9.]+).*SPL ([0-9.]+)", out)
    assert m and float(m.group(2)) <= float(m.group(1))  # SPL <= success


def test_unknown_env_id_is_rejected():
    with pytest.raises(SystemExit):
        build_parser().parse_args(["demo", "--env", "falter_gym/Nope-v0"])


def test_expert_command_saves_a_video(tmp_path, capsys):
    import cv2

    out = tmp_path / "videos" / "expert.mp4"
    assert main(["expert", "--episodes", "1", "--config", "easy", "--video", str(out)]) == 0
    cap = cv2.VideoCapture(str(out))
    n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    ok, frame = cap.read()
    cap.release()
    assert ok and frame.shape[2] == 3 and n > 5
    assert not list(out.parent.glob(".*tmp*"))  # the temporary file was renamed away
