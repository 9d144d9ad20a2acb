"""Perception benchmark: the JACO world's camera frame alone against the whole perception step.

(a) ``render``: one 160 x 120 camera frame from PyBullet's TinyRenderer (no segmentation mask).
(b) ``perception``: the paper's per-frame work, render + RGB -> HSV + colour band + smoothing +
    winner-take-all (the target's (x, y)) + a skin reading (contacts -> 16 taxels) + proprioception.

The target presses a taxel (so the skin read has a contact to process); every call renders a
new frame (the target colour's look-up table, built once per colour, is built in the warm-up).
Records: ``{"case", "method": "render" | "perception", "ms", "hz", "cpu_ms"}``: wall-clock and
thread-CPU-time medians over alternating blocks of calls; the perception record also has
``paired_ratio``, the median over the pairs of blocks of perception / render. The summary gives
(b) / (a) three ways (target <= 1.25) and (b)'s rate (target >= 90 Hz, 3x the paper's camera).
"""

from __future__ import annotations

import statistics
import time

columns = ["case", "method", "ms", "hz", "cpu_ms", "paired_ratio"]


def run(quick: bool = False) -> list[dict]:
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the perception step's tensors are small: threads cost more than they give
    try:
        return _run(rounds=10 if quick else 60, block=10)
    finally:
        torch.set_num_threads(threads)


def _run(rounds: int, block: int) -> list[dict]:
    import torch

    from torchgf.sim.jaco_world import JacoSkinWorld
    from torchgf.vision.color import locate_target

    records = []
    with JacoSkinWorld() as world:
        case = f"{world.camera.width}x{world.camera.height}, {world.num_taxels} taxels"
        world.set_arm_angle(40.0)
        world.touch_taxel(int(torch.nonzero(world.visible_taxels()).flatten()[0]))

        def render() -> None:
            world.render()

        def perception():
            rgb = world.render()
            location = locate_target(rgb, world.target_band)
            skin = world.read_skin()
            angle, _ = world.read_proprioception()
            return location.coords, skin, angle

        for _ in range(20):  # warm up
            render()
            perception()
        # alternate the two in blocks of `block` calls, so that changes in the machine's load hit
        # both alike (these 2-core machines are shared: absolute times vary 2x between runs) while
        # each block runs as a loop of its own (a renderer call evicts the caches: a perception step
        # after two renders would pay more than one in a loop of perception steps); time each call
        # by the wall clock and by this thread's CPU time (leaving out the waits for a core)
        wall = {"render": [], "perception": []}
        cpu = {"render": [], "perception": []}
        block_ratios = []
        for _ in range(rounds):
            medians = {}
            for method, fn in (("render", render), ("perception", perception)):
                fn()  # the first call of a block follows the other method's
                times = []
                for _ in range(block):
                    w0, c0 = time.perf_counter(), time.thread_time()
                    fn()
                    cpu[method].append((time.thread_time() - c0) * 1e3)
                    times.append((time.perf_counter() - w0) * 1e3)
                wall[method].extend(times)
                medians[method] = statistics.median(times)
            block_ratios.append(medians["perception"] / medians["render"])
        paired = statistics.median(block_ratios)
        for method in ("render", "perception"):
            ms = statistics.median(wall[method])
            record = {"case": case, "method": method, "ms": ms, "hz": 1e3 / ms, "cpu_ms": statistics.median(cpu[method])}
            if method == "perception":
                record["paired_ratio"] = paired  # median over the block pairs of perception / render (wall)
            records.append(record)
    return records


def summary(records: list[dict]) -> str:
    by_method = {r["method"]: r for r in records}
    render, perception = by_method["render"], by_method["perception"]
    return (
        f"perception / render = {perception['ms'] / render['ms']:.3f} (wall-clock medians), "
        f"{perception['paired_ratio']:.3f} (median of the block pairs), {perception['cpu_ms'] / render['cpu_ms']:.3f} "
        f"(CPU time; the least sensitive to the machine's load); target <= 1.25. "
        f"Perception at {1e3 / perception['ms']:.0f} Hz (target >= 90 Hz, 3x the paper's 30 frames/s)"
    )
