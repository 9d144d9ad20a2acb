"""A run folder belongs to one run at a time; a finished run or a run of another config is never
overwritten; the run-level settings are refused by name where they enter (before any folder is made)."""

import fcntl
import json
import os

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from torchgf.experiments import register_configs, run_experiment
from torchgf.experiments.run_folder import RUN_INFO, RunFolder, RunRefused, flatten_config, run_identity
from torchgf.resources import config_dir

A = {"experiment.lr": 2.0, "seed": 0}
B = {"experiment.lr": 5.0, "seed": 0}


def compose_cfg(overrides):
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=overrides)


def test_a_second_run_into_a_locked_folder_is_refused_until_the_first_ends(tmp_path):
    with RunFolder(tmp_path, A):
        with pytest.raises(RunRefused, match=rf"run folder {tmp_path} is in use by another run \(pid {os.getpid()}\)"):
            RunFolder(tmp_path, A).__enter__()
    with RunFolder(tmp_path, A):  # released on exit; the .lock file left behind is not a lock
        pass


def test_a_lock_held_by_another_process_refuses_the_runner(tmp_path):
    fd = os.open(tmp_path / ".lock", os.O_RDWR | os.O_CREAT)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(RunRefused, match="is in use by another run"):
            run_experiment(compose_cfg(["experiment=frame_transform", "debug=frame_transform"]), tmp_path)
    finally:
        os.close(fd)
    assert not (tmp_path / "metrics.json").exists() and not (tmp_path / "config.yaml").exists()


def test_a_folder_of_another_config_is_refused_naming_the_keys(tmp_path):
    with RunFolder(tmp_path, A):
        pass  # an interrupted run without a checkpoint
    with pytest.raises(RunRefused, match=r"holds a run of another config \(experiment.lr 2.0 -> 5.0\)"):
        RunFolder(tmp_path, B).__enter__()
    assert json.loads((tmp_path / RUN_INFO).read_text())["identity"] == A
    with RunFolder(tmp_path, A):  # the same config starts afresh: nothing was saved to lose
        pass


@pytest.mark.parametrize("resume", [False, True])
def test_a_finished_run_is_never_overwritten(tmp_path, resume):
    with RunFolder(tmp_path, A) as folder:
        (tmp_path / "metrics.json").write_text('{"a": 1}\n')
        wall = folder.finish()
    info = json.loads((tmp_path / RUN_INFO).read_text())
    assert info["status"] == "complete" and info["wall_time_s"] == pytest.approx(wall, abs=1e-3)
    with pytest.raises(RunRefused, match="holds a finished run"):
        RunFolder(tmp_path, A, resume=resume).__enter__()
    assert (tmp_path / "metrics.json").read_text() == '{"a": 1}\n'


def test_an_interrupted_run_with_a_checkpoint_needs_resume(tmp_path):
    with RunFolder(tmp_path, A):
        (tmp_path / "checkpoint.pt").write_bytes(b"x")
    with pytest.raises(RunRefused, match="pass resume=true to continue it, or delete checkpoint.pt"):
        RunFolder(tmp_path, A).__enter__()
    with RunFolder(tmp_path, A, resume=True):
        pass


def test_an_unreadable_record_and_an_unwritable_folder_are_refused(tmp_path):
    (tmp_path / RUN_INFO).write_text("[1, 2")
    with pytest.raises(RunRefused, match=f"holds an unreadable {RUN_INFO}"):
        RunFolder(tmp_path, A).__enter__()
    (tmp_path / "file").write_text("")
    with pytest.raises(RunRefused, match="cannot write the run folder .*file/run: Not a directory"):
        RunFolder(tmp_path / "file" / "run", A).__enter__()


def test_a_refused_run_puts_the_folder_record_back(tmp_path):
    with RunFolder(tmp_path, A, resume=True):
        pass
    before = (tmp_path / RUN_INFO).read_text()
    with pytest.raises(RunRefused, match="refused inside"):
        with RunFolder(tmp_path, A, resume=True):
            raise RunRefused("refused inside")
    assert (tmp_path / RUN_INFO).read_text() == before


def test_identity_is_the_flat_experiment_config_seed_device_and_threads():
    cfg = compose_cfg(["experiment=frame_transform", "seed=5", "experiment.layer.mode=sparse"])
    identity = run_identity(cfg)
    assert identity["seed"] == 5 and identity["device"] == "cpu" and identity["threads"] is None
    assert identity["experiment.layer.mode"] == "sparse" and identity["experiment.optimizer.lr"] == 2.0
    assert flatten_config({"a": {"b": [1, 2], "c": {"d": None}}}) == {"a.b": [1, 2], "a.c.d": None}


@pytest.mark.parametrize("override,message", [
    ("seed=18446744073709551616", "seed must be an integer in [0, 18446744073709551615]"),
    ("seed=-1", "seed must be an integer in [0, 18446744073709551615] (2**64 - 1), got -1"),
    ("device=meta", "device='meta' is not supported: expected one of cpu, cuda, cuda:N, mps"),
    ("device=gpu0", "device='gpu0' is not a torch device"),
    ("threads=0", "threads must be null or an integer in [1, "),
    ("threads=100000", "got 100000"),
    ("checkpoint_every=-1", "checkpoint_every must be an integer >= 0 (0: no checkpoints), got -1"),
])
def test_run_settings_are_refused_by_name_before_any_folder_is_made(tmp_path, override, message):
    with pytest.raises(RunRefused) as info:
        run_experiment(compose_cfg(["experiment=frame_transform", "debug=frame_transform", override]), tmp_path / "r")
    assert message in str(info.value)
    assert not (tmp_path / "r").exists()


def test_cuda_is_refused_where_there_is_none(tmp_path):
    import torch

    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    with pytest.raises(RunRefused, match="CUDA is not available here"):
        run_experiment(compose_cfg(["experiment=frame_transform", "device=cuda"]), tmp_path / "r")
