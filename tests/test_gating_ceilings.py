"""The test poses of the localisation-ceilings study cover the free arena, headings included."""

from __future__ import annotations

import math

import pytest
import torch

from torchgf.experiments.gating_ceilings import grid_poses
from torchgf.sim.khepera.world import KheperaWorld


@pytest.fixture(scope="module")
def world():
    with KheperaWorld(render=False, seed=0) as w:
        yield w


def test_grid_covers_the_free_arena_with_every_heading(world):
    poses = grid_poses(world, 0.05, 8)
    xy = poses[::8, :2]
    headings = poses[:8, 2]
    torch.testing.assert_close(headings, torch.arange(8, dtype=torch.float64) * 2 * math.pi / 8)
    assert poses.shape[0] % 8 == 0 and (poses[:, :2].view(-1, 8, 2) == xy[:, None]).all()
    assert all(world.obstacle_distance(p) >= 0 for p in xy.tolist())
    # every free point of the arena lies within one grid diagonal of a test position
    g = torch.Generator().manual_seed(0)
    lim = world.half - world.robot.body_radius
    probes = (torch.rand(400, 2, generator=g, dtype=torch.float64) * 2 - 1) * lim
    probes = probes[[world.obstacle_distance(p) >= 0 for p in probes.tolist()]]
    assert torch.cdist(probes, xy).min(-1).values.max() <= 0.05 * math.sqrt(2) / 2 + 0.01
    # and the object's footprint holds none
    (ox, oy), (sx, sy) = world.object_center, world.object_size
    assert not (((xy[:, 0] - ox).abs() < sx / 2) & ((xy[:, 1] - oy).abs() < sy / 2)).any()


@pytest.mark.parametrize("kwargs, match", [(dict(step=0.0, n_headings=8), "step"),
                                           (dict(step=0.05, n_headings=0), "n_headings")])
def test_bad_grid_is_named(world, kwargs, match):
    with pytest.raises(ValueError, match=match):
        grid_poses(world, **kwargs)


@pytest.mark.parametrize("lights", [[], 0.5, [1.0, 0.0], [1.5], [float("nan")]])
def test_bad_light_levels_are_refused_before_the_exploration(lights):
    from types import SimpleNamespace

    from torchgf.experiments.gating_ceilings import light_sweep

    with pytest.raises(ValueError, match="light"):  # cfg is never read: the levels are checked first
        light_sweep(SimpleNamespace(), 0, lights)


@pytest.mark.slow
def test_every_nearest_neighbour_stage_answers_no_better_than_the_nearest_stored_location():
    """A short exploration and a coarse grid: every decoder that answers a stored snapshot's
    position is at least as far off, pose by pose and so in median, as the stored position
    nearest to the truth; and the centre guess is the labels' mean."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    from torchgf.experiments import register_configs
    from torchgf.experiments.gating_ceilings import localisation_ceilings
    from torchgf.resources import config_dir

    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        composed = compose(config_name="config", overrides=["experiment=gating_light_dark", "debug=gating_light_dark",
                                                            "experiment.explore_steps=40",
                                                            "experiment.views_per_place=4"])
    cfg = OmegaConf.to_object(composed.experiment)
    r = localisation_ceilings(cfg, 0, step=0.2, n_headings=2)
    assert r["n_test_poses"] > 0 and r["n_snapshots"] % 4 == 0
    for cond in ("light", "dark"):
        e = r["errors_m"][cond]["all"]
        floor = e["nearest_stored_location"]["median"]
        for name in ("raw_image", "gabor", "view_cells", "place_visual_nn", "raw_ir", "tactile_cells",
                     "place_tactile_nn", "place_visual_best"):
            assert e[name]["median"] >= floor - 1e-6, (cond, name)
        assert e["centre_guess"]["n"] == r["n_test_poses"]


@pytest.mark.slow
def test_light_sweep_reads_one_rendering_at_each_light_level():
    """A short exploration and a coarse grid: with the fixed gain the mean image scales with the
    light (half the light, half the image); with an uncapped automatic gain it stays at the gain's
    target at every level; every level is decoded on the same test poses."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    from torchgf.experiments import register_configs
    from torchgf.experiments.gating_ceilings import light_sweep
    from torchgf.resources import config_dir

    register_configs()
    results = {}
    for name, extra in (("fixed", []), ("uncapped", ["experiment.world.camera_sensor.max_auto_gain=inf"])):
        GlobalHydra.instance().clear()
        with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
            composed = compose(config_name="config", overrides=[
                "experiment=gating_light_dark", "debug=gating_light_dark", "experiment.explore_steps=40",
                "experiment.views_per_place=4", *extra])
        results[name] = light_sweep(OmegaConf.to_object(composed.experiment), 0, [1.0, 0.5], step=0.2, n_headings=2)
    fixed, uncapped = results["fixed"]["sensor"], results["uncapped"]["sensor"]
    assert fixed["0.5"]["image_mean"] == pytest.approx(0.5 * fixed["1"]["image_mean"], rel=0.02)
    for level in ("1", "0.5"):
        assert uncapped[level]["image_mean"] == pytest.approx(0.4, abs=2 / 255)  # auto_gain_target
        for r in results.values():
            assert r["errors_m"][level]["all"]["centre_guess"]["n"] == r["n_test_poses"] > 0
