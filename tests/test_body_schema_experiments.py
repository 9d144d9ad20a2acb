"""Experiments 1-3 of Pugach et al. 2019 end to end in their debug size: each runs through the
Hydra config tree and its metrics point the way the paper says (measured against the
simulator's ground truth, not only that files exist)."""

import json

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from torchgf.experiments import register_configs, run_experiment
from torchgf.resources import config_dir


def run_debug(name, tmp_path, *extra):
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[f"experiment={name}", f"debug={name}",
                                                       f"experiment.cache_dir={tmp_path / 'cache'}", *extra])
    metrics = run_experiment(cfg, run_dir=tmp_path)
    assert json.loads((tmp_path / "metrics.json").read_text())["experiment"] == name
    return metrics


@pytest.fixture(scope="module")
def exp1(tmp_path_factory):
    path = tmp_path_factory.mktemp("exp1")
    return run_debug("exp1_body_schema", path), path


def test_exp1_body_schema_is_learned_from_touch(exp1):
    metrics, path = exp1
    gated = min(metrics["iou_by_angle"].values())
    assert gated > 0.25
    ungated_final = max(curve[-1][1] for k, curve in metrics["iou_curves"].items() if k.startswith("ungated"))
    assert gated > ungated_final  # the same stream without the touch gate learns less
    assert metrics["samples_to_iou_0.7"]["sample_budget"] == 400
    for fig in ("fig6_body_schema", "fig7_denoised_body_schema", "fig8_receptive_fields", "learning_curves"):
        assert (path / f"{fig}.png").stat().st_size > 20_000


def test_exp1_proximity_falls_with_distance_and_orientation_points_to_the_skin(exp1):
    metrics, _ = exp1
    assert metrics["n_targets_inside_peripersonal_space"] >= 5
    assert metrics["proximity_distance_spearman"] < -0.5
    assert metrics["orientation_error_deg_median"] < 45.0


def test_exp2_arm_moves(tmp_path):
    metrics = run_debug("exp2_arm_moves", tmp_path)
    targets = metrics["targets"]
    # C lies on the arm's path: the arm touches it (proximity 1, confirmed by the skin)
    assert any(targets["C"]["touched"]) and max(p or 0.0 for p in targets["C"]["proximity"]) == 1.0
    # A stays near the arm, B far from it
    assert max(p or 0.0 for p in targets["A"]["proximity"]) > max(p or 0.0 for p in targets["B"]["proximity"])
    # proximity and the true distance move against each other along the sweep
    assert targets["A"]["proximity_distance_spearman"] < 0
    assert (tmp_path / "fig11_proximity_orientation.png").exists()


def test_exp3_targets_approach_to_contact(tmp_path):
    metrics = run_debug("exp3_target_moves", tmp_path)
    for name, path in metrics["paths"].items():
        assert metrics["contact_at_end"][name], name
        assert path["proximity"][-1] == 1.0
        assert path["proximity"][-1] > path["proximity"][0]
        assert path["true_distance_m"][0] > path["true_distance_m"][-1]
    assert (tmp_path / "fig14_field_snapshots.png").exists()
