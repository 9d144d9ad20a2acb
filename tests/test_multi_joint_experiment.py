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


def test_multi_joint_refuses_a_bad_setting(tmp_path):
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["experiment=multi_joint", "debug=multi_joint",
                                                       "experiment.n_figure_poses=9"])
    with pytest.raises(ValueError, match="n_figure_poses"):
        run_experiment(cfg, run_dir=tmp_path)
