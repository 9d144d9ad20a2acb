"""experiment=frame_transform through the Hydra config tree, end to end (debug size)."""

import json
import subprocess
import sys

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from torchgf.experiments import register_configs, run_experiment
from torchgf.resources import config_dir


def compose_cfg(overrides):
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=overrides)


def test_debug_run_learns_the_transformation(tmp_path, device):
    cfg = compose_cfg(["experiment=frame_transform", "debug=frame_transform", f"device={device}"])
    metrics = run_experiment(cfg, run_dir=tmp_path)
    on_disk = json.loads((tmp_path / "metrics.json").read_text())
    assert on_disk["decoding_error_deg"] == pytest.approx(metrics["decoding_error_deg"])
    err, before = metrics["decoding_error_deg"], metrics["decoding_error_deg_before_learning"]
    # learning: the median error falls well below one output unit's spacing and far below chance
    assert err["median"] < metrics["head_unit_spacing_deg"]
    assert err["median"] < 0.2 * before["median"]
    assert metrics["train_loss_by_epoch"][-1] < metrics["train_loss_by_epoch"][0]
    assert (tmp_path / "frame_transform.png").stat().st_size > 10_000
    assert (tmp_path / "config.yaml").read_text().count("frame_transform") >= 1
    assert json.loads((tmp_path / "run_info.json").read_text())["identity"]["device"] == str(device)


def test_factored_mode_from_config(tmp_path):
    cfg = compose_cfg(["experiment=frame_transform", "debug=frame_transform", "experiment.layer.mode=factored", "experiment.layer.rank=16"])
    metrics = run_experiment(cfg, run_dir=tmp_path)
    assert metrics["mode"] == "factored"
    assert metrics["decoding_error_deg"]["median"] < 0.5 * metrics["decoding_error_deg_before_learning"]["median"]


def test_console_script_runs(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "torchgf.cli", "experiment=frame_transform", "debug=frame_transform",
         "experiment.epochs=1", f"hydra.run.dir={tmp_path}"],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert json.loads((tmp_path / "metrics.json").read_text())["experiment"] == "frame_transform"
