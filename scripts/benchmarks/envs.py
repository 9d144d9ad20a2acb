"""The Gymnasium environments' speed: steps/s of ``torchgf/JacoSkin-v0`` (camera on) and
``torchgf/KheperaArena-v0``, one environment and four (``SyncVectorEnv``, ``AsyncVectorEnv``);
and ``torchgf/KheperaArenaIR-v0`` (no camera): one environment, 16 single environments in one
process (``SyncVectorEnv``) and the native vector environment of 16 robots in one PyBullet client
(``KheperaArenaVectorEnv``).

Cases, for each environment (random actions from the seeded action space, no task reward so that
no episode ends inside the timing):

- ``camera``: the world's camera render alone (JacoSkin: the 160 x 120 RGB frame;
  KheperaArena: the 64 x 48 grey frame), the floor under a step's cost;
- ``env``: ``env.step`` of one environment (built with ``gymnasium.make``, its wrappers included);
- ``sync``: a ``SyncVectorEnv`` of ``num_envs`` environments (one process, each with its own
  PyBullet client);
- ``async``: an ``AsyncVectorEnv`` of ``num_envs`` environments (a worker process each);
- ``KheperaArenaIR``: ``env`` (one), ``sync`` (16 single environments, one process, one core) and
  ``vector`` (``gymnasium.make_vec``'s native vector environment of 16 robots).

Records: ``{"env", "case", "num_envs", "env_steps_per_s", "ms_per_step", "cpu_ms_per_step",
"load_before", "load_after"}``: ``env_steps_per_s`` counts every sub-environment's step
(``num_envs`` per vector step); ``ms_per_step`` is the median wall time of one (vector) step;
``cpu_ms_per_step`` this process's CPU time per step (for ``async`` the workers' time is not in
it); the loads are the machine's 1-minute load average before and after the case (these machines
are shared: a load above the core count slows every case). The summary checks the targets,
JacoSkin >= 90 steps/s and KheperaArena >= 200 steps/s (one environment), KheperaArenaIR >= 1000
steps/s (one environment), and the vector environment of 16 robots >= 5x the aggregate steps/s of
16 single environments, on CPU time per step.
"""

from __future__ import annotations

import os
import statistics
import time

columns = ["env", "case", "num_envs", "env_steps_per_s", "ms_per_step", "cpu_ms_per_step", "load_before", "load_after"]

ENVS = {"JacoSkin": ("torchgf/JacoSkin-v0", {"reward": None}), "KheperaArena": ("torchgf/KheperaArena-v0", {})}
TARGETS = {"JacoSkin": 90.0, "KheperaArena": 200.0, "KheperaArenaIR": 1000.0}
NUM_ENVS = 4
IR_ID, IR_NUM_ENVS, VECTOR_TARGET = "torchgf/KheperaArenaIR-v0", 16, 5.0
QUICK_STEPS, FULL_STEPS = (30, 5), (300, 20)  # (timed steps, warm-up steps) per case


def _time(step, n: int, warmup: int) -> tuple[float, float]:
    """The median wall time of ``step()`` and the mean CPU time per call of this process, ms."""
    for _ in range(warmup):
        step()
    wall = []
    c0 = time.process_time()
    for _ in range(n):
        t0 = time.perf_counter()
        step()
        wall.append(time.perf_counter() - t0)
    cpu = (time.process_time() - c0) / n
    return statistics.median(wall) * 1e3, cpu * 1e3


def _camera_case(name: str):
    import gymnasium

    env = gymnasium.make(ENVS[name][0], **ENVS[name][1])
    env.reset(seed=0)
    world = env.unwrapped.world
    if name == "JacoSkin":
        return env, world.render
    pose = world.pose
    return env, lambda: world.render_grey(pose)


def run(quick: bool = False) -> list[dict]:
    import gymnasium
    import numpy as np
    import torch

    import torchgf.envs  # noqa: F401  (registers the ids)

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the worlds' tensors are tiny: threads cost more than they give
    n, warmup = QUICK_STEPS if quick else FULL_STEPS
    records = []
    try:
        for name, (env_id, kwargs) in ENVS.items():
            cases = {
                "camera": lambda: _camera_case(name),
                "env": lambda: (gymnasium.make(env_id, **kwargs), None),
                "sync": lambda: (gymnasium.make_vec(env_id, NUM_ENVS, vectorization_mode="sync", **kwargs), None),
                "async": lambda: (gymnasium.make_vec(env_id, NUM_ENVS, vectorization_mode="async", **kwargs), None),
            }
            for case, build in cases.items():
                load_before = os.getloadavg()[0]
                env, step = build()
                try:
                    if step is None:
                        env.reset(seed=0)
                        env.action_space.seed(0)
                        actions = [env.action_space.sample() for _ in range(n + warmup)]
                        it = iter(actions)

                        def step(env=env, it=it):
                            env.step(next(it))

                    ms, cpu_ms = _time(step, n, warmup)
                finally:
                    env.close()
                num_envs = NUM_ENVS if case in ("sync", "async") else 1
                records.append({"env": name, "case": case, "num_envs": num_envs,
                                "env_steps_per_s": num_envs * 1e3 / ms, "ms_per_step": ms, "cpu_ms_per_step": cpu_ms,
                                "load_before": load_before, "load_after": os.getloadavg()[0]})
        records += _ir_cases(n, warmup)
    finally:
        torch.set_num_threads(threads)
    return records


def _ir_cases(n: int, warmup: int) -> list[dict]:
    """One ``KheperaArenaIR`` environment, ``IR_NUM_ENVS`` of them in one process, and the native
    vector environment of as many robots, on the same seeded random actions."""
    import gymnasium
    import numpy as np

    records = []
    builds = {
        "env": lambda: (gymnasium.make(IR_ID), 1),
        "sync": lambda: (gymnasium.make_vec(IR_ID, IR_NUM_ENVS, vectorization_mode="sync"), IR_NUM_ENVS),
        "vector": lambda: (gymnasium.make_vec(IR_ID, IR_NUM_ENVS), IR_NUM_ENVS),
    }
    for case, build in builds.items():
        load_before = os.getloadavg()[0]
        env, num_envs = build()
        try:
            env.reset(seed=0)
            env.action_space.seed(0)
            it = iter([env.action_space.sample() for _ in range(4 * (n + warmup))])
            ms, cpu_ms = _time(lambda: env.step(next(it)), 4 * n, 4 * warmup)  # short steps: 4x as many
        finally:
            env.close()
        records.append({"env": "KheperaArenaIR", "case": case, "num_envs": num_envs,
                        "env_steps_per_s": num_envs * 1e3 / ms, "ms_per_step": ms, "cpu_ms_per_step": cpu_ms,
                        "load_before": load_before, "load_after": os.getloadavg()[0]})
    return records


def summary(records: list[dict]) -> str:
    """The targets judged by CPU time per step (``1000 / cpu_ms_per_step``: the steps/s of one free
    core), the figure of merit on a shared machine; the wall rate beside it depends on the load."""
    lines = [f"cores: {os.cpu_count()}"]
    for name, target in TARGETS.items():
        single = [r for r in records if r["env"] == name and r["case"] == "env"]
        if single:
            r = single[0]
            free_core = 1e3 / r["cpu_ms_per_step"]
            lines.append(f"{name}, one environment: {r['cpu_ms_per_step']:.2f} ms CPU per step = {free_core:.0f} "
                         f"steps/s on a free core (target >= {target:.0f}: {'met' if free_core >= target else 'NOT met'}); "
                         f"wall {r['env_steps_per_s']:.0f} steps/s at load {r['load_before']:.1f} on {os.cpu_count()} cores")
        camera = [r for r in records if r["env"] == name and r["case"] == "camera"]
        if single and camera:
            share = camera[0]["cpu_ms_per_step"] / single[0]["cpu_ms_per_step"]
            lines.append(f"  the camera render is {share:.0%} of a step's CPU time ({camera[0]['cpu_ms_per_step']:.2f} of "
                         f"{single[0]['cpu_ms_per_step']:.2f} ms)")
    by_case = {r["case"]: r for r in records if r["env"] == "KheperaArenaIR"}
    if "sync" in by_case and "vector" in by_case:
        sync, vector = by_case["sync"], by_case["vector"]
        ratio = sync["cpu_ms_per_step"] / vector["cpu_ms_per_step"]  # the same number of robot-steps per step
        lines.append(f"KheperaArenaIR, {vector['num_envs']} robots: the vector environment {vector['cpu_ms_per_step']:.2f} ms "
                     f"CPU per step against {sync['cpu_ms_per_step']:.2f} ms for {sync['num_envs']} single environments "
                     f"in one process = {ratio:.1f}x (target >= {VECTOR_TARGET:.0f}x: "
                     f"{'met' if ratio >= VECTOR_TARGET else 'NOT met'}); load {vector['load_before']:.1f}")
    return "\n".join(lines)
