"""Refuse before the run starts, and lose nothing (issue 25, items 1 and 4).

A bad experiment value, an unknown ``+`` key, an empty run folder or a path that cannot be read
or written is refused in one line, exit status 1, before the run folder is created; a run that
fails after it began is recorded as failed and does not hold its folder against a corrected
rerun; ``record=R replay=R`` and an existing recording are refused (the 26 MB recording of the
probe was replaced by an empty one).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from torchgf.experiments import register_configs
from torchgf.experiments.run_folder import RunRefused
from torchgf.resources import config_dir

CLI = [sys.executable, "-m", "torchgf.cli"]


def compose_cfg(overrides):
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=overrides)


def debug(name, *overrides):
    return [f"experiment={name}", f"debug={name}", "threads=1", *overrides]


@pytest.fixture(scope="module")
def not_a_recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("files") / "notes.txt"
    path.write_text("not a recording\n")
    return path


# a sample of the probe's class of bad experiment values: each is refused by prepare, naming it
BAD_VALUES = [
    ("frame_transform", "experiment.layer.mode=ful", "experiment.layer: mode must be one of"),
    ("frame_transform", "experiment.epochs=0", "experiment.epochs must be an integer >= 1, got 0"),
    ("frame_transform", "experiment.optimizer.lr=-1", "experiment.optimizer: Invalid learning rate"),
    ("frame_transform", "experiment.n_retina=1", "experiment.n_retina must be an integer >= 2"),
    ("exp1_body_schema", "experiment.model.mode=sparce", "experiment.model: mode must be one of"),
    ("exp1_body_schema", "experiment.learning.n_events=0", "experiment.learning.n_events must be an integer >= 1"),
    ("exp1_body_schema", "experiment.learning.p_touch=1.5", "experiment.learning.p_touch must be a finite number in [0, 1]"),
    ("exp2_arm_moves", "experiment.targets=[]", "experiment.targets must name at least one target"),
    ("exp2_arm_moves", "experiment.body_schema=/nonexistent/body_schema.pt", "experiment.body_schema '/nonexistent/body_schema.pt': no such file"),
    ("exp3_target_moves", "experiment.steps=1", "experiment.steps must be an integer >= 2"),
    ("exp3_target_moves", "experiment.vision.subpixel=foo", "experiment.vision: subpixel must be one of"),
    ("multi_joint", "experiment.n_events=0", "experiment.n_events must be a positive integer"),
    ("multi_joint", "experiment.n_figure_poses=50", "experiment.n_figure_poses must be <= n_eval_poses"),
    ("tool_use", "experiment.tool_maps=[both]", "experiment.tool_maps must be a non-empty list"),
    ("tool_use", "experiment.n_tool_touches=0", "experiment.n_tool_touches must be an integer >= 1"),
    ("tool_use", "experiment.tool_wrist_units=2", "experiment.tool_wrist_units must be an integer >= 3"),
    ("gating_light_dark", "experiment.explore_steps=0", "experiment.explore_steps must be an integer >= 1"),
    ("gating_light_dark", "experiment.model.quality=foo", "experiment.model: quality must be one of"),
    ("gating_light_dark", "experiment.exploration.speed=0", "experiment.exploration: speed must lie in"),
    ("gating_light_dark", "experiment.light_switch_probability=2", "experiment.light_switch_probability must be"),
    ("gating_light_dark", "replay", "is not a torchgf recording"),
    ("gating_light_dark", "experiment.world.ir_rays=0", "experiment.world: ir_rays must be an int in [1, 2048]"),
]


@pytest.mark.parametrize("name,override,message", BAD_VALUES, ids=[f"{n}-{o}" for n, o, _ in BAD_VALUES])
def test_a_bad_experiment_value_is_refused_before_the_run_folder_exists(tmp_path, not_a_recording, name, override, message):
    from torchgf.experiments.runner import prepare

    if override == "replay":
        override = f"experiment.replay={not_a_recording}"
    run_dir = tmp_path / "run"
    with pytest.raises(RunRefused) as info:
        prepare(compose_cfg(debug(name, override)), run_dir)
    assert message in str(info.value) and "\n" not in str(info.value)
    assert not run_dir.exists()


@pytest.mark.parametrize("override,message", [
    ("+experiment.bogus=1", "unknown setting(s) experiment.bogus"),
    ("+experiment.layer.bogus=1", "unknown setting(s) experiment.layer.bogus"),
    ("+bogus=1", "unknown setting(s) bogus"),
    ("hydra.run.dir=", "hydra.run.dir is empty"),
    ("experiment.epochs=0", "experiment.epochs must be an integer >= 1"),
])
def test_the_command_refuses_in_one_line_and_leaves_no_folder(tmp_path, override, message):
    run_dir = tmp_path / "runs" / "run"
    args = CLI + debug("frame_transform", f"hydra.run.dir={run_dir}", override)
    proc = subprocess.run(args, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 1
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("torchgf: error: ") and message in lines[0], proc.stderr
    assert not (tmp_path / "runs").exists() and list(tmp_path.iterdir()) == []  # nothing written, not even cwd


def test_a_sweep_job_refused_before_it_began_leaves_no_job_folder(tmp_path):
    args = CLI + ["-m", "experiment=frame_transform", "debug=frame_transform", "experiment.epochs=0,1",
                  "hydra/launcher=basic", f"hydra.sweep.dir={tmp_path / 'sweep'}"]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 1 and "experiment.epochs must be an integer >= 1, got 0" in proc.stderr
    jobs = sorted(p.name for p in (tmp_path / "sweep").iterdir() if p.is_dir())
    assert jobs == ["1"], jobs  # job 0 was refused before it began; job 1 ran
    assert (tmp_path / "sweep" / "1" / "metrics.json").is_file()


def test_a_failed_run_is_recorded_and_does_not_hold_its_folder(tmp_path, monkeypatch):
    from torchgf.experiments import frame_transform, run_experiment

    run_dir = tmp_path / "run"

    def fail(*args, **kwargs):
        raise FloatingPointError("training diverged at epoch 1 (loss nan): lower experiment.optimizer.lr=2.0")

    with monkeypatch.context() as mp:
        mp.setattr(frame_transform, "run", lambda cfg, run_dir, *, seed, device, checkpoint=None: fail())
        with pytest.raises(FloatingPointError):
            run_experiment(compose_cfg(debug("frame_transform", "experiment.optimizer.lr=2.0")), run_dir)
    info = json.loads((run_dir / "run_info.json").read_text())
    assert info["status"] == "failed" and info["error"].startswith("FloatingPointError: training diverged")
    # the corrected rerun (another config) in the same folder runs
    metrics = run_experiment(compose_cfg(debug("frame_transform", "experiment.optimizer.lr=1.0")), run_dir)
    assert metrics["experiment"] == "frame_transform"
    assert json.loads((run_dir / "run_info.json").read_text())["status"] == "complete"


def test_an_input_in_the_run_folder_or_an_unwritable_cache_is_refused(tmp_path):
    from torchgf.experiments.runner import prepare

    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "body_schema.pt").write_bytes(b"x")
    with pytest.raises(RunRefused, match="lies in this run's own folder"):
        prepare(compose_cfg(debug("exp2_arm_moves", f"experiment.body_schema={run_dir / 'body_schema.pt'}")), run_dir)
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(RunRefused, match=r"experiment.cache_dir .* cannot be made: .* is not a folder"):
        prepare(compose_cfg(debug("tool_use", f"experiment.cache_dir={blocker / 'cache'}")), tmp_path / "run2")
    assert not (tmp_path / "run2").exists()


# -- item 1: no run destroys an input --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A short recording of the debug gating run's world."""
    from hydra_zen import instantiate

    from torchgf.experiments.gating_light_dark import make_world
    from torchgf.robots.khepera import Khepera

    cfg_node = compose_cfg(debug("gating_light_dark")).experiment
    from omegaconf import OmegaConf

    cfg = OmegaConf.to_object(cfg_node)
    path = tmp_path_factory.mktemp("rec") / "stream.rec"
    cfg.record, cfg.replay = str(path), None
    with make_world(cfg, 0) as world:
        policy = instantiate(cfg.exploration)(Khepera(), seed=0)
        obs = world.reset()
        for _ in range(5):
            obs = world.step(policy(obs.ir))
        world.save_recording(path)
    return path


def test_record_onto_the_replayed_recording_is_refused_and_the_recording_kept(recording, tmp_path):
    from torchgf.experiments.runner import prepare

    before = recording.read_bytes()
    for extra in ([], ["experiment.overwrite_record=true"]):
        with pytest.raises(RunRefused, match="experiment.record and experiment.replay are the same file"):
            prepare(compose_cfg(debug("gating_light_dark", f"experiment.record={recording}",
                                      f"experiment.replay={recording}", *extra)), tmp_path / "run")
    assert recording.read_bytes() == before and not (tmp_path / "run").exists()


def test_an_existing_recording_is_replaced_only_when_asked(recording, tmp_path):
    from torchgf.experiments.runner import prepare

    with pytest.raises(RunRefused, match="exists: pass experiment.overwrite_record=true"):
        prepare(compose_cfg(debug("gating_light_dark", f"experiment.record={recording}")), tmp_path / "run")
    prepare(compose_cfg(debug("gating_light_dark", f"experiment.record={recording}", "experiment.overwrite_record=true")),
            tmp_path / "run")  # asked for: accepted
    with pytest.raises(RunRefused, match="is a folder, not a file"):
        prepare(compose_cfg(debug("gating_light_dark", f"experiment.record={tmp_path}")), tmp_path / "run")


def test_a_world_never_writes_its_recording_over_the_one_it_replays(recording):
    from torchgf.sim.khepera.world import KheperaWorld
    from torchgf.sim.recording import read_recording

    settings = read_recording(recording, world_version=__import__("torchgf.sim.khepera.world").sim.khepera.world.WORLD_VERSION).settings
    before = recording.read_bytes()
    world = KheperaWorld(**{k: v for k, v in settings.items() if k not in ("urdf", "seed")}, seed=settings["seed"],
                         record=True, replay=str(recording))
    with pytest.raises(ValueError, match="the recording this world replays"):
        world.save_recording(Path(str(recording)))
    assert recording.read_bytes() == before


def test_a_full_disk_at_the_cache_keeps_the_artifact_in_the_run_folder(tmp_path, monkeypatch, caplog):
    """The learned schema is written into the run folder first; a cache that cannot be written
    (ENOSPC here) costs one warning, and the run finishes."""
    import errno
    import logging

    import torch

    import torchgf.atomic_files as io
    import torchgf.artifacts as artifacts
    from torchgf.experiments import run_experiment

    cache = tmp_path / "cache"
    original = io.atomic_torch_save

    def full_disk(obj, path):
        if Path(path).parent == cache:
            raise OSError(errno.ENOSPC, "No space left on device")
        return original(obj, path)

    monkeypatch.setattr(artifacts, "atomic_torch_save", full_disk)
    with caplog.at_level(logging.WARNING, logger="torchgf"):
        metrics = run_experiment(compose_cfg(debug("tool_use", f"experiment.cache_dir={cache}",
                                                   "experiment.tool_maps=[shared]")), tmp_path / "run")
    assert metrics["body_schema"].startswith("learned from")
    assert any("could not write the cached" in r.getMessage() and "No space left" in r.getMessage() for r in caplog.records)
    saved = torch.load(tmp_path / "run" / "body_schema.pt", weights_only=True)
    assert "state_dict" in saved and saved["artifact"]["kind"] == "multi_joint_body_schema"
    assert json.loads((tmp_path / "run" / "run_info.json").read_text())["status"] == "complete"


def test_a_wrist_code_for_a_tool_map_that_has_none_is_refused(tmp_path):
    from torchgf.experiments.runner import prepare

    with pytest.raises(RunRefused) as info:
        prepare(compose_cfg(debug("tool_use", "experiment.tool_wrist_units=20", "experiment.tool_outputs=pixels")), tmp_path / "run")
    assert "experiment.tool_wrist_units sets the hand-frame tool map's wrist code" in str(info.value)
    assert not (tmp_path / "run").exists()
