"""``experiment=multi_joint`` end to end in its debug size, through the Hydra config tree:
its metrics and figures exist and point the way learning from touch says."""

import json

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from torchgf.experiments import register_configs, run_experiment
from torchgf.resources import config_dir

pytest.importorskip("pybullet")


def test_multi_joint_debug_learns_every_part_from_touch(tmp_path):
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["experiment=multi_joint", "debug=multi_joint", "threads=1"])
    metrics = run_experiment(cfg, run_dir=tmp_path)
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["experiment"] == "multi_joint"
    # every event of the stream is a touch that the skin feels and vision sees
    assert metrics["touch_events"] == cfg.experiment.n_events
    for part, curve in metrics["iou_curves"].items():
        assert curve[0] == [0, 0.0], part  # HE starts silent (zero weights)
    for part in ("upper_arm", "forearm"):  # 160 touches already place these parts' schema on them
        assert metrics["iou_curves"][part][-1][1] > 0.05, part
    assert set(metrics["iou_min_by_part"]) == {"upper_arm", "forearm", "hand"}
    assert metrics["n_targets"] > 0
    state = torch.load(tmp_path / "body_schema.pt", weights_only=True)
    assert state["parts"] == {"upper_arm": [0, 96], "forearm": [96, 144], "hand": [144, 168]}
    for part in ("upper_arm", "forearm", "hand"):  # every part's gain field was taught
        assert float(state["state_dict"][f"fields.{part}.weight"].abs().sum()) > 0, part
    for fig in ("fig6_body_schema", "fig7_denoised_body_schema", "fig8_receptive_fields", "learning_curves"):
        assert (tmp_path / f"{fig}.png").stat().st_size > 10_000
    # the oracle per part and pose: iou_by_part_and_pose's layout, and its summaries read from it
    oracle = metrics["oracle_iou_by_part_and_pose"]
    assert set(oracle) == set(metrics["iou_by_part_and_pose"])
    for part, values in oracle.items():
        assert len(values) == len(metrics["iou_by_part_and_pose"][part]) == cfg.experiment.n_eval_poses, part
        assert metrics["oracle_iou_min_by_part"][part] == min(values), part
        assert metrics["oracle_iou_median_by_part"][part] == float(torch.tensor(values).median()), part
    assert saved["oracle_iou_by_part_and_pose"] == oracle


def test_multi_joint_refuses_a_bad_setting(tmp_path):
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["experiment=multi_joint", "debug=multi_joint",
                                                       "experiment.n_figure_poses=9"])
    with pytest.raises(ValueError, match="n_figure_poses"):
        run_experiment(cfg, run_dir=tmp_path)


def _config(*overrides):
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=["experiment=multi_joint", "debug=multi_joint", *overrides])


@pytest.mark.parametrize("overrides, scale", [
    ((), 1.0),
    (("experiment.world.image_width=320", "experiment.world.image_height=240"), 2.0),
    (("experiment.world.image_width=320", "experiment.world.image_height=240", "experiment.pixel_settings_width=320"), 1.0),
    (("experiment.world.image_width=240", "experiment.world.image_height=180"), 1.5),
])
def test_pixel_settings_follow_the_camera(overrides, scale):
    """Two camera overrides scale every pixel width by the camera's scale; pixel_settings_width
    states them in another camera's pixels (the run camera's: unscaled)."""
    from hydra_zen import instantiate

    from torchgf.experiments import multi_joint
    from torchgf.models.peripersonal_readout import odd_size

    cfg = _config(*overrides).experiment
    with instantiate(cfg.world, seed=0) as world:
        assert multi_joint.camera_scale(cfg, world) == scale
        model = multi_joint.make_model(cfg, world, torch.device("meta"))
    stated = cfg.model.readout
    got = model.readout.settings
    assert model.teaching_field_of.sigma == cfg.model.teaching_sigma_px * scale
    assert (got.target_sigma_px, got.mask_sigma_px) == (stated.target_sigma_px * scale, stated.mask_sigma_px * scale)
    assert (got.large_filter, got.small_filter) == (odd_size(stated.large_filter * scale), odd_size(stated.small_filter * scale))
    assert (got.large_threshold, got.small_threshold, got.orientation_floor) == (stated.large_threshold, stated.small_threshold,
                                                                                 stated.orientation_floor)
    assert (model.height, model.width) == (world.height, world.width)


@pytest.mark.parametrize("overrides, match", [
    (("experiment.world.image_width=320",), "experiment.world.image_height must be image_width"),
    (("experiment.world.image_width=320", "experiment.world.image_height=200"), "experiment.world.image_height must be image_width"),
    (("experiment.pixel_settings_width=0",), "experiment.pixel_settings_width must be a positive integer"),
])
def test_a_camera_the_pixel_settings_cannot_follow_is_refused_by_name(overrides, match):
    from torchgf.experiments import multi_joint

    with pytest.raises(ValueError, match=match):
        multi_joint.check(_config(*overrides).experiment)
