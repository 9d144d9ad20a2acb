"""Many agents: torchgf's place-cell stack stepping B agents in one call, beside RatInABox
(``pip install "torchgf[bench]"``) stepping B agents in its loop.

The same arena (an empty 0.8 m square: the Khepera arena's side), the same cell counts (100,
1 000, 10 000 place cells, Gaussian fields of width 0.08 m on uniformly drawn centres), dt 0.05 s,
B = 1, 16, 256 agents, one thread on each side (torch and numpy).

What each side computes per agent and step:

- ``ratinabox``: ``Agent.update(dt)`` (RatInABox's smooth random motion: Ornstein-Uhlenbeck
  speed and rotational velocity, wall repulsion and collisions) and ``PlaceCells.update()``
  (the n Gaussian rates at the agent's position, Euclidean distances); histories off. B agents
  are B ``Agent`` / ``PlaceCells`` pairs stepped one after the other (RatInABox has no batch).
- ``torchgf``: for all B agents at once, (1) the motion: a random walk at 0.08 m/s whose heading
  diffuses (120 deg/s std, RatInABox's rotational spread), reflected at the walls; (2) the
  idiothetic place cells, :func:`torchgf.functional.idiothetic_place_rate` ``(B, n)``; (3) the
  allothetic place cells and the gating network: the eight IR proximities of each agent's pose
  (distance to the walls along each sensor's direction) and the view features of its position
  (a fixed random feature per 5 cm cell, standing in for the Gabor features of the frame, which
  neither side renders) through :meth:`SpatialLearningModel.step` (n view and n tactile cells ->
  superior colliculus, n/10 cells of each kind -> gating inputs and gates) and eq. (5) ``(B, n)``,
  then the population vector of the allothetic code. torchgf computes more per agent-step.
- ``torchgf-idiothetic``: (1) and (2) only, what RatInABox computes, batched.

Records: ``{"side", "cells", "agents", "agent_steps_per_s", "wall_agent_steps_per_s",
"ms_per_step", "cpu_ms_per_step", "load_before", "load_after"}``: ``ms_per_step`` and
``cpu_ms_per_step`` are the medians of one step of all B agents in wall time and in this thread's
CPU time; ``agent_steps_per_s = B / cpu_ms_per_step * 1e3`` (the rate on one free core: these
shared machines run at loads of several times their core count, which the wall rate beside it
shows); the loads are the 1-minute load average before and after the case. The summary gives torchgf's aggregate over RatInABox's at each n and B = 256
(target >= 100x).
"""

from __future__ import annotations

import math
import os
import statistics
import time

columns = ["side", "cells", "agents", "agent_steps_per_s", "wall_agent_steps_per_s", "ms_per_step", "cpu_ms_per_step",
           "load_before", "load_after"]

SIZES = (100, 1000, 10_000)
AGENTS = (1, 16, 256)
ARENA_M, WIDTH_M, DT_S, SPEED_M_S = 0.8, 0.08, 0.05, 0.08
ROTATION_STD = math.radians(120.0)
TARGET = 100.0


def _median_ms(step, *, min_steps: int, min_s: float) -> tuple[float, float]:
    """The medians of one step's wall time and of this thread's CPU time, ms."""
    step()  # warm up
    wall, cpu = [], []
    start = time.perf_counter()
    while len(wall) < min_steps or time.perf_counter() - start < min_s:
        t0, c0 = time.perf_counter(), time.thread_time()
        step()
        cpu.append(time.thread_time() - c0)
        wall.append(time.perf_counter() - t0)
        if time.perf_counter() - start > 4 * min_s and len(wall) >= 3:
            break
    return statistics.median(wall) * 1e3, statistics.median(cpu) * 1e3


class TorchgfAgents:
    """B agents in one arena, with the place-cell stack of a model grown to ``n`` cells."""

    def __init__(self, n: int, agents: int, seed: int = 0, models: dict | None = None):
        import torch

        from benchmarks.place_cells import synthetic_model
        from torchgf.functional import idiothetic_place_rate
        from torchgf.nn.sensory_cells import scale_proximity

        self.torch = torch
        self.scale_proximity = scale_proximity
        self.idiothetic_place_rate = idiothetic_place_rate
        models = {} if models is None else models
        if n not in models:  # growing a model cell by cell takes a while: once per n
            models[n] = synthetic_model(n, seed=seed)[1]
        self.model = models[n]
        self.gen = torch.Generator().manual_seed(seed)
        self.half = ARENA_M / 2
        self.centres = (torch.rand(n, 2, generator=self.gen) - 0.5) * ARENA_M
        self.position = (torch.rand(agents, 2, generator=self.gen) - 0.5) * (ARENA_M - 0.1)
        self.heading = (torch.rand(agents, generator=self.gen) * 2 - 1) * math.pi
        cells = round(ARENA_M / 0.05)
        self.cells = cells
        d = self.model.view_cells.n_inputs
        self.features = torch.rand(cells * cells, d, generator=self.gen) * 0.02
        self.sensor_angles = torch.linspace(-math.pi, math.pi, 9)[:-1]
        self.brightness = torch.full((agents,), 0.5)

    def step(self):
        p = self.move()
        # (2) the idiothetic place cells
        idiothetic = self.idiothetic_place_rate(p, self.centres, WIDTH_M)
        # (3) the sensory input of the pose, the gating network and the allothetic place cells
        return idiothetic, self.allothetic(p)

    def move(self):
        """(1) the motion: heading diffusion, a step ahead, reflection at the walls."""
        torch, half = self.torch, self.half
        self.heading += torch.randn(self.heading.shape, generator=self.gen) * (ROTATION_STD * math.sqrt(DT_S))
        step = torch.stack([self.heading.cos(), self.heading.sin()], -1) * (SPEED_M_S * DT_S)
        p = self.position + step
        over = p.abs() > half
        p = torch.where(over, p.sign() * (2 * half) - p, p)
        self.heading = torch.where(over[:, 0], math.pi - self.heading, self.heading)
        self.heading = torch.where(over[:, 1], -self.heading, self.heading)
        self.position = p
        return p

    def allothetic(self, p):
        """(3) the IR proximities and view features of each pose -> the gating network and the
        allothetic place code -> its population vector."""
        torch, half = self.torch, self.half
        angles = self.heading[:, None] + self.sensor_angles
        c, s = angles.cos(), angles.sin()
        tx = torch.where(c > 0, half - p[:, :1], -half - p[:, :1]) / c.where(c.abs() > 1e-9, torch.full_like(c, 1e-9))
        ty = torch.where(s > 0, half - p[:, 1:], -half - p[:, 1:]) / s.where(s.abs() > 1e-9, torch.full_like(s, 1e-9))
        wall = torch.minimum(tx.abs(), ty.abs())
        ir = (1 - wall / 0.05).clamp(0, 1) * 1023.0
        cell = ((p + half) / 0.05).long().clamp(0, self.cells - 1)
        features = self.features[cell[:, 0] * self.cells + cell[:, 1]]
        out = self.model.step(features, self.scale_proximity(ir), self.brightness)
        allothetic = self.model.place_code(out, out.gates)
        return self.model.decode(allothetic)


class TorchgfIdiotheticAgents(TorchgfAgents):
    """What RatInABox computes, batched: the motion and the n idiothetic place cells only."""

    def step(self):
        return self.idiothetic_place_rate(self.move(), self.centres, WIDTH_M)


class RatInABoxAgents:
    """B RatInABox agents, each with its n place cells, in one Environment."""

    def __init__(self, n: int, agents: int, seed: int = 0, models=None):
        import numpy as np
        from ratinabox.Agent import Agent
        from ratinabox.Environment import Environment
        from ratinabox.Neurons import PlaceCells

        np.random.seed(seed)
        environment = Environment(params={"scale": ARENA_M, "aspect": 1})
        centres = np.random.default_rng(seed).uniform(0, ARENA_M, (n, 2))
        self.pairs = []
        for _ in range(agents):
            agent = Agent(environment, params={"dt": DT_S, "save_history": False})
            cells = PlaceCells(agent, params={"n": n, "widths": WIDTH_M, "place_cell_centres": centres,
                                              "wall_geometry": "euclidean", "description": "gaussian",
                                              "save_history": False})
            self.pairs.append((agent, cells))

    def step(self):
        for agent, cells in self.pairs:
            agent.update(dt=DT_S)
            cells.update()


def run(quick: bool = False) -> list[dict]:
    import torch

    try:
        import ratinabox  # noqa: F401
    except ImportError as error:
        raise SystemExit('this benchmark needs RatInABox: pip install "torchgf[bench]"') from error
    import ratinabox

    ratinabox.verbose = False
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the same core count on both sides: one
    min_steps, min_s = (3, 0.3) if quick else (10, 1.5)
    records = []
    models: dict = {}
    try:
        with torch.no_grad():
            for n in SIZES:
                for b in AGENTS:
                    for side, cls in (("torchgf", TorchgfAgents), ("torchgf-idiothetic", TorchgfIdiotheticAgents),
                                      ("ratinabox", RatInABoxAgents)):
                        sim = cls(n, b, models=models)
                        load_before = os.getloadavg()[0]
                        ms, cpu_ms = _median_ms(sim.step, min_steps=min_steps, min_s=min_s)
                        records.append({"side": side, "cells": n, "agents": b, "agent_steps_per_s": b * 1e3 / cpu_ms,
                                        "wall_agent_steps_per_s": b * 1e3 / ms, "ms_per_step": ms,
                                        "cpu_ms_per_step": cpu_ms, "load_before": load_before,
                                        "load_after": os.getloadavg()[0]})
                        print(f"  {side} n={n} B={b}: {b * 1e3 / cpu_ms:.0f} agent-steps per CPU s", flush=True)
    finally:
        torch.set_num_threads(threads)
    return records


def summary(records: list[dict]) -> str:
    rate = {(r["side"], r["cells"], r["agents"]): r["agent_steps_per_s"] for r in records}
    lines = [f"cores: {os.cpu_count()}, one thread per side; agent-steps per CPU second"]
    for n in SIZES:
        for b in AGENTS:
            if ("torchgf", n, b) in rate and ("ratinabox", n, b) in rate:
                ratio = rate[("torchgf", n, b)] / rate[("ratinabox", n, b)]
                verdict = f" (target >= {TARGET:.0f}x: {'met' if ratio >= TARGET else 'NOT met'})" if b == max(AGENTS) else ""
                same = rate.get(("torchgf-idiothetic", n, b))
                like = f"; the same computation (motion + place cells) {same:.0f}: " \
                       f"{same / rate[('ratinabox', n, b)]:.1f}x" if same else ""
                lines.append(f"n={n} B={b}: torchgf's stack {rate[('torchgf', n, b)]:.0f}, RatInABox "
                             f"{rate[('ratinabox', n, b)]:.0f} agent-steps/s: {ratio:.1f}x{verdict}{like}")
    loads = [r["load_before"] for r in records]
    if loads:
        lines.append(f"load average during the run: {min(loads):.1f} .. {max(loads):.1f}")
    return "\n".join(lines)
