"""Where the position information goes in the Strösslin et al. 2002 model: localisation ceilings.

After the exploration of ``gating_light_dark`` (light on), the robot is put at every pose of a grid
that covers the whole free arena, with ``n_headings`` headings per position, and senses in good
light and in the dark (the world's ``dark_illumination``). At each stage of each pathway a
nearest-neighbour decoder (:func:`~torchgf.functional.decoding.nearest_neighbour_decode`, L1
distance) answers the position of the stored exploration snapshot whose activity is closest:

- vision: the raw image, its Gabor magnitudes, the view-cell rates, the unimodal visual SC rates,
  and the place cells' visual term (eq. 5 with ``g = (1, 0)``);
- touch: the raw IR readings, the tactile-cell rates, the place cells' tactile term;
- path integration: the idiothetic code at the pose (odometry calibrated there).

The place cells are also read as the model reads them: the population vector above
``code_threshold`` of the peak (``pv``) and the centre of the most active cell (``best``). Each
stored snapshot's label is the odometry position where it was taken (the place cells' centres),
so every decoder answers among the same positions. ``centre_guess`` always answers the mean of
those positions (chance level); ``nearest_stored_location`` answers the stored position nearest to
the true one (the floor that the spacing of the snapshot locations sets for every
nearest-neighbour decoder). A pose is "border" when an IR sensor reads anything.
"""

from __future__ import annotations

import math
import statistics

import torch
from hydra_zen import instantiate

from torchgf._checks import check_int, check_number
from torchgf.functional.decoding import nearest_neighbour_decode
from torchgf.functional.place_cells import population_vector
from torchgf.functional.superior_colliculus import multimodal_rate

__all__ = ["STAGES", "decode_stages", "explore_live", "grid_poses", "light_sweep", "localisation_ceilings",
           "sense_irradiance", "sense_poses"]

#: The decoders, in pathway order: ``(name, pathway)``.
STAGES = (("raw_image", "vision"), ("gabor", "vision"), ("view_cells", "vision"), ("sc_visual", "vision"),
          ("place_visual_nn", "vision"), ("place_visual_pv", "vision"), ("place_visual_best", "vision"),
          ("raw_ir", "touch"), ("tactile_cells", "touch"), ("place_tactile_nn", "touch"),
          ("place_tactile_pv", "touch"), ("path_integration", "idiothetic"), ("nearest_stored_location", "oracle"),
          ("centre_guess", "chance"))


def grid_poses(world, step: float, n_headings: int, clearance: float = 0.002) -> torch.Tensor:
    """The test poses: positions on a square grid ``step`` (m) apart over the arena, those where the
    body keeps ``clearance`` (m) from every obstacle, each with ``n_headings`` evenly spaced
    headings (rad, starting at 0): ``(P * n_headings, 3)``."""
    step = check_number(step, "step", low=0.005, high=world.arena_size)
    n_headings = check_int(n_headings, "n_headings", low=1, high=360)
    lim = world.half - world.robot.body_radius - clearance
    n = int(math.floor(2 * lim / step)) + 1
    offset = (2 * lim - (n - 1) * step) / 2  # the grid centred in the free square
    axis = [-lim + offset + i * step for i in range(n)]
    xy = [(x, y) for x in axis for y in axis if world.obstacle_distance((x, y)) >= clearance]
    headings = [2 * math.pi * h / n_headings for h in range(n_headings)]
    return torch.tensor([(x, y, th) for x, y in xy for th in headings], dtype=torch.float64)


@torch.no_grad()
def explore_live(cfg, world, model, policy) -> dict:
    """The exploration phase of ``gating_light_dark`` (as
    :func:`~torchgf.experiments.sensed_stream.collect` drives it) on a live ``world``, keeping the
    snapshots' raw images and IR readings; the model explores the sensed stream.

    Returns:
        ``phase`` (the sensed exploration stream, as :func:`~torchgf.experiments.gating_light_dark.explore`
        takes it), ``images (L*S, H, W)``, ``ir (L*S, 8)``, ``pose (L*S, 3)`` (true) and ``label (L*S, 2)``
        (the odometry position of the snapshot's location, m).
    """
    from torchgf.experiments.gating_light_dark import explore

    from torchgf.experiments.sensed_stream import explore_walk

    steps, snaps, snap_pos = [], [], []

    def snapshot(obs, position):
        snaps.append(obs)
        snap_pos.append(position.to(torch.float32))

    new, _ = explore_walk(cfg, world, model, policy, steps.append, snapshot)
    sensed = {}
    for name, group in (("steps", steps), ("snaps", snaps)):
        f, prox, bright = model.sense(torch.stack([o.image for o in group]), torch.stack([o.ir for o in group]))
        sensed[name] = (f, prox, bright)
    phase = {"features": sensed["steps"][0], "proximity": sensed["steps"][1], "brightness": sensed["steps"][2],
             "odometry": torch.stack([o.odometry for o in steps]), "pose": torch.stack([o.pose for o in steps]),
             "new_location": torch.tensor(new), "snapshot_features": sensed["snaps"][0],
             "snapshot_proximity": sensed["snaps"][1]}
    explore(cfg, model, phase)
    return {"phase": phase, "images": torch.stack([o.image for o in snaps]), "ir": torch.stack([o.ir for o in snaps]),
            "pose": torch.stack([o.pose for o in snaps]), "label": torch.stack(snap_pos)}


def _observe_each(world, poses: torch.Tensor):
    """The world's observation at each pose ``(P, 3)``, one after the other (poses that share a
    position are taken by turning on the spot)."""
    last = None
    for x, y, th in poses.tolist():
        if last != (x, y):
            world.reset((x, y, th))
            base, last = th, (x, y)
        yield world.observe(heading_offset=th - base)


@torch.no_grad()
def sense_poses(world, poses: torch.Tensor, light_on: bool) -> dict:
    """Images ``(P, H, W)``, IR readings ``(P, 8)`` at each pose ``(P, 3)``, light on or off
    (poses that share a position are taken by turning on the spot)."""
    world.set_light(light_on)
    images, ir = [], []
    for o in _observe_each(world, poses):
        images.append(o.image)
        ir.append(o.ir)
    world.set_light(True)
    return {"images": torch.stack(images), "ir": torch.stack(ir)}


@torch.no_grad()
def sense_irradiance(world, poses: torch.Tensor) -> dict:
    """The noise-free irradiance images ``(P, H, W)`` (fractions of the full well, light on) and IR
    readings ``(P, 8)`` at each pose ``(P, 3)``, for the camera sensor to read at any light level."""
    world.set_light(True)
    irradiance, ir = [], []
    for o in _observe_each(world, poses):
        irradiance.append(world.last_irradiance)  # the observation's own, read before the next one
        ir.append(o.ir)
    return {"irradiance": torch.stack(irradiance), "ir": torch.stack(ir)}


def _sweep_snr(sensor, irradiance: torch.Tensor, light: float, generator: torch.Generator) -> dict:
    """The pixel SNR of ``sensor`` over a batch of scenes ``(P, H, W)`` at ``light``: two exposures
    of each; the signal is the mean pixel value, the noise the rms of their difference over sqrt(2)."""
    a, b = sensor(torch.stack([irradiance, irradiance]), light, generator).double().unbind(0)
    noise = float((a - b).square().mean().sqrt()) / math.sqrt(2.0)
    mean = float((a + b).mean() / 2)
    return {"pixel_snr": mean / max(noise, 1e-12), "image_mean": mean}


@torch.no_grad()
def light_sweep(cfg, seed: int, lights, *, step: float = 0.05, n_headings: int = 8) -> dict:
    """Explore as ``gating_light_dark`` does with ``seed`` (live world, light on), then decode the
    grid poses (:func:`grid_poses`) at every stage (:data:`STAGES`) with the camera sensor of
    ``cfg.world.camera_sensor`` reading each pose's one rendered irradiance at each light level of
    ``lights`` (fractions of full light, in ``(0, 1]``; the IR readings are the same at every level).

    Returns:
        ``errors_m``, ``cells`` and ``view_distance`` as :func:`localisation_ceilings` gives them,
        keyed by light level (``"1"``, ``"0.5"``, ...) instead of ``light``/``dark``, and ``sensor``:
        per level the pixel SNR and the mean digital image over the test poses (``[0, 1]``).
    """
    from torchgf.experiments.gating_light_dark import make_model

    if isinstance(lights, (int, float)) or not lights:
        raise ValueError(f"lights must be a non-empty list of light levels in (0, 1], got {lights!r}")
    lights = [check_number(light, "light level", low=0.0, high=1.0, low_open=True) for light in lights]
    model = make_model(cfg)
    with instantiate(cfg.world)(seed=seed) as world:
        policy = instantiate(cfg.exploration)(world.robot, seed=world.exploration_seed)
        stored_raw = explore_live(cfg, world, model, policy)
        poses = grid_poses(world, step, n_headings)
        raw = sense_irradiance(world, poses)
        sensor = world.camera_sensor
    generator = torch.Generator().manual_seed(seed)  # the test images' noise: one stream over the levels
    tests, snr = {}, {}
    for light in lights:
        tests[f"{light:g}"] = {"images": sensor(raw["irradiance"], light, generator), "ir": raw["ir"]}
        snr[f"{light:g}"] = _sweep_snr(sensor, raw["irradiance"], light, generator)
    result = {"seed": seed, "grid_step_m": step, "n_headings": n_headings, "lights": lights,
              "sensor_settings": sensor.extra_repr(), "sensor": snr}
    result.update(decode_stages(model, stored_raw, poses, tests))
    return result


def _stages(model, images, ir) -> dict:
    """The activity at every stage for images ``(B, H, W)`` and IR ``(B, 8)``."""
    features, proximity, _ = model.sense(images, ir)
    vc = model.view_cells(features)
    tc = model.tactile_cells(proximity)
    uv, ut, visual, tactile = model.sensory_readout([vc, tc])
    return {"raw_image": images.flatten(1), "gabor": features, "view_cells": vc, "sc_visual": uv,
            "place_visual": visual, "raw_ir": ir, "tactile_cells": tc, "place_tactile": tactile}


def _summary(errors: torch.Tensor) -> dict:
    e = errors.tolist()
    return {"median": statistics.median(e), "mean": statistics.fmean(e), "n": len(e)} if e else \
        {"median": None, "mean": None, "n": 0}


@torch.no_grad()
def localisation_ceilings(cfg, seed: int, *, step: float = 0.05, n_headings: int = 8) -> dict:
    """Explore as ``gating_light_dark`` does with ``seed`` (live world), then decode the grid
    poses (:func:`grid_poses`) at every stage (:data:`STAGES`) in light and dark.

    Returns:
        ``{"errors_m": {cond: {region: {stage: {"median", "mean", "n"}}}}, ...}`` with ``cond`` in
        ``light, dark``, ``region`` in ``all, open, border`` (errors in m), and the model's cell
        counts, the number of test poses and the view-distance statistics (eq. 1's argument).
    """
    from torchgf.experiments.gating_light_dark import make_model

    model = make_model(cfg)
    with instantiate(cfg.world)(seed=seed) as world:
        policy = instantiate(cfg.exploration)(world.robot, seed=world.exploration_seed)
        stored_raw = explore_live(cfg, world, model, policy)
        poses = grid_poses(world, step, n_headings)
        tests = {cond: sense_poses(world, poses, cond == "light") for cond in ("light", "dark")}
    result = {"seed": seed, "grid_step_m": step, "n_headings": n_headings}
    result.update(decode_stages(model, stored_raw, poses, tests))
    return result


@torch.no_grad()
def decode_stages(model, stored_raw: dict, poses: torch.Tensor, tests: dict) -> dict:
    """The decoders of :data:`STAGES` for an explored ``model``, its snapshots ``stored_raw``
    (:func:`explore_live`), the test ``poses`` ``(P, 3)`` and their observations ``tests``
    (``{cond: sense_poses(...)}``): the ``errors_m``, ``cells`` and ``view_distance`` of
    :func:`localisation_ceilings`."""
    label = stored_raw["label"]
    stored = _stages(model, stored_raw["images"], stored_raw["ir"])
    centres = model.place_cells.active_centres
    true = poses[:, :2].to(torch.float32)
    result = {"n_test_poses": poses.shape[0],
              "n_snapshots": label.shape[0], "cells": {"view": model.view_cells.n_cells,
                                                       "place": model.place_cells.n_cells,
                                                       "sc_visual": model.colliculus.unimodal_visual.n_cells},
              "errors_m": {}, "view_distance": {}}
    for cond, test in tests.items():
        s = _stages(model, test["images"], test["ir"])
        decoded = {}
        for name in ("raw_image", "gabor", "view_cells", "sc_visual", "raw_ir", "tactile_cells"):
            decoded[name] = nearest_neighbour_decode(s[name], stored[name], label) if stored[name].shape[1] else \
                label.mean(0).expand(true.shape[0], 2)
        for modality in ("visual", "tactile"):
            term = s[f"place_{modality}"]
            decoded[f"place_{modality}_nn"] = nearest_neighbour_decode(term, stored[f"place_{modality}"], label)
            decoded[f"place_{modality}_pv"] = population_vector(term, centres, threshold=model.code_threshold)
        decoded["place_visual_best"] = centres[s["place_visual"].argmax(-1)]
        idio = model.path_integration(true)
        decoded["path_integration"] = population_vector(idio, model.path_integration.active_centres,
                                                        threshold=model.code_threshold)
        decoded["nearest_stored_location"] = nearest_neighbour_decode(true, label, label, p=2.0)
        decoded["centre_guess"] = label.mean(0).expand(true.shape[0], 2)
        visual = s["place_visual"]
        above = visual >= model.code_threshold * visual.amax(-1, keepdim=True)
        result.setdefault("visual_code_breadth", {})[cond] = {
            "cells_above_threshold_median": float(above.sum(-1).double().median()),
            "peak_visual_term_median": float(visual.amax(-1).median())}
        border = test["ir"].amax(-1) > 0
        errors = {name: (d.to(torch.float32) - true).norm(dim=-1) for name, d in decoded.items()}
        result["errors_m"][cond] = {region: {name: _summary(e[mask]) for name, e in errors.items()}
                                    for region, mask in (("all", torch.ones_like(border)), ("open", ~border),
                                                         ("border", border))}
        # eq. (1)'s argument: the mean absolute Gabor difference to the nearest stored view, and to all
        d = torch.cdist(s["gabor"], stored["gabor"], p=1) / s["gabor"].shape[1]
        result["view_distance"][cond] = {"nearest_median": float(d.min(-1).values.median()),
                                         "all_median": float(d.median()),
                                         "view_sigma": model.view_cells.sigma,
                                         "gabor_mean_test": float(s["gabor"].mean()),
                                         "gabor_mean_stored": float(stored["gabor"].mean()),
                                         "peak_view_cell_rate_median": float(s["view_cells"].amax(-1).median())}
    return result
