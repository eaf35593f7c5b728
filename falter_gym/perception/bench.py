"""``falter perception-bench``: the five techniques of thesis ch. 5 against the simulator's ground truth.

The FALTER expert flies held-out ``Rooms-v0`` episodes (seeds from 10^6); every ``--every`` steps the
env renders a ground-truth frame (:meth:`FalterEnv.ground_truth`: RGB, clamped depth, per-pixel obstacle
id) from the Kinect's pose. Every technique runs on the RGB frame and on the 8-bit depth image where it
applies, and is scored against the frame's true objects (:mod:`falter_gym.perception.metrics`):
precision, recall, F1 at IoU >= 0.5, false positives per frame and milliseconds per frame. The command
writes a Markdown report with the table and a panel figure like thesis fig. 5.16 (every technique's
boxes over the same frame), both atomically.
"""

from __future__ import annotations

import argparse
import io
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np

from falter_gym.config import atomic_write_bytes, atomic_write_text
from falter_gym.perception.blobs import detect_depth_blobs
from falter_gym.perception.colour import detect_colour
from falter_gym.perception.contours import detect_contours
from falter_gym.perception.detection import Detection
from falter_gym.perception.edges import detect_edges
from falter_gym.perception.haar import DEFAULT_CASCADE, detect_haar
from falter_gym.perception.metrics import (
    DEFAULT_IOU_THRESHOLD,
    DEFAULT_MIN_TRUE_AREA,
    LABEL_WALL,
    Counts,
    TrueObject,
    assign,
    miss_kind,
    true_objects,
)

#: First seed of the held-out split (DESIGN.md "Episodes").
HELD_OUT_SEED = 1_000_000
DEFAULT_FRAMES = 200
#: Agent steps between two sampled frames (15 steps = 1 s of flight).
DEFAULT_EVERY = 5
#: Most frames taken from one episode, so that the sample spans several worlds.
DEFAULT_PER_EPISODE = 20
#: Ground-truth image size [px]: half the Kinect's 640 x 480 RGB.
DEFAULT_WIDTH, DEFAULT_HEIGHT = 320, 240
DEFAULT_REPORT = "docs/perception.md"
DEFAULT_FIGURE = "docs/figures/perception_panel.png"
#: Columns of the report's table, in order.
TABLE_COLUMNS = ("technique", "stream", "precision", "recall", "F1", "FP/frame", "ms/frame", "TP", "FP", "FN")
#: Figure size [inch] and resolution [dot/inch] of the panel.
PANEL_SIZE_IN, PANEL_DPI = (20.0, 7.6), 90
PANEL_COLUMNS = 5
#: Groups of true objects whose recall the report also lists.
RECALL_GROUPS = ("walls", "clutter", "clutter of the tracked colour")


@dataclass(frozen=True)
class Frame:
    """One sampled frame: RGB ``(H, W, 3)`` uint8, depth [m] and its 8-bit image, labels, where from, and
    the obstacle ids painted in the colour the colour technique tracks."""

    rgb: np.ndarray
    depth_m: np.ndarray
    depth_u8: np.ndarray
    labels: np.ndarray
    seed: int
    step: int
    tracked: frozenset[int] = frozenset()


def groups_of(obj: TrueObject, frame: Frame) -> list[str]:
    """The :data:`RECALL_GROUPS` a true object belongs to."""
    if obj.label == LABEL_WALL:
        return [RECALL_GROUPS[0]]
    return [RECALL_GROUPS[1]] + ([RECALL_GROUPS[2]] if obj.label in frame.tracked else [])


@dataclass(frozen=True)
class Technique:
    """A detector of ch. 5 on one stream (``"RGB"`` or ``"depth"``)."""

    name: str
    stream: str
    detect: Callable[[Frame], list[Detection]]


def techniques(cascade: str = DEFAULT_CASCADE) -> tuple[Technique, ...]:
    """Every technique on every stream it applies to (colour needs RGB, blobs need depth), defaults as
    documented in their modules; ``cascade`` is the Haar cascade file."""
    return (
        Technique("colour (HSV)", "RGB", lambda f: detect_colour(f.rgb, depth_m=f.depth_m)),
        Technique("Haar cascade", "RGB", lambda f: detect_haar(f.rgb, cascade, depth_m=f.depth_m)),
        Technique("Haar cascade", "depth", lambda f: detect_haar(f.depth_u8, cascade, depth_m=f.depth_m)),
        Technique("Canny edges", "RGB", lambda f: detect_edges(f.rgb, depth_m=f.depth_m)),
        Technique("Canny edges", "depth", lambda f: detect_edges(f.depth_u8, depth_m=f.depth_m)),
        Technique("contours", "RGB", lambda f: detect_contours(f.rgb, depth_m=f.depth_m)),
        Technique("contours", "depth", lambda f: detect_contours(f.depth_u8, depth_m=f.depth_m)),
        Technique("blobs", "depth", lambda f: detect_depth_blobs(f.depth_m)),
    )


def collect_frames(
    n_frames: int,
    every: int = DEFAULT_EVERY,
    per_episode: int = DEFAULT_PER_EPISODE,
    first_seed: int = HELD_OUT_SEED,
    env_id: str = "falter_gym/Rooms-v0",
    config: str = "default",
    expert_preset: str = "default",
    size: tuple[int, int] = (DEFAULT_WIDTH, DEFAULT_HEIGHT),
) -> list[Frame]:
    """``n_frames`` ground-truth frames, every ``every``-th step of expert-flown episodes with seeds
    ``first_seed, first_seed + 1, ...``, at most ``per_episode`` from each; ``size`` ``(W, H)`` [px]."""
    from falter_gym.baselines import FalterExpert
    from falter_gym.envs.generation import OBSTACLE_COLORS
    from falter_gym.envs.sensor import encode_depth

    for name, value in (("n_frames", n_frames), ("every", every), ("per_episode", per_episode)):
        if value < 1:
            raise ValueError(f"{name} must be >= 1, got {value}")
    env = gym.make(env_id, config=config, rgb_segmentation=True, rgb_width=size[0], rgb_height=size[1])
    base = env.unwrapped
    sensor = base.cfg.sensor
    expert = FalterExpert.from_env(env, expert_preset)
    frames: list[Frame] = []
    seed = first_seed
    try:
        while len(frames) < n_frames:
            obs, _ = env.reset(seed=seed)
            tracked = frozenset(o.obstacle_id for o in base.world.obstacles if o.color == OBSTACLE_COLORS[0])
            state, start, done, step, taken = None, np.array([True]), False, 0, 0
            while not done and taken < per_episode and len(frames) < n_frames:
                action, state = expert.predict(obs, state, start)
                start = np.array([False])
                obs, _, terminated, truncated, _ = env.step(action)
                done, step = terminated or truncated, step + 1
                if step % every == 0:
                    gt = base.ground_truth()
                    u8 = encode_depth(gt.depth_m, sensor.min_depth, sensor.max_depth)
                    frames.append(Frame(gt.rgb, gt.depth_m, u8, gt.labels, seed, step, tracked))
                    taken += 1
            seed += 1
    finally:
        env.close()
    return frames


@dataclass
class Result:
    """One technique's totals over the frames; ``detections`` per frame (for the panel); ``found``: per
    recall group, ``[matched, total]`` true objects."""

    technique: Technique
    counts: Counts = field(default_factory=Counts)
    seconds: float = 0.0
    detections: list[list[Detection]] = field(default_factory=list)
    found: dict[str, list[int]] = field(default_factory=lambda: {g: [0, 0] for g in RECALL_GROUPS})
    missed: dict[str, int] = field(default_factory=lambda: {"merged": 0, "split": 0})

    @property
    def ms_per_frame(self) -> float:
        return 1000.0 * self.seconds / max(len(self.detections), 1)

    @property
    def fp_per_frame(self) -> float:
        return self.counts.fp / max(len(self.detections), 1)


def evaluate(
    frames: Sequence[Frame],
    methods: Sequence[Technique],
    iou_threshold: float = DEFAULT_IOU_THRESHOLD,
    min_true_area: int = DEFAULT_MIN_TRUE_AREA,
) -> list[Result]:
    """Run every technique on every frame (after one untimed warm-up call each) and score it."""
    if not frames:
        raise ValueError("evaluate() needs at least one frame")
    truth = [true_objects(f.labels, f.depth_m, min_area=min_true_area) for f in frames]
    results = []
    for tech in methods:
        tech.detect(frames[0])  # warm-up: cascade loading, OpenCV's first-call allocations
        res = Result(tech)
        for frame, (targets, ignored) in zip(frames, truth):
            t0 = time.perf_counter()
            dets = tech.detect(frame)
            res.seconds += time.perf_counter() - t0
            res.detections.append(dets)
            counts, matched = assign(
                [d.box for d in dets], [t.box for t in targets], [t.box for t in ignored], iou_threshold
            )
            res.counts += counts
            for obj, hit in zip(targets, matched):
                for group in groups_of(obj, frame):
                    res.found[group][0] += int(hit)
                    res.found[group][1] += 1
                why = None if hit else miss_kind(obj.box, [d.box for d in dets])
                if why is not None:
                    res.missed[why] += 1
        results.append(res)
    return results


def table_rows(results: Sequence[Result]) -> list[list[str]]:
    """The report's table cells, one row per result, in :data:`TABLE_COLUMNS` order."""
    rows = []
    for r in results:
        c = r.counts
        rows.append(
            [
                r.technique.name,
                r.technique.stream,
                f"{c.precision:.3f}",
                f"{c.recall:.3f}",
                f"{c.f1:.3f}",
                f"{r.fp_per_frame:.2f}",
                f"{r.ms_per_frame:.2f}",
                str(c.tp),
                str(c.fp),
                str(c.fn),
            ]
        )
    return rows


def markdown_table(results: Sequence[Result]) -> str:
    """Results as a Markdown table."""
    lines = ["| " + " | ".join(TABLE_COLUMNS) + " |", "|" + "---|" * len(TABLE_COLUMNS)]
    lines += ["| " + " | ".join(row) + " |" for row in table_rows(results)]
    return "\n".join(lines)


def recall_table(results: Sequence[Result]) -> str:
    """Recall per :data:`RECALL_GROUPS` as a Markdown table (matched / total true objects)."""
    totals = results[0].found if results else {g: [0, 0] for g in RECALL_GROUPS}
    head = ["technique", "stream"] + [f"{g} ({totals[g][1]})" for g in RECALL_GROUPS]
    head += ["missed: merged", "missed: split"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in results:
        cells = [f"{m / n:.3f}" if n else "-" for m, n in (r.found[g] for g in RECALL_GROUPS)]
        cells += [str(r.missed["merged"]), str(r.missed["split"])]
        lines.append("| " + " | ".join([r.technique.name, r.technique.stream, *cells]) + " |")
    return "\n".join(lines)


def parse_table(text: str) -> list[dict[str, str]]:
    """The rows of the first :data:`TABLE_COLUMNS` table in a report, as column -> cell."""
    lines = text.splitlines()
    header = "| " + " | ".join(TABLE_COLUMNS) + " |"
    if header not in lines:
        raise ValueError("no perception table (header " + header + ") in the text")
    rows = []
    for line in lines[lines.index(header) + 2 :]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        rows.append(dict(zip(TABLE_COLUMNS, cells)))
    return rows


def panel_index(frames: Sequence[Frame], min_true_area: int = DEFAULT_MIN_TRUE_AREA) -> int:
    """The frame the panel shows: the first with the most clutter obstacles among its true objects."""
    counts = [sum(t.label >= 0 for t in true_objects(f.labels, f.depth_m, min_area=min_true_area)[0]) for f in frames]
    return int(np.argmax(counts))


def panel_png(frames: Sequence[Frame], results: Sequence[Result], index: int) -> bytes:
    """PNG bytes of fig. 5.16's review: the frame's RGB and depth with the true boxes, then every
    technique's boxes over the image it ran on."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    frame = frames[index]
    targets, ignored = true_objects(frame.labels, frame.depth_m)
    truth = [(t.box, "lime", "-") for t in targets] + [(t.box, "yellow", "--") for t in ignored]
    panels: list[tuple[str, np.ndarray, list[tuple[tuple[int, int, int, int], str, str]]]] = [
        (f"ground truth (RGB): {len(targets)}, ignored (dashed) {len(ignored)}", frame.rgb, truth),
        ("ground truth (depth, dark = near)", frame.depth_u8, truth),
    ]
    for r in results:
        image = frame.rgb if r.technique.stream == "RGB" else frame.depth_u8
        boxes = [(d.box, "red", "-") for d in r.detections[index]]
        panels.append((f"{r.technique.name} ({r.technique.stream}): {len(boxes)}", image, boxes))
    n_rows = -(-len(panels) // PANEL_COLUMNS)
    fig, axes = plt.subplots(n_rows, PANEL_COLUMNS, figsize=PANEL_SIZE_IN, squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, (title, image, boxes) in zip(axes.ravel(), panels):
        ax.imshow(image, cmap="gray", vmin=0, vmax=255)
        for (x, y, w, h), colour, style in boxes:
            ax.add_patch(
                Rectangle((x - 0.5, y - 0.5), w, h, fill=False, edgecolor=colour, linestyle=style, linewidth=1.5)
            )
        ax.set_xlim(-0.5, image.shape[1] - 0.5)
        ax.set_ylim(image.shape[0] - 0.5, -0.5)
        ax.set_title(title, fontsize=10)
    fig.suptitle(f"Object detection review (thesis fig. 5.16), seed {frame.seed} step {frame.step}", fontsize=12)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=PANEL_DPI)
    plt.close(fig)
    return buf.getvalue()


def _agrees(holds: bool) -> str:
    return "agrees" if holds else "does **not** agree"


def against_thesis(results: Sequence[Result], cascade: str = DEFAULT_CASCADE) -> str:
    """Markdown bullets that hold the measured table against ch. 5.6's conclusions; every number and
    every verdict is computed from ``results``."""
    by = {(r.technique.name, r.technique.stream): r for r in results}
    best = max(results, key=lambda r: r.counts.f1)
    lines = []
    blobs = by.get(("blobs", "depth"))
    blob_f1 = blobs.counts.f1 if blobs is not None else 0.0
    if blobs is not None:
        others = max((r.counts.f1 for r in results if r is not blobs), default=0.0)
        lines.append(
            f"- *Blob detection on depth fits best*: F1 {blob_f1:.3f} against at most {others:.3f} for the "
            f"others — {_agrees(best is blobs)}."
        )
        fn = blobs.counts.fn
        lines.append(
            f"- Where blobs fall short: they miss {fn} of {blobs.counts.tp + fn} true objects, "
            f"{blobs.missed['merged']} of them merged into a larger blob (obstacles touching each other or a wall "
            f"in the image join in the binary depth image), and raise {blobs.fp_per_frame:.2f} false positives "
            "per frame."
        )
    colour = by.get(("colour (HSV)", "RGB"))
    if colour is not None:
        m, n = colour.found[RECALL_GROUPS[2]]
        tracked = m / n if n else 0.0
        lines.append(
            f"- *Colour detection is effective, but for one colour at a time*: precision "
            f"{colour.counts.precision:.3f}, recall {tracked:.3f} on obstacles of the tracked colour but "
            f"{colour.counts.recall:.3f} on all true objects — {_agrees(tracked > colour.counts.recall)}."
        )
    if colour is not None and blobs is not None and colour.found[RECALL_GROUPS[2]][1]:
        c_m, n = colour.found[RECALL_GROUPS[2]]
        b_m = blobs.found[RECALL_GROUPS[2]][0]
        lines.append(
            f"- Where the thesis's ranking does not hold: on obstacles of the tracked colour, colour detection "
            f"finds {c_m} of {n}, blobs {b_m} (they merge them with what touches them); colour's precision "
            f"{colour.counts.precision:.3f} vs blobs' {blobs.counts.precision:.3f} — "
            + ("colour is the better detector of a known colour." if c_m > b_m else "blobs are better even there.")
        )
    haar = [r for r in results if r.technique.name == "Haar cascade"]
    if haar:
        recalls = ", ".join(f"{r.technique.stream} {r.counts.recall:.3f}" for r in haar)
        lines.append(
            f"- *The bundled Haar cascades detect human features, not obstacles*: recall {recalls} with "
            f"`{cascade}` (nothing trained; see `falter_gym/perception/haar.py`) — "
            f"{_agrees(max(r.counts.f1 for r in haar) < blob_f1)}."
        )
    edges = [r for r in results if r.technique.name in ("Canny edges", "contours")]
    if edges:
        split = sum(r.missed["split"] for r in edges)
        f1 = {
            stream: max((r.counts.f1 for r in edges if r.technique.stream == stream), default=0.0)
            for stream in ("RGB", "depth")
        }
        lines.append(
            f"- *Edges and contours give unacceptable results* (ch. 5.4): F1 at most {max(f1.values()):.3f}, up to "
            f"{max(r.fp_per_frame for r in edges):.2f} false positives per frame, {split} misses where several "
            f"broken pieces lie inside one object (fig. 5.13) — {_agrees(max(f1.values()) < blob_f1)}. "
            f"*Contours on depth are better than on RGB*: F1 {f1['depth']:.3f} vs {f1['RGB']:.3f} — "
            f"{_agrees(f1['depth'] > f1['RGB'])}."
        )
    return "\n".join(lines)


def report(
    results: Sequence[Result], frames: Sequence[Frame], command: str, figure: str, cascade: str = DEFAULT_CASCADE
) -> str:
    """The Markdown report: how it was made, the table, the figure and the ranking by F1."""
    ranked = sorted(results, key=lambda r: r.counts.f1, reverse=True)
    best = ranked[0]
    seeds = sorted({f.seed for f in frames})
    ranking = ", ".join(f"{r.technique.name} ({r.technique.stream}) {r.counts.f1:.3f}" for r in ranked)
    h, w = frames[0].labels.shape
    return f"""# Perception: the obstacle-detection techniques of thesis ch. 5, measured

Written by `{command}` — do not edit by hand; rerun the command.

{len(frames)} frames ({w} x {h} px) from {len(seeds)} held-out `Rooms-v0` episodes (seeds {seeds[0]}-{seeds[-1]})
flown by the FALTER expert, one every few steps. Ground truth from the simulator's segmentation mask
(`rgb_segmentation=True`, `FalterEnv.ground_truth()`): every clutter obstacle and every connected wall
region with at least {DEFAULT_MIN_TRUE_AREA} px closer than 3.0 m (the range of the binary depth image and of
the planner) is a true object, boxed by those pixels; objects seen only farther away are ignored
(a detection matching one counts neither way). A detection is a true positive at IoU >= 0.5
(one-to-one, greedy). "depth" is the clamped depth of the same render (same pose and pixel grid as the
RGB frame and the mask, noise-free; the expert itself flew on the 64 x 48 ray-cast observation) as an
8-bit image (0.9 m -> 0, 3.0 m -> 255); blobs run on the binary depth image. ms/frame: one detector call on one frame, CPU, shared machine.
Parameters are the modules' documented defaults (Canny threshold 100 after the 5x5 Gaussian of eq. 5.1,
HSV range of the tracked red, Haar cascade `{cascade}`).

{markdown_table(results)}

Recall by kind of true object (in brackets: how many over all frames). The colour technique tracks one
colour (ch. 5.6: "constrained to the detection of one color at a time"); its last column is its fair test.

{recall_table(results)}

Ranking by F1: {ranking}. Best: **{best.technique.name} ({best.technique.stream})**.

Against the thesis's conclusions (ch. 5.6):

{against_thesis(results, cascade)}

![every technique's boxes over the same frame]({figure})
"""


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text}")
    return value


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``perception-bench`` on the ``falter`` command's subparsers."""
    p = subparsers.add_parser(
        "perception-bench", help="score the ch. 5 obstacle detectors against ground truth; write a report + figure"
    )
    p.add_argument("--frames", type=positive_int, default=DEFAULT_FRAMES, help="frames to sample")
    p.add_argument("--every", type=positive_int, default=DEFAULT_EVERY, help="agent steps between frames")
    p.add_argument("--per-episode", type=positive_int, default=DEFAULT_PER_EPISODE, help="most frames per episode")
    p.add_argument("--seed", type=int, default=HELD_OUT_SEED, help="first episode seed (held-out split: 10^6)")
    p.add_argument("--config", default="default", help="env preset or YAML path")
    p.add_argument("--preset", default="default", help="expert preset")
    p.add_argument("--width", type=positive_int, default=DEFAULT_WIDTH, help="ground-truth image width [px]")
    p.add_argument("--height", type=positive_int, default=DEFAULT_HEIGHT, help="ground-truth image height [px]")
    p.add_argument("--haar-cascade", default=DEFAULT_CASCADE, help="bundled cascade file name or XML path")
    p.add_argument("--out", default=DEFAULT_REPORT, help="Markdown report path")
    p.add_argument("--figure", default=DEFAULT_FIGURE, help="PNG panel path")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Sample frames, score every technique, print the table, write the report and the panel."""
    frames = collect_frames(
        args.frames,
        args.every,
        args.per_episode,
        args.seed,
        config=args.config,
        expert_preset=args.preset,
        size=(args.width, args.height),
    )
    results = evaluate(frames, techniques(args.haar_cascade))
    out, figure = Path(args.out), Path(args.figure)
    command = (
        f"falter perception-bench --frames {args.frames} --every {args.every} --per-episode {args.per_episode} "
        f"--seed {args.seed} --width {args.width} --height {args.height}"
    )
    if args.config != "default" or args.preset != "default" or args.haar_cascade != DEFAULT_CASCADE:
        command += f" --config {args.config} --preset {args.preset} --haar-cascade {args.haar_cascade}"
    atomic_write_bytes(figure, panel_png(frames, results, panel_index(frames)))
    atomic_write_text(out, report(results, frames, command, os.path.relpath(figure, out.parent), args.haar_cascade))
    print(markdown_table(results))
    print(f"report: {out}, figure: {figure}")
    return 0
