"""Throughput of the falter_gym environment on one CPU core (issue 6), in one run.

Prints, each as the median and spread (inter-quartile range, min-max) over ``--repeats`` repeats:

* ``Rooms-v0`` agent steps/s with random actions, resets included (64x48 depth, 15 Hz, one process);
* the same with the FALTER expert choosing the actions (``falter_gym.baselines.FalterExpert``; the row
  says "unavailable" when it cannot be imported);
* ``reset()`` [ms] with a fresh procedural world (median over single resets, each a new seed);
* one depth frame [ms] per backend (``raycast``, ``tiny``) from poses of real episodes;
* the raw limit: the env's 16 physics substeps alone (controller + forces + contact test +
  ``stepSimulation``, as ``FalterEnv.step`` runs them) plus one ray-cast depth frame alone, measured in
  the same process; also bare ``stepSimulation`` x 16 + one frame, for reference;
* the ratio env / limit; the limit above is the median of hovering physics (where the contact test
  rarely queries Bullet) and the median frame, while the env's steps/s is steps over total time, a
  mean over real episodes: so the limit is measured once more as the *mean* physics in the states
  random-action episodes visit (replayed from recorded poses, velocities and commands) plus the mean
  frame over the episode poses, and the ratio env / that limit printed beside it;
* the reply a ``SubprocVecEnv`` worker pickles every step (obs, reward, done, info): its size and its
  pickle + unpickle time on the pinned core (no second process: the per-step IPC payload cost);
* 2-process ``SubprocVecEnv`` (``"falter_gym:falter_gym/Rooms-v0"``) total steps/s and its scaling over
  one process (the plain loop) and over a 1-worker ``SubprocVecEnv``; the same for 2 envs in
  ``falter_gym.agents.vec_env.InlineSubprocVecEnv`` (env 0 in the main process, 1 worker); for reference, two independent
  single-env processes pinned to two cores at the same time (no IPC at all): what the machine allows;
  and a ``SubprocVecEnv`` of a no-work env with the same spaces and info: the IPC round trip alone;
* ``GroupedSubprocVecEnv(inline=True, spin_s=SPIN_S)``: the first group stepped by the main process
  and both processes polling the pipe instead of sleeping in ``recv``, with 1 and with
  ``--envs-per-worker`` envs per process; and the latter over the two independent processes of the
  same repeat (how much of what the machine allows that VecEnv delivers), and against the same
  VecEnv with ``prepare_worlds=False`` (every auto-reset generates its world; by default a process
  prepares its envs' next worlds while it waits).

Everything except the multi-process rows runs pinned to one core (``os.sched_setaffinity``); BLAS
and OpenMP thread pools are limited to one thread, set before numpy is imported (spinning pool threads
would share the pinned core). On a shared machine, run it when the cores are idle: other processes on
the pinned core show up as a wide spread; rerun then.

Usage::

    PYTHONPATH=. python benchmarks/env_throughput.py [--core 1] [--repeats 5] [--steps 3000]
        [--no-expert] [--no-vec]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import pickle  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from importlib.metadata import version  # noqa: E402
from typing import TYPE_CHECKING  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import pybullet as pb  # noqa: E402

import falter_gym  # noqa: E402,F401  (registers the ids)

if TYPE_CHECKING:  # stable_baselines3 (torch) is imported by the VecEnv rows only
    from stable_baselines3.common.vec_env import VecEnv

ENV_ID = "falter_gym/Rooms-v0"
SPIN_S = 0.005  # [s] pipe polling of the grouped-spin rows: longer than a step plus the caller's work


# ---------------------------------------------------------------------------------------------- utils
class Row:
    """One printed metric: values of the repeats and how to show them."""

    def __init__(self, name: str, unit: str, values: list[float], digits: int = 1, note: str = "") -> None:
        self.name, self.unit, self.values, self.digits, self.note = name, unit, values, digits, note

    def line(self) -> str:
        if not self.values:
            return f"{self.name:<52} {'unavailable':>10}  {self.note}"
        v = sorted(self.values)
        med = statistics.median(v)
        q1, q3 = (np.percentile(v, 25), np.percentile(v, 75)) if len(v) > 1 else (v[0], v[0])
        d = self.digits
        spread = f"IQR {q1:.{d}f}-{q3:.{d}f}, range {v[0]:.{d}f}-{v[-1]:.{d}f}, n={len(v)}"
        return f"{self.name:<52} {med:>10.{d}f} {self.unit:<8} ({spread}) {self.note}".rstrip()


def pin(core: int) -> None:
    os.sched_setaffinity(0, {core})


def make_env(**overrides: object) -> gym.Env:
    return gym.make(ENV_ID, **overrides)


def random_actions(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (n, 4)).astype(np.float32)


def run_steps(env: gym.Env, n: int, seed: int, policy: Callable | None = None) -> tuple[float, int]:
    """Agent steps/s over ``n`` steps (resets included, each episode a new seed); returns (rate, resets)."""
    actions = random_actions(n, seed)
    obs, _ = env.reset(seed=seed)
    state, start = None, np.array([True])
    resets = 0
    t0 = time.perf_counter()
    for i in range(n):
        if policy is None:
            a = actions[i]
        else:
            a, state = policy(obs, state=state, episode_start=start, deterministic=True)
        obs, _, terminated, truncated, _ = env.step(a)
        start = np.array([terminated or truncated])
        if terminated or truncated:
            resets += 1
            obs, _ = env.reset(seed=seed + 1 + resets)
    return n / (time.perf_counter() - t0), resets


# ---------------------------------------------------------------------------------------------- parts
def bench_reset(env: gym.Env, n: int, seed: int) -> list[float]:
    """Per-reset times [ms], each reset a fresh procedural world."""
    out = []
    for k in range(n):
        t0 = time.perf_counter()
        env.reset(seed=seed + k)
        out.append((time.perf_counter() - t0) * 1e3)
    return out


def episode_poses(env: gym.Env, n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Camera poses from random-action episodes in the world of ``seed`` (restarted there after each
    episode): the places a depth frame is really rendered from."""
    base = env.unwrapped
    poses = []
    env.reset(seed=seed)
    actions = random_actions(n, seed)
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        poses.append(base.camera_pose())
        if term or trunc:
            env.reset(seed=seed)
    return poses


def bench_depth(
    env: gym.Env, poses: list, repeats: int, statistic: Callable[[list[float]], float] = statistics.median
) -> list[float]:
    """``statistic`` (median) of the time [ms] of one frame (backend z-depth + clamping) over ``poses``,
    once per repeat."""
    sensor = env.unwrapped.sensor
    out = []
    for _ in range(repeats):
        t = []
        for origin, rot in poses:
            t0 = time.perf_counter()
            sensor.capture(origin, rot)
            t.append(time.perf_counter() - t0)
        out.append(statistic(t) * 1e3)
    return out


def physics_step(base: gym.Env, v: tuple[float, float, float], w: float) -> bool:
    """One agent step's physics, exactly ``FalterEnv.step``'s inner loop: ``n_substeps`` x (controller +
    forces + contact test + ``stepSimulation``) toward velocity ``v`` [m/s] and yaw rate ``w`` [rad/s];
    returns whether it ended touching a primitive."""
    copter, scene, c, body = base.copter, base.scene, base.client, base.copter.body_id
    for _ in range(base.n_substeps):
        pos = copter.apply_step(v, w)
        touching = scene.touching(body, pos)
        pb.stepSimulation(physicsClientId=c)
        if touching:
            return True
    return False


def bench_physics(env: gym.Env, n_agent_steps: int, seed: int) -> tuple[list[float], list[float]]:
    """Time [ms] of one agent step's physics alone: ``n_substeps`` x (controller + forces + contact test +
    stepSimulation), exactly the env's inner loop, and bare ``stepSimulation`` x ``n_substeps``.
    Commands are random hover-ish set-points; the copter is re-placed at the start when it leaves."""
    base = env.unwrapped
    env.reset(seed=seed)
    copter, c = base.copter, base.client
    start, yaw = tuple(base.world.start), base.world.start_yaw
    rng = np.random.default_rng(seed)
    full, bare = [], []
    for _ in range(n_agent_steps):
        v = tuple(float(x) for x in rng.uniform(-0.5, 0.5, 3))
        w = float(rng.uniform(-0.5, 0.5))
        t0 = time.perf_counter()
        touching = physics_step(base, v, w)
        t1 = time.perf_counter()
        for _ in range(base.n_substeps):
            pb.stepSimulation(physicsClientId=c)
        t2 = time.perf_counter()
        full.append((t1 - t0) * 1e3)
        bare.append((t2 - t1) * 1e3)
        if np.linalg.norm(np.asarray(copter.position()) - start) > 1.0 or touching:
            copter.reset(start, yaw)
    return full, bare


def bench_physics_episodes(env: gym.Env, n_agent_steps: int, seed: int) -> list[float]:
    """Time [ms] of one agent step's physics alone (the loop of :func:`bench_physics`) in the states that
    random-action episodes really visit: each episode's pre-step states (pose, velocities) and commands
    are recorded, and before the next reset the copter is put back into each of them and the loop
    timed with that step's command. Near obstacles the contact test queries Bullet's closest points,
    while hovering at the start it rarely does: this is the physics of the env's own workload."""
    base = env.unwrapped
    cfg = base.cfg
    copter, c = base.copter, base.client
    out: list[float] = []
    records: list[tuple] = []

    def replay() -> None:
        body = copter.body_id
        for pos, orn, lin, ang, v, w in records:
            pb.resetBasePositionAndOrientation(body, pos, orn, physicsClientId=c)
            pb.resetBaseVelocity(body, lin, ang, physicsClientId=c)
            t0 = time.perf_counter()
            physics_step(base, v, w)
            out.append((time.perf_counter() - t0) * 1e3)
        records.clear()

    env.reset(seed=seed)
    for i, a in enumerate(random_actions(n_agent_steps, seed)):
        body = copter.body_id
        pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=c)
        lin, ang = pb.getBaseVelocity(body, physicsClientId=c)
        yaw = copter.kinematics().yaw
        cy, sy = np.cos(yaw), np.sin(yaw)
        vf, vl, vu = (cfg.max_speed * float(x) for x in a[:3])  # the env's mapping of the action
        v_cmd = (float(cy * vf - sy * vl), float(sy * vf + cy * vl), vu)
        records.append((pos, orn, lin, ang, v_cmd, cfg.max_yaw_rate * float(a[3])))
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            replay()
            env.reset(seed=seed + 1 + i)
    replay()
    return out


def bench_payload(env: gym.Env, n: int, seed: int) -> tuple[list[int], list[float], list[float]]:
    """What a ``SubprocVecEnv`` worker sends back per step, on random-action episodes: the message
    ``(obs, reward, done, info, reset_info)`` as stable_baselines3's worker builds it (auto-reset
    included), pickled with ``ForkingPickler`` as ``multiprocessing.Connection.send`` does. Per step:
    its size [bytes], its pickle + unpickle time [us], and the info's share of that time [us]."""
    from multiprocessing.reduction import ForkingPickler

    sizes, whole, info_part = [], [], []
    env.reset(seed=seed)
    for i, a in enumerate(random_actions(n, seed)):
        obs, reward, terminated, truncated, info = env.step(a)
        done = terminated or truncated
        info["TimeLimit.truncated"] = truncated and not terminated
        reset_info: dict = {}
        if done:
            info["terminal_observation"] = obs
            obs, reset_info = env.reset(seed=seed + 1 + i)
        t0 = time.perf_counter()
        data = ForkingPickler.dumps((obs, reward, done, info, reset_info))
        pickle.loads(data)
        t1 = time.perf_counter()
        pickle.loads(ForkingPickler.dumps(info))
        t2 = time.perf_counter()
        sizes.append(len(data))
        whole.append((t1 - t0) * 1e6)
        info_part.append((t2 - t1) * 1e6)
    return sizes, whole, info_part


def _make_rooms() -> gym.Env:
    return gym.make("falter_gym:falter_gym/Rooms-v0")


def bench_subproc(n_envs: int, n_steps: int, seed: int, kind: str = "subproc", n_workers: int = 2) -> float:
    """Total agent steps/s of a vectorised ``Rooms-v0`` with ``n_envs`` envs (processes scheduled by the OS
    over the process's cores), random actions, auto-resets included. ``kind``: ``subproc`` (SB3's
    ``SubprocVecEnv``, one worker per env), ``inline`` (falter_gym's ``InlineSubprocVecEnv``: env 0 in
    this process, stepped while the ``n_envs - 1`` workers step) or ``grouped`` (falter_gym's
    ``GroupedSubprocVecEnv``: the envs split over ``n_workers`` processes) or ``grouped-spin`` (the same
    with the first group stepped by this process and both sides polling the pipe for ``SPIN_S``: the
    ``n_workers`` processes include this one; its worlds prepared while a process waits, as by default)
    or ``grouped-spin-unprepared`` (the same without preparing worlds: every reset generates its world).
    ``n_steps`` counts steps of the vectorised env."""
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from falter_gym.agents.vec_env import GroupedSubprocVecEnv, InlineSubprocVecEnv

    fns = [_make_rooms] * n_envs
    if kind == "grouped":
        venv = GroupedSubprocVecEnv(fns, n_workers)
    elif kind in ("grouped-spin", "grouped-spin-unprepared"):
        prepare = kind == "grouped-spin"
        venv = GroupedSubprocVecEnv(fns, n_workers, inline=True, spin_s=SPIN_S, prepare_worlds=prepare)
    else:
        venv = {"subproc": SubprocVecEnv, "inline": InlineSubprocVecEnv}[kind](fns)
    return vec_rate(venv, n_steps, seed)


def vec_rate(venv: VecEnv, n_steps: int, seed: int) -> float:
    """Total agent steps/s of ``venv`` over ``n_steps`` VecEnv steps of random actions (auto-resets
    included), after 50 warm-up steps (numba caches loaded, first worlds built); closes ``venv``."""
    try:
        venv.seed(seed)
        venv.reset()
        actions = random_actions(n_steps * venv.num_envs, seed).reshape(n_steps, venv.num_envs, 4)
        for a in actions[:50]:
            venv.step(a)
        t0 = time.perf_counter()
        for a in actions[50:]:
            venv.step(a)
        return (n_steps - 50) * venv.num_envs / (time.perf_counter() - t0)
    finally:
        venv.close()


class _ConstantEnv(gym.Env):
    """The spaces and info keys of ``Rooms-v0`` but no work: a ``SubprocVecEnv`` of it measures the
    cost of the inter-process round trip alone."""

    def __init__(self) -> None:
        real = make_env()
        self.observation_space, self.action_space = real.observation_space, real.action_space
        self._obs, info = real.reset(seed=0)
        self._info = dict(info)
        real.close()

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        return self._obs, dict(self._info)

    def step(self, action: np.ndarray) -> tuple[dict, float, bool, bool, dict]:
        return self._obs, 0.0, False, False, dict(self._info)


def bench_subproc_constant(n_envs: int, n_steps: int) -> float:
    """Total steps/s of a ``SubprocVecEnv`` of :class:`_ConstantEnv` (the IPC ceiling)."""
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = SubprocVecEnv([_ConstantEnv] * n_envs)
    try:
        venv.reset()
        a = np.zeros((n_envs, 4), np.float32)
        for _ in range(100):
            venv.step(a)
        t0 = time.perf_counter()
        for _ in range(n_steps):
            venv.step(a)
        return n_steps * n_envs / (time.perf_counter() - t0)
    finally:
        venv.close()


def bench_dummy(n_envs: int, n_steps: int, seed: int) -> float:
    """Total agent steps/s of a ``DummyVecEnv`` of ``n_envs`` ``Rooms-v0`` envs in this (pinned) process: a
    grouped worker's share without IPC, so its ratio to one env shows what n envs cost each other."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    return vec_rate(DummyVecEnv([_make_rooms] * n_envs), n_steps, seed)


def _independent_worker(core: int, n_steps: int, seed: int, go, out) -> None:  # type: ignore[no-untyped-def]
    os.sched_setaffinity(0, {core})
    env = make_env()
    run_steps(env, 200, seed)
    go.wait()
    out.put(run_steps(env, n_steps, seed)[0])
    env.close()


def bench_independent(cores: list[int], n_steps: int, seed: int) -> float:
    """Total agent steps/s of ``len(cores)`` independent single-env processes, one pinned per core, run
    at the same time (no IPC): what the machine itself allows a second process to add."""
    import multiprocessing as mp

    ctx = mp.get_context("forkserver")
    go, out = ctx.Event(), ctx.Queue()
    procs = [ctx.Process(target=_independent_worker, args=(c, n_steps, seed + i, go, out)) for i, c in enumerate(cores)]
    for p in procs:
        p.start()
    time.sleep(3.0)  # let both load and warm up
    go.set()
    rates = [out.get() for _ in procs]
    for p in procs:
        p.join()
    return sum(rates)


# ---------------------------------------------------------------------------------------------- main
def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--core", type=int, default=max(os.sched_getaffinity(0)), help="core to pin to")
    parser.add_argument("--repeats", type=int, default=5, help="repeats of every measurement")
    parser.add_argument("--steps", type=int, default=3000, help="agent steps per throughput repeat")
    parser.add_argument("--expert-steps", type=int, default=1500, help="agent steps per expert repeat")
    parser.add_argument("--resets", type=int, default=100, help="resets per reset() repeat")
    parser.add_argument("--vec-steps", type=int, default=1500, help="VecEnv steps per env per repeat")
    parser.add_argument(
        "--envs-per-worker", type=int, default=8, help="envs per worker process of the GroupedSubprocVecEnv rows"
    )
    parser.add_argument("--seed", type=int, default=1_000_000, help="first episode seed (held-out split)")
    parser.add_argument("--no-vec", action="store_true", help="skip the SubprocVecEnv rows")
    parser.add_argument("--no-expert", action="store_true", help="skip the expert row (neither imported nor run)")
    args = parser.parse_args()
    all_cores = sorted(os.sched_getaffinity(0))
    pin(args.core)

    env = make_env()
    tiny = make_env(depth_backend="tiny")
    expert, expert_note = None, "(skipped: --no-expert)"
    if not args.no_expert and args.expert_steps > 0:
        try:
            from falter_gym.baselines import FalterExpert

            expert = FalterExpert.from_env(env)
            expert_note = ""
        except Exception as exc:  # the expert is optional here
            expert, expert_note = None, f"(FalterExpert not importable: {type(exc).__name__}: {exc})"

    # Warm-up: numba caches, first worlds, pybullet allocations.
    run_steps(env, 300, args.seed)
    bench_reset(env, 20, args.seed)
    poses = episode_poses(env, 200, args.seed + 7)
    tiny.reset(seed=args.seed + 7)  # the world of the poses
    tiny.unwrapped.sensor.capture(*poses[0])

    steps, steps_expert, resets_ms, ray_ms, tiny_ms, phys_ms, bare_ms = [], [], [], [], [], [], []
    phys_ep_ms, ray_mean_ms = [], []
    payload_bytes, payload_us, info_us = [], [], []
    episode_lengths = []
    for rep in range(args.repeats):
        s = args.seed + 100_000 * rep
        rate, n_resets = run_steps(env, args.steps, s)
        steps.append(rate)
        episode_lengths.append(args.steps / max(1, n_resets))
        if expert is not None:
            steps_expert.append(run_steps(env, args.expert_steps, s + 50_000, expert.predict)[0])
        resets_ms.extend(bench_reset(env, args.resets, s + 70_000))
        env.reset(seed=args.seed + 7)  # both envs now hold the world the poses come from
        ray_ms += bench_depth(env, poses, 1)
        tiny_ms += bench_depth(tiny, poses, 1)
        full, bare = bench_physics(env, 300, s + 90_000)
        phys_ms.append(statistics.median(full))
        bare_ms.append(statistics.median(bare))
        phys_ep_ms.append(statistics.fmean(bench_physics_episodes(env, 600, s + 95_000)))
        env.reset(seed=args.seed + 7)
        ray_mean_ms += bench_depth(env, poses, 1, statistics.fmean)
        sizes, whole, info_part = bench_payload(env, 300, s + 110_000)
        payload_bytes.append(statistics.median(sizes))
        payload_us.append(statistics.median(whole))
        info_us.append(statistics.median(info_part))

    limit = [1e3 / (p + r) for p, r in zip(phys_ms, ray_ms)]
    limit_bare = [1e3 / (p + r) for p, r in zip(bare_ms, ray_ms)]
    ratio = [a / b for a, b in zip(steps, limit)]
    # The env's steps/s is steps over total time, a mean: so is this limit, over the states episodes visit.
    limit_ep = [1e3 / (p + r) for p, r in zip(phys_ep_ms, ray_mean_ms)]
    ratio_ep = [a / b for a, b in zip(steps, limit_ep)]
    n_sub = env.unwrapped.n_substeps

    rows = [
        Row(
            f"{ENV_ID} steps/s, random actions, resets incl.",
            "steps/s",
            steps,
            0,
            f"[~{statistics.median(episode_lengths):.0f} steps/episode]",
        ),
        Row(f"{ENV_ID} steps/s, expert acting, resets incl.", "steps/s", steps_expert, 0, expert_note),
        Row("reset() with a fresh procedural world", "ms", resets_ms, 2),
        Row("depth frame 64x48, raycast backend (default)", "ms", ray_ms, 3),
        Row("depth frame 64x48, tiny backend (TinyRenderer)", "ms", tiny_ms, 3),
        Row(f"physics alone: {n_sub} substeps (controller+contact+step)", "ms", phys_ms, 3),
        Row(f"bare stepSimulation x {n_sub}", "ms", bare_ms, 3),
        Row("raw limit: physics + one raycast frame", "steps/s", limit, 0),
        Row("raw limit, bare: stepSimulation only + one frame", "steps/s", limit_bare, 0),
        Row("ratio env / raw limit", "", ratio, 2),
        Row("physics alone in episode states (mean)", "ms", phys_ep_ms, 3),
        Row("depth frame 64x48, raycast (mean over poses)", "ms", ray_mean_ms, 3),
        Row("raw limit in episode states: mean physics + frame", "steps/s", limit_ep, 0),
        Row("ratio env / raw limit in episode states", "", ratio_ep, 2),
        Row("SubprocVecEnv step reply (obs+info...), pickled", "bytes", payload_bytes, 0),
        Row("  its pickle + unpickle per step (one core)", "us", payload_us, 1),
        Row("  of which the info dict", "us", info_us, 1),
    ]
    env.close()
    tiny.close()

    vec_rows: list[Row] = []
    if not args.no_vec and len(all_cores) >= 2:
        one, two, two_inline, grouped, base_rate, indep, ipc_one, ipc_two, dummy = ([] for _ in range(9))
        spin_one, spin_group, spin_unprepared = [], [], []
        per_worker = args.envs_per_worker
        for rep in range(args.repeats):
            s = args.seed + 100_000 * rep + 30_000
            os.sched_setaffinity(0, set(all_cores))
            one.append(bench_subproc(1, args.vec_steps, s))
            two.append(bench_subproc(2, args.vec_steps, s))
            two_inline.append(bench_subproc(2, args.vec_steps, s, kind="inline"))
            grouped.append(bench_subproc(2 * per_worker, max(100, args.vec_steps // per_worker), s, kind="grouped"))
            spin_one.append(bench_subproc(2, args.vec_steps, s, kind="grouped-spin"))
            spin_group.append(
                bench_subproc(2 * per_worker, max(100, args.vec_steps // per_worker), s, kind="grouped-spin")
            )
            spin_unprepared.append(
                bench_subproc(2 * per_worker, max(100, args.vec_steps // per_worker), s, kind="grouped-spin-unprepared")
            )
            ipc_one.append(bench_subproc_constant(1, args.vec_steps))
            ipc_two.append(bench_subproc_constant(2, args.vec_steps))
            indep.append(bench_independent(all_cores[:2], args.vec_steps, s))
            pin(args.core)
            e = make_env()
            run_steps(e, 200, s)
            base_rate.append(run_steps(e, args.vec_steps, s)[0])
            e.close()
            dummy.append(bench_dummy(per_worker, max(100, args.vec_steps // per_worker), s))
        vec_rows = [
            Row("one process, plain loop (same repeats)", "steps/s", base_rate, 0),
            Row("SubprocVecEnv, 1 worker: total steps/s", "steps/s", one, 0),
            Row("SubprocVecEnv, 2 workers: total steps/s", "steps/s", two, 0),
            Row("2-process SubprocVecEnv scaling over one process", "x", [a / b for a, b in zip(two, base_rate)], 2),
            Row("2-process scaling over 1-worker SubprocVecEnv", "x", [a / b for a, b in zip(two, one)], 2),
            Row("InlineSubprocVecEnv, 2 envs (1 inline + 1 worker)", "steps/s", two_inline, 0),
            Row("  its scaling over one process", "x", [a / b for a, b in zip(two_inline, base_rate)], 2),
            Row(f"GroupedSubprocVecEnv, 2 workers x {per_worker} envs", "steps/s", grouped, 0),
            Row("  its scaling over one process", "x", [a / b for a, b in zip(grouped, base_rate)], 2),
            Row("GroupedSubprocVecEnv inline+spin, 2 processes x 1 env", "steps/s", spin_one, 0),
            Row("  its scaling over one process", "x", [a / b for a, b in zip(spin_one, base_rate)], 2),
            Row(f"GroupedSubprocVecEnv inline+spin, 2 processes x {per_worker} envs", "steps/s", spin_group, 0),
            Row("  its scaling over one process", "x", [a / b for a, b in zip(spin_group, base_rate)], 2),
            Row(
                f"  the same, worlds not prepared while waiting ({per_worker} envs x 2)",
                "steps/s",
                spin_unprepared,
                0,
            ),
            Row("  prepared over not prepared", "x", [a / b for a, b in zip(spin_group, spin_unprepared)], 2),
            Row("SubprocVecEnv of a no-work env, 1 worker (IPC only)", "steps/s", ipc_one, 0),
            Row("SubprocVecEnv of a no-work env, 2 workers (IPC only)", "steps/s", ipc_two, 0),
            Row("2 independent processes, no IPC: total steps/s", "steps/s", indep, 0),
            Row("  their scaling over one process (machine limit)", "x", [a / b for a, b in zip(indep, base_rate)], 2),
            Row(
                f"  spin {per_worker} envs x 2 over 2 independent processes",
                "x",
                [a / b for a, b in zip(spin_group, indep)],
                2,
            ),
            Row(f"DummyVecEnv of {per_worker} envs, one core (a worker's share)", "steps/s", dummy, 0),
            Row("  its ratio to one plain process", "x", [a / b for a, b in zip(dummy, base_rate)], 2),
        ]

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    print(f"falter_gym env throughput | {cpu} | {len(all_cores)} cores, pinned to core {args.core}")
    print(
        f"python {platform.python_version()}, pybullet {version('pybullet')}, numba {version('numba')}, "
        f"numpy {np.__version__}; repeats {args.repeats}, {args.steps} steps per throughput repeat"
    )
    print("-" * 100)
    for row in rows + vec_rows:
        print(row.line())
    targets = [
        ("steps/s random >= 1000", statistics.median(steps) >= 1000),
        ("steps/s expert >= 700", bool(steps_expert) and statistics.median(steps_expert) >= 700),
        ("reset() median <= 5 ms", statistics.median(resets_ms) <= 5.0),
        ("env/limit (hover) >= 0.8", statistics.median(ratio) >= 0.8),
        ("env/limit (episode states) >= 0.8", statistics.median(ratio_ep) >= 0.8),
    ]
    if vec_rows:
        targets.append(("2-process SubprocVecEnv >= 1.7x", statistics.median(vec_rows[3].values) >= 1.7))
        targets.append(("2-process InlineSubprocVecEnv >= 1.7x", statistics.median(vec_rows[6].values) >= 1.7))
        targets.append(
            (
                f"2-process GroupedSubprocVecEnv ({per_worker} envs each) >= 1.7x",
                statistics.median(vec_rows[8].values) >= 1.7,
            )
        )
        targets.append(
            (
                "2-process GroupedSubprocVecEnv inline+spin (1 env each) >= 1.7x",
                statistics.median(vec_rows[10].values) >= 1.7,
            )
        )
        targets.append(
            (
                f"2-process GroupedSubprocVecEnv inline+spin ({per_worker} envs each) >= 1.7x",
                statistics.median(vec_rows[12].values) >= 1.7,
            )
        )
    print("-" * 100)
    print("targets: " + "; ".join(f"{name}: {'met' if ok else 'NOT met'}" for name, ok in targets))


if __name__ == "__main__":
    main()
