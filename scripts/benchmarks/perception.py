"""Perception benchmark: the JACO world's camera frame alone against the whole perception step.

(a) ``render``: one 160 x 120 camera frame from PyBullet's TinyRenderer (no segmentation mask).
(b) ``perception``: the paper's per-frame work, render + RGB -> HSV + colour band + smoothing +
    winner-take-all (the target's (x, y)) + a skin reading (contacts -> 16 taxels) + proprioception.

The target presses a taxel (so the skin read has a contact to process); every call renders a
new frame (the target colour's look-up table, built once per colour, is built in the warm-up).
Records: ``{"case", "method": "render" | "perception", "ms", "hz"}`` (medians; the perception
record also has ``paired_ratio``, the median over alternating pairs of calls of perception /
render, less sensitive to the load of these shared machines); the summary gives (b) / (a)
(target <= 1.25) and (b)'s rate (target >= 90 Hz, 3x the paper's camera).
"""

from __future__ import annotations

import statistics

from benchmarks._timing import median_ms

columns = ["case", "method", "ms", "hz", "paired_ratio"]


def run(quick: bool = False) -> list[dict]:
    import torch

    from torchgf.sim.jaco_world import JacoSkinWorld
    from torchgf.vision.color import locate_target

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the perception step's tensors are small: threads cost more than they give
    try:
        return _run(JacoSkinWorld, locate_target, 100 if quick else 600)
    finally:
        torch.set_num_threads(threads)


def _run(JacoSkinWorld, locate_target, rounds: int) -> list[dict]:
    import torch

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
        # alternate the two, call by call, so that changes in the machine's load hit both alike
        # (these 2-core machines are shared: absolute times vary 2x between runs, the ratio less)
        render_ms, perception_ms = [], []
        for _ in range(rounds):
            render_ms.append(median_ms(render, repeats=1, warmup=0))
            perception_ms.append(median_ms(perception, repeats=1, warmup=0))
        paired = statistics.median(p / r for p, r in zip(perception_ms, render_ms))
        for method, values in (("render", render_ms), ("perception", perception_ms)):
            ms = statistics.median(values)
            record = {"case": case, "method": method, "ms": ms, "hz": 1e3 / ms}
            if method == "perception":
                record["paired_ratio"] = paired  # median over the pairs of perception / render
            records.append(record)
    return records


def summary(records: list[dict]) -> str:
    by_method = {r["method"]: r["ms"] for r in records}
    ratio = by_method["perception"] / by_method["render"]
    hz = 1e3 / by_method["perception"]
    paired = next((r["paired_ratio"] for r in records if "paired_ratio" in r), float("nan"))
    return (
        f"perception / render = {ratio:.3f} (median of the pairs, less sensitive to the machine's load: "
        f"{paired:.3f}; target <= 1.25); perception at {hz:.0f} Hz (target >= 90 Hz, 3x the paper's 30 frames/s)"
    )
