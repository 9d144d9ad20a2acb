"""Place-cell benchmark (Strösslin et al. 2002): model steps per second against the number of
place cells, and world steps per second with rendering.

(a) ``model``: one localisation step of the model from the sensory features (no rendering, no
    Gabor filtering): view and tactile cells (eq. 1) -> superior colliculus (eqs. 3, 4) -> the
    gating network's inputs and gates -> allothetic place code (eq. 5) -> population vector.
    One view cell and one tactile cell per place cell (as in the experiment), one SC cell of each
    kind per ten place cells.
(b) ``model+learning``: one gate-learning step: (a) with exploratory gates, then the code's
    spread and activity -> reward (eq. 6) -> reward-modulated Hebbian update.
(c) ``model+gabor``: (b) from the grey image (64 x 48), Gabor filtering included.
(d) ``world``: one simulator step with rendering: move, 24 IR rays, a 64 x 48 camera frame.
(e) ``world+model``: the experiment's whole learning step, (d) then (c).

Records: ``{"case", "cells", "steps_per_s", "ms_per_step", "cpu_ms_per_step"}``: medians of the
wall-clock and of this thread's CPU time per step, one torch thread, the cases alternating in
blocks (these 2-core machines are shared: their speed changes from minute to minute). The summary
checks the target (at least 3000 model steps/s at 100 cells) and that the cost grows linearly
with the number of cells (the extra time per extra cell stays about constant).
"""

from __future__ import annotations

columns = ["case", "cells", "steps_per_s", "ms_per_step", "cpu_ms_per_step"]


def run(quick: bool = False) -> list[dict]:
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # small tensors: threads cost more than they give
    try:
        with torch.no_grad():
            return _run(quick)
    finally:
        torch.set_num_threads(threads)


def synthetic_model(n_cells: int, *, seed: int = 0):
    """A :class:`SpatialLearningModel` grown to ``n_cells`` place cells without the simulator."""
    import torch

    from torchgf.experiments.gating_light_dark import Config, make_model

    gen = torch.Generator().manual_seed(seed)
    cfg = Config()
    model = make_model(cfg)
    d = model.view_cells.n_inputs
    model.view_cells.create(torch.rand(n_cells, d, generator=gen) * 0.02)
    model.tactile_cells.create(torch.rand(n_cells, 8, generator=gen) * (torch.rand(n_cells, 1, generator=gen) < 0.3))
    fan_in = model.place_cells.visual.fan_in
    for i in range(n_cells):  # linked to its own sensory cells and to a few others
        rates = torch.zeros(n_cells)
        rates[torch.randint(n_cells, (fan_in - 1,), generator=gen)] = 0.6
        rates[i] = 1.0
        centre = (torch.rand(2, generator=gen) - 0.5) * 0.7
        model.place_cells.create(rates, rates, centre)
        if i % 24 == 0:
            model.path_integration.create(centre)
    sc = model.colliculus
    for i in range(max(1, n_cells // 10)):
        rates = torch.zeros(n_cells)
        rates[torch.randint(n_cells, (sc.unimodal_visual.synapses.fan_in,), generator=gen)] = 0.8
        sc.unimodal_visual.create(rates)
        sc.unimodal_tactile.create(rates)
        uv = torch.zeros(sc.unimodal_visual.n_cells)
        uv[-1] = 1.0
        sc.multimodal.create(uv, uv)
    model.calibrate_reward(torch.rand(200, 2) * 0.7 - 0.35)
    return cfg, model


def _run(quick: bool) -> list[dict]:
    import statistics
    import time

    import torch

    from torchgf.experiments.gating_light_dark import make_world
    from torchgf.sim.khepera.world import RandomExploration

    sizes = (100, 1000, 10_000)
    rounds, block = (6, 40) if quick else (30, 60)
    gen = torch.Generator().manual_seed(0)
    image = torch.rand(1, 48, 64) * 0.6
    ir = torch.zeros(1, 8)
    ir[0, 2] = 300.0
    cases = {}
    models = {}
    for n in sizes:
        cfg, model = synthetic_model(n)
        models[n] = model
        feats, prox, bright = model.sense(image, ir)

        def model_step(model=model, feats=feats, prox=prox, bright=bright):
            out = model.step(feats, prox, bright)
            return model.decode(model.place_code(out, out.gates))

        def learning_step(model=model, feats=feats, prox=prox, bright=bright):
            model.learn_(feats, prox, bright, gen)

        def gabor_step(model=model):
            model.learn_(*model.sense(image, ir), gen)

        cases[("model", n)] = model_step
        cases[("model+learning", n)] = learning_step
        if n == 100:
            cases[("model+gabor", n)] = gabor_step

    world = make_world(cfg, seed=0)
    try:
        policy = RandomExploration(world.robot, seed=0)
        state = {"obs": world.reset()}

        def world_step():
            state["obs"] = world.step(policy(state["obs"].ir))

        def full_step(model=models[100]):
            obs = world.step(policy(state["obs"].ir))
            state["obs"] = obs
            model.learn_(*model.sense(obs.image[None], obs.ir[None]), gen)

        cases[("world", None)] = world_step
        cases[("world+model", 100)] = full_step
        for fn in cases.values():  # warm up (caches, allocator)
            for _ in range(20):
                fn()
        # alternate the cases in blocks, so that the shared machine's changing speed hits them alike
        wall = {k: [] for k in cases}
        cpu = {k: [] for k in cases}
        for _ in range(rounds):
            for key, fn in cases.items():
                fn()
                for _ in range(block):
                    w0, c0 = time.perf_counter(), time.thread_time()
                    fn()
                    cpu[key].append(time.thread_time() - c0)
                    wall[key].append(time.perf_counter() - w0)
    finally:
        world.close()
    records = []
    for (case, n) in cases:
        ms = statistics.median(wall[(case, n)]) * 1e3
        cpu_ms = statistics.median(cpu[(case, n)]) * 1e3
        records.append({"case": case, "cells": n, "steps_per_s": 1e3 / ms, "ms_per_step": ms,
                        "cpu_ms_per_step": cpu_ms})
    return records


def summary(records: list[dict]) -> str:
    lines = []
    for case in ("model", "model+learning"):
        ms = {r["cells"]: r["ms_per_step"] for r in records if r["case"] == case}
        if 100 in ms:
            rate = 1e3 / ms[100]
            lines.append(f"{case} steps/s at 100 cells: {rate:.0f} (target >= 3000: {'met' if rate >= 3000 else 'NOT met'})")
        if {100, 1000, 10_000} <= ms.keys():
            low = (ms[1000] - ms[100]) / 900 * 1e3
            high = (ms[10_000] - ms[1000]) / 9000 * 1e3
            lines.append(f"  extra time per extra cell: {low:.3f} us (100 -> 1000), {high:.3f} us (1000 -> 10000); "
                         f"ratio {high / low if low > 0 else float('nan'):.2f} (1 = linear)")
    return "\n".join(lines)
