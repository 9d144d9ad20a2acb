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

    from torchgf.sim.jaco.world import JacoSkinWorld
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


# ---- the EIT skin (issue #12): contacts -> 208 voltages -> image -> tactile vector -----------------
# Self-contained: wraps the camera records' run() and summary() above and adds its own records,
# {"case", "method": "eit_single" | "eit_batched" | "eit_world_tick", "ms", "hz", "cpu_ms"}, where
# "hz" counts events (readings) per second: eit_single is one reading (one contact) per call,
# eit_batched EIT_BATCH readings per call, eit_world_tick the world's path (a list of contacts ->
# read_contacts). The default sheet model is built on first use (seconds) and cached on disk.
EIT_BATCH = 256


def eit_skin_records(quick: bool = False) -> list[dict]:
    import math

    import torch

    from torchgf.sim.jaco.eit_skin import EITSkin

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # one core: the other is the renderer's and the learner's
    try:
        skin = EITSkin()
        case = f"{skin.electrodes} electrodes, {skin.num_measurements} voltages, {skin.num_elements} triangles, {skin.num_taxels} cells"
        generator = torch.Generator().manual_seed(0)
        s = (torch.rand(EIT_BATCH, 1, generator=generator) - 0.5) * skin.length
        phi = (torch.rand(EIT_BATCH, 1, generator=generator) * 2 - 1) * math.pi
        pressure = torch.ones(EIT_BATCH, 1)
        contacts = [(float(s[0, 0]), float(phi[0, 0]), 1.0)]
        cases = (
            ("eit_single", lambda: skin.sense(s[:1], phi[:1], pressure[:1]), 1),
            ("eit_batched", lambda: skin.sense(s, phi, pressure), EIT_BATCH),
            ("eit_world_tick", lambda: skin.read_contacts(contacts), 1),
        )
        records = []
        repeats = 20 if quick else 200
        for method, fn, events in cases:
            for _ in range(5):
                fn()
            wall, cpu = [], []
            for _ in range(repeats):
                w0, c0 = time.perf_counter(), time.thread_time()
                fn()
                cpu.append((time.thread_time() - c0) * 1e3)
                wall.append((time.perf_counter() - w0) * 1e3)
            ms = statistics.median(wall)
            records.append({"case": case, "method": method, "ms": ms, "hz": events * 1e3 / ms,
                            "cpu_ms": statistics.median(cpu)})
        records.append({"case": case, "method": "eit_localisation", **eit_localisation(skin, 500 if quick else 4000)})
        return records
    finally:
        torch.set_num_threads(threads)


def eit_localisation(skin, n: int, margin_mm: float = 25.0) -> dict:
    """The decoded contact against the true one, for ``n`` full presses uniformly over the sheet
    (with the measurement noise): mean and std of the distance in mm, over the whole sheet and over
    the part ``margin_mm`` or more from its edges; and the share of presses detected as a touch."""
    import math

    import torch

    generator = torch.Generator().manual_seed(1)
    s = (torch.rand(n, 1, generator=generator) - 0.5) * skin.length
    phi = (torch.rand(n, 1, generator=generator) * 2 - 1) * math.pi
    reading = skin.sense(s, phi, torch.ones(n, 1))
    true = 1e3 * skin.sheet_xy(s, phi)[:, 0]
    error = (reading.location_mm - true).norm(dim=1)
    inner = (true[:, 0].abs() < 500 * skin.width - margin_mm) & (true[:, 1].abs() < 500 * skin.length - margin_mm)
    return {"contacts": n, "error_mm": float(error.mean()), "error_std_mm": float(error.std()),
            "error_median_mm": float(error.median()), "inner_error_mm": float(error[inner].mean()),
            "inner_error_std_mm": float(error[inner].std()), "detected": float((reading.tactile.amax(1) > skin.touch_threshold).double().mean()),
            "touch_threshold": skin.touch_threshold}


columns = columns + ["error_mm", "error_std_mm", "inner_error_mm", "inner_error_std_mm", "detected"]
_camera_run, _camera_summary = run, summary


def run(quick: bool = False) -> list[dict]:  # noqa: F811 (the camera records, then the EIT skin's)
    return _camera_run(quick) + eit_skin_records(quick)


def summary(records: list[dict]) -> str:  # noqa: F811
    eit = {r["method"]: r for r in records if r["method"].startswith("eit_")}
    text = _camera_summary([r for r in records if not r["method"].startswith("eit_")])
    located = eit.pop("eit_localisation", None)
    if eit:
        text += "\nEIT skin: " + ", ".join(f"{m} {r['hz']:.0f} readings/s ({r['ms']:.3f} ms per call)" for m, r in eit.items())
        text += " (target >= 40 Hz, the paper's skin rate)"
    if located:
        text += (f"\nEIT localisation over {located['contacts']} random presses: {located['error_mm']:.1f} +- "
                 f"{located['error_std_mm']:.1f} mm (whole sheet), {located['inner_error_mm']:.1f} +- "
                 f"{located['inner_error_std_mm']:.1f} mm (25 mm or more from its edges); anchor 5.4 +- 2.2 mm; "
                 f"{100 * located['detected']:.1f} % detected above the threshold {located['touch_threshold']:.3f}")
    return text
