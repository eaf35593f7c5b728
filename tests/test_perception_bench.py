"""``falter perception-bench`` on a few frames: the report's numbers are the command's scoring."""

from __future__ import annotations

import pytest

from falter_gym.cli import main
from falter_gym.perception.bench import TABLE_COLUMNS, collect_frames, evaluate, parse_table, techniques
from falter_gym.perception.metrics import Counts

ARGS = ["--frames", "4", "--every", "3", "--per-episode", "2", "--seed", "1000000"]


@pytest.fixture(scope="module")
def bench_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    report, figure = out / "perception.md", out / "figures" / "panel.png"
    assert main(["perception-bench", *ARGS, "--out", str(report), "--figure", str(figure)]) == 0
    return report, figure


def test_bench_writes_a_parsable_table_and_a_png(bench_run):
    report, figure = bench_run
    text = report.read_text()
    assert "falter perception-bench --frames 4 --every 3 --per-episode 2 --seed 1000000" in text
    assert "(figures/panel.png)" in text
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = parse_table(text)
    assert [(r["technique"], r["stream"]) for r in rows] == [(t.name, t.stream) for t in techniques()]
    assert all(set(r) == set(TABLE_COLUMNS) for r in rows)
    for r in rows:
        c = Counts(int(r["TP"]), int(r["FP"]), int(r["FN"]))
        assert r["precision"] == f"{c.precision:.3f}" and r["recall"] == f"{c.recall:.3f}"
        assert r["F1"] == f"{c.f1:.3f}" and r["FP/frame"] == f"{c.fp / 4:.2f}"
        assert float(r["ms/frame"]) > 0.0
    assert not list(figure.parent.glob(".*tmp"))  # atomic writes leave no temporary files


def test_bench_numbers_are_the_metric_functions_on_the_same_frames(bench_run):
    """Re-sampling the same frames (deterministic under the seeds) and scoring them reproduces the table."""
    rows = parse_table(bench_run[0].read_text())
    frames = collect_frames(4, every=3, per_episode=2)
    assert len(frames) == 4 and len({f.seed for f in frames}) == 2 and frames[0].rgb.shape == (240, 320, 3)
    results = evaluate(frames, techniques())
    assert [(int(r["TP"]), int(r["FP"]), int(r["FN"])) for r in rows] == [
        (x.counts.tp, x.counts.fp, x.counts.fn) for x in results
    ]
    total_truth = {x.counts.tp + x.counts.fn for x in results}
    assert len(total_truth) == 1 and total_truth.pop() > 0  # every technique is scored on the same truth


def test_bench_rejects_bad_arguments(capsys):
    with pytest.raises(SystemExit):
        main(["perception-bench", "--frames", "0"])
    assert "must be an integer >= 1" in capsys.readouterr().err
    with pytest.raises(ValueError, match="every must be >= 1"):
        collect_frames(1, every=0)
