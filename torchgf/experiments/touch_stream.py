"""The learning stream of Pugach et al. 2019's body-schema experiments: at each event the arm is
held at a random angle in 0..100°, and the target either touches a random skin taxel on the
camera's side (with probability ``p_touch``) or is put anywhere else in the view, in front of the
arm's plane, touching nothing. Each event yields one (proprioception, skin, vision) reading: the
joint reading, the taxel activations, and where vision (HSV band, winner-take-all) finds the
target in the frame the world returns."""

from __future__ import annotations

import math
from typing import NamedTuple

import torch
from torch import Tensor
from tqdm import tqdm

from torchgf.experiments.jaco_setup import LearningSettings
from torchgf.vision.color import locate_target

__all__ = ["Stream", "front_offset", "record_stream", "touchable_taxels"]


def touchable_taxels(world, max_phi_deg: float) -> Tensor:
    """The taxels facing the camera within ``max_phi_deg`` (phi = 0 is the sleeve's front)."""
    phi = world.skin.taxel_phi
    ok = (phi.abs() <= math.radians(max_phi_deg)) & world.visible_taxels()
    if not bool(ok.any()):
        raise ValueError(f"no taxel faces the camera within touch_max_phi_deg={max_phi_deg}")
    return ok.nonzero().flatten()


def front_offset(world) -> float:
    """How far in front of the arm's plane a free target must be to touch nothing: m."""
    return world.skin.radius + world.target_radius + 0.01


class Stream(NamedTuple):
    """The learning stream, one row per event: ``angle_deg`` (proprioception), ``skin`` ``(N, T)``,
    ``target_px`` ``(N, 2)`` (vision; NaN where not seen), ``seen`` ``(N,)``, ``touched`` ``(N,)``
    (the taxel touched, -1 for none), ``target_area`` ``(N,)`` (the target's blob, px; 0 where not
    seen)."""

    angle_deg: Tensor
    skin: Tensor
    target_px: Tensor
    seen: Tensor
    touched: Tensor
    target_area: Tensor


def record_stream(world, settings: LearningSettings, generator: torch.Generator, locate=locate_target) -> Stream:
    n = settings.n_events
    if not 0 <= settings.p_touch <= 1:
        raise ValueError(f"p_touch must lie in [0, 1], got {settings.p_touch}")
    touchable = touchable_taxels(world, settings.touch_max_phi_deg)
    height, width = world.image_size
    offset = front_offset(world)
    angles, skins, coords, seen, touched, areas = [], [], [], [], [], []
    for _ in tqdm(range(n), desc="learning stream: touch events", leave=False, disable=None):
        angle = float(torch.rand((), generator=generator, dtype=torch.float64)) * 100.0
        world.set_arm_angle(angle)
        if float(torch.rand((), generator=generator)) < settings.p_touch:
            taxel = int(touchable[torch.randint(touchable.numel(), (), generator=generator)])
            world.touch_taxel(taxel)
        else:
            taxel = -1
            pixel = torch.rand(2, generator=generator, dtype=torch.float64) * torch.tensor([width - 1.0, height - 1.0], dtype=torch.float64)
            world.place_target(world.pixel_to_plane(pixel, offset=offset))
        obs = world.observe()
        where = locate(obs.rgb, world.target_colour)
        angles.append(min(max(obs.joint_angle_deg, 0.0), 100.0))
        skins.append(obs.skin)
        coords.append(where.coords[0].to(torch.float32))
        seen.append(bool(where.found[0]))
        touched.append(taxel)
        areas.append(float(where.area[0]))
    world.hide_target()
    return Stream(torch.tensor(angles, dtype=torch.float32), torch.stack(skins).float(), torch.stack(coords),
                  torch.tensor(seen), torch.tensor(touched), torch.tensor(areas, dtype=torch.float32))


