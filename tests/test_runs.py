"""Runs as researchers use them: reproducible metrics, atomic results, resumable learning,
multirun sweeps and their summary, the cluster launcher configs, and config errors."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from torchgf.experiments.checkpoint import Checkpoint
from torchgf.atomic_files import atomic_path, atomic_write_json

CLI = [sys.executable, "-m", "torchgf.cli"]


def run_cli(args, cwd, timeout=300, check=True):
    proc = subprocess.run(CLI + args, capture_output=True, text=True, timeout=timeout, cwd=cwd)
    if check:
        assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def test_same_config_and_seed_give_byte_identical_metrics(tmp_path):
    # threads is part of the config: a multithreaded BLAS may split a sum differently from run to
    # run (seen about once in three full test runs here with 2 threads); one thread is exact
    procs = [run_cli(["experiment=frame_transform", "debug=frame_transform", "seed=7", "threads=1", f"hydra.run.dir={tmp_path / name}"],
                     cwd=tmp_path) for name in ("a", "b")]
    a, b = (tmp_path / "a" / "metrics.json").read_bytes(), (tmp_path / "b" / "metrics.json").read_bytes()
    assert a == b, f"metrics differ between two identical runs:\n{a.decode()}\n---\n{b.decode()}"
    # the run talks: its key metrics, one line each, and its wall time, recorded beside metrics.json
    assert "decoding error (deg): median, p95:" in procs[0].stdout and "wall time" in procs[0].stdout
    info = json.loads((tmp_path / "a" / "run_info.json").read_text())
    assert info["status"] == "complete" and info["wall_time_s"] > 0 and "wall" not in a.decode()
    run_cli(["experiment=frame_transform", "debug=frame_transform", "seed=8", "threads=1", f"hydra.run.dir={tmp_path / 'c'}"], cwd=tmp_path)
    assert (tmp_path / "c" / "metrics.json").read_bytes() != a
    # the composed config is saved beside the results
    assert "seed: 7" in (tmp_path / "a" / "config.yaml").read_text()


def test_killed_run_leaves_no_metrics_and_resumes_to_the_same_metrics(tmp_path):
    args = ["experiment=frame_transform", "debug=frame_transform", "experiment.epochs=400", "seed=3", "threads=1"]
    run_dir = tmp_path / "interrupted"
    proc = subprocess.Popen(CLI + args + [f"hydra.run.dir={run_dir}"], cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ckpt = run_dir / "checkpoint.pt"
    deadline = time.time() + 120
    while not ckpt.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    try:  # a second run into the folder while the first runs: refused in one line, nothing touched
        second = run_cli(args + [f"hydra.run.dir={run_dir}"], cwd=tmp_path, check=False)
        assert proc.poll() is None, "the first run ended before the second was tried: lengthen it"
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    assert second.returncode == 1 and second.stderr.splitlines() == [
        f"torchgf: error: run folder {run_dir} is in use by another run (pid {proc.pid}): "
        "wait for it to end or choose another hydra.run.dir"]
    assert "seed=3" in (run_dir / ".hydra" / "overrides.yaml").read_text()
    assert ckpt.exists(), "no checkpoint was written before the kill"
    assert not (run_dir / "metrics.json").exists()
    step = torch.load(ckpt, weights_only=True)["step"]
    assert 0 < step < 400
    # the killed run's lock died with it (the kernel drops a flock with its process): a resume under
    # another config reaches the folder's record and is refused by it; the same config resumes
    other = run_cli(args + [f"hydra.run.dir={run_dir}", "resume=true", "experiment.optimizer.lr=5.0"], cwd=tmp_path, check=False)
    assert other.returncode == 1 and other.stderr.splitlines() == [
        f"torchgf: error: run folder {run_dir} holds a run of another config (experiment.optimizer.lr 2.0 -> 5.0): "
        "choose another hydra.run.dir"]
    run_cli(args + [f"hydra.run.dir={run_dir}", "resume=true"], cwd=tmp_path)
    run_cli(args + [f"hydra.run.dir={tmp_path / 'straight'}"], cwd=tmp_path)
    assert (run_dir / "metrics.json").read_bytes() == (tmp_path / "straight" / "metrics.json").read_bytes()
    assert not ckpt.exists()  # a finished run removes its checkpoint


def test_atomic_write_leaves_old_file_on_failure(tmp_path):
    path = tmp_path / "metrics.json"
    atomic_write_json(path, {"a": 1})
    with pytest.raises(RuntimeError):
        with atomic_path(path) as tmp:
            tmp.write_text('{"a": ')  # half written...
            raise RuntimeError("crash")  # ...then the process dies
    assert json.loads(path.read_text()) == {"a": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.json"]
    with pytest.raises(ValueError, match=r"metrics.b\[1\] is nan"):
        atomic_write_json(path, {"b": [1.0, float("nan")]})
    assert json.loads(path.read_text()) == {"a": 1}


def test_checkpoint_refuses_pickled_objects(tmp_path):
    path = tmp_path / "checkpoint.pt"
    torch.save({"step": 1, "evil": Path("x")}, path)  # an arbitrary object: not weights-only
    with pytest.raises(ValueError, match="cannot resume"):
        Checkpoint(path, resume=True).load()


def test_multirun_in_parallel_then_summarize(tmp_path):
    sweep = tmp_path / "multirun"
    run_cli(["-m", "experiment=frame_transform", "debug=frame_transform", "experiment.epochs=2", "seed=0,1", "experiment.layer.mode=full,diagonal",
             f"hydra.sweep.dir={sweep}"], cwd=tmp_path)
    assert len(list(sweep.glob("*/metrics.json"))) == 4
    proc = subprocess.run([sys.executable, "-m", "torchgf.experiments.summarize", str(sweep)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    import csv

    rows = list(csv.DictReader((sweep / "summary.csv").open()))
    median = {r["config"]: r for r in rows if r["metric"] == "decoding_error_deg.median"}
    assert len(median) == 2 and all(r["n"] == "2" for r in median.values())
    per_run = list(csv.DictReader((sweep / "runs.csv").open()))
    for config, r in median.items():
        values = [float(p["decoding_error_deg.median"]) for p in per_run if p["config"] == config]
        assert float(r["mean"]) == pytest.approx(sum(values) / len(values))
    assert (sweep / "summary.png").stat().st_size > 10_000
    # a sweep again into the same folder (its first job's folder holds a finished run): the job is
    # refused, reported in one line, no traceback, nothing touched
    before = {p: p.read_bytes() for p in sweep.glob("*/metrics.json")}
    again = run_cli(["-m", "experiment=frame_transform", "debug=frame_transform", "experiment.epochs=2", "seed=0",
                     "experiment.layer.mode=full", f"hydra.sweep.dir={sweep}"], cwd=tmp_path, check=False)
    assert again.returncode == 1
    assert "holds a finished run" in again.stderr and "Traceback" not in again.stderr, again.stderr[-3000:]
    assert {p: p.read_bytes() for p in sweep.glob("*/metrics.json")} == before


def test_summarize_errors(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "torchgf.experiments.summarize", str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode != 0 and "no metrics.json" in proc.stderr


def test_cluster_launcher_config_composes(tmp_path):
    proc = run_cli(["hydra/launcher=slurm", "--cfg", "hydra", "-p", "hydra.launcher"], cwd=tmp_path)
    assert "SlurmLauncher" in proc.stdout and "cpus_per_task: 2" in proc.stdout


@pytest.mark.parametrize("override,message", [
    ("experiment.foo=1", "Key 'foo' not in 'Config'"),
    ("experiment.epochs=abc", "Value 'abc' of type 'str' could not be converted to Integer"),
    ("experiment.layer.foo=1", "Key 'foo' not in 'PartialBuilds_GainField'"),
    ("foo=1", "Key 'foo' not in 'RunConfig'"),
    ("experiment=nope", "Could not find 'experiment/nope'"),
])
def test_config_errors_are_one_clear_line(tmp_path, override, message):
    proc = run_cli(["experiment=frame_transform", override, f"hydra.run.dir={tmp_path / 'r'}"], cwd=tmp_path, check=False)
    assert proc.returncode != 0
    assert message in proc.stderr.splitlines()[0] + proc.stderr.splitlines()[1] + proc.stderr.splitlines()[2]
    assert not (tmp_path / "r" / "metrics.json").exists()


def test_refusals_at_the_command_line_are_one_line(tmp_path):
    (tmp_path / "file").write_text("")
    frame = ["experiment=frame_transform", "debug=frame_transform"]
    cases = [
        (frame + ["seed=18446744073709551616"], "torchgf: error: seed must be an integer in [0, 18446744073709551615]"),
        (frame + [f"hydra.run.dir={tmp_path / 'file' / 'run'}"], "torchgf: error: cannot write the run folder"),
        (["experiment=gating_light_dark", "resume=true"], "torchgf: error: experiment gating_light_dark keeps no checkpoint"),
    ]
    for args, message in cases:
        proc = run_cli([f"hydra.run.dir={tmp_path / 'r'}", *args], cwd=tmp_path, check=False)
        assert proc.returncode == 1 and len(proc.stderr.splitlines()) == 1, proc.stderr
        assert proc.stderr.startswith(message), proc.stderr
    assert not (tmp_path / "r" / "metrics.json").exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_run_folder_is_one_line(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        proc = run_cli(["experiment=frame_transform", f"hydra.run.dir={folder}"], cwd=tmp_path, check=False)
    finally:
        folder.chmod(0o755)
    assert proc.returncode == 1 and proc.stderr.splitlines() == [
        f"torchgf: error: cannot write the run folder {folder} (hydra.run.dir): Permission denied"]


@pytest.mark.parametrize("every_s,lines", [(1e9, 1), (0.0, 6)])
def test_progress_writes_few_plain_lines_when_stderr_is_not_a_terminal(caplog, every_s, lines):
    import logging

    from torchgf.experiments.progress import progress

    with caplog.at_level(logging.INFO, logger="torchgf"):
        items = list(progress(range(2, 7), desc="epochs", initial=2, total=7, every_s=every_s))
    assert items == [2, 3, 4, 5, 6]
    records = [r.getMessage() for r in caplog.records if r.name == "torchgf"]
    assert len(records) == lines  # one line per update at every_s=0, else only the closing one
    assert records[-1].startswith("epochs: 7/7 done")
    with caplog.at_level(logging.INFO, logger="torchgf"):
        caplog.clear()
        assert list(progress(range(3), desc="off", enabled=False)) == [0, 1, 2]
    assert not caplog.records


def test_a_run_retains_freed_memory_unless_told_not_to_and_its_metrics_do_not_change(tmp_path, monkeypatch):
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from torchgf.experiments import register_configs, run_experiment, runner
    from torchgf.resources import config_dir

    calls = []
    monkeypatch.setattr(runner, "retain_freed_memory", lambda enabled: calls.append(enabled) or True)
    register_configs()
    for name, setting in (("kept", []), ("not", ["retain_freed_memory=false"])):
        GlobalHydra.instance().clear()
        with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
            cfg = compose(config_name="config", overrides=["experiment=frame_transform", "debug=frame_transform",
                                                            "threads=1", *setting])
        run_experiment(cfg, run_dir=tmp_path / name)
    assert calls == [True]  # the default run only
    assert (tmp_path / "kept" / "metrics.json").read_bytes() == (tmp_path / "not" / "metrics.json").read_bytes()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        with pytest.raises(Exception, match="retain_freed_memory"):
            compose(config_name="config", overrides=["retain_freed_memory=maybe"])
