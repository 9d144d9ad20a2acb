"""Runs one composed Hydra config: checks the whole config before anything is written
(:func:`prepare`), owns the run folder, seeds, calls the experiment, writes ``metrics.json``
atomically, logs a summary and records the wall time.

:func:`prepare` refuses, in one line (:class:`RunRefused`) and before the run folder is claimed
or created: an unknown key (one added with ``+`` that no experiment reads), a value the
experiment's :func:`check` refuses (every constructor it runs is instantiated, or dry-run on the
``meta`` device, and every path it reads or writes is checked for existence, type and
writability), an empty run folder, and a run folder that holds a finished run or a run of another
config. The ``torchgf`` command calls it from a Hydra callback before Hydra creates the folder.

The interface an experiment module offers the runner:

- ``Config`` and ``run(cfg, run_dir, *, seed, device[, checkpoint]) -> dict`` (required); the
  runner passes a :class:`~torchgf.experiments.checkpoint.Checkpoint` when ``run`` takes a
  ``checkpoint`` parameter, and refuses ``resume=true`` for one that does not;
- ``check(cfg, run_dir)`` (optional): refuse a bad experiment config (``ValueError``,
  ``TypeError``, ``FileNotFoundError``, one line each) without running anything long;
- ``summary(metrics) -> dict[str, Any]`` (optional): the key metrics logged at the end of the
  run, one line each; without it the top-level numbers and strings of the metrics are logged.
"""

from __future__ import annotations

import importlib
import inspect
import logging
import math
import os
import random
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

import torch

from torchgf.allocator import retain_freed_memory
from torchgf.experiments.checkpoint import Checkpoint
from torchgf.atomic_files import atomic_write_json, atomic_write_text
from torchgf.experiments.run_folder import RunFolder, RunRefused, check_folder, run_identity

log = logging.getLogger("torchgf")

SEED_MAX = 2**64 - 1  # torch.manual_seed takes seeds in [0, 2**64 - 1] (negative ones wrap onto that range)
DEVICE_TYPES = ("cpu", "cuda", "mps")  # the devices the experiments are written for (meta has no values)


@dataclass
class RunConfig:
    """The top of the config tree; ``experiment`` is filled by the ``experiment`` group."""

    seed: int = 0  # in [0, 2**64 - 1]
    device: str = "cpu"  # cpu, cuda, cuda:N or mps
    resume: bool = False  # continue a learning run from run_dir/checkpoint.pt (same hydra.run.dir, same config)
    checkpoint_every: int = 1  # epochs (or the experiment's learning steps) between checkpoints; 0: none
    threads: Optional[int] = None  # torch's CPU threads, 1..cores; None: 1 per job in a sweep (-m), torch's default otherwise
    # keep freed memory in the process for reuse (glibc; torchgf.allocator): a run's large per-step
    # temporaries then reuse their pages instead of faulting in fresh ones; process-wide, and the
    # process's resident size no longer shrinks back. false: glibc's defaults, as left
    retain_freed_memory: bool = True
    experiment: Any = None


def register_configs() -> None:
    """Store the root schema and every experiment's schema in Hydra's ConfigStore."""
    from hydra.core.config_store import ConfigStore

    from torchgf.experiments import EXPERIMENTS

    cs = ConfigStore.instance()
    cs.store(name="run_schema", node=RunConfig)
    for name, module_name in EXPERIMENTS.items():
        module = importlib.import_module(module_name)
        cs.store(group="experiment", name=f"{name}_schema", node=module.Config)


def seed_everything(seed: int) -> None:
    random.seed(seed)
    torch.manual_seed(seed)
    try:
        import numpy as np

        np.random.seed(seed % 2**32)
    except ImportError:  # pragma: no cover - numpy comes with every dependency
        pass


def in_sweep() -> bool:
    try:
        from hydra.core.hydra_config import HydraConfig
        from hydra.types import RunMode

        return HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN
    except Exception:  # pragma: no cover - outside Hydra
        return False


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def check_device(name: Any) -> torch.device:
    """``torch.device(name)`` for a device the experiments can run on here, else a one-line refusal."""
    try:
        device = torch.device(str(name))
    except (RuntimeError, ValueError) as exc:
        raise RunRefused(f"device={name!r} is not a torch device ({exc}); expected one of cpu, cuda, cuda:N, mps") from None
    if device.type not in DEVICE_TYPES:
        raise RunRefused(f"device={name!r} is not supported: expected one of cpu, cuda, cuda:N, mps")
    if device.type == "cuda":
        if not torch.cuda.is_available():
            raise RunRefused(f"device={name!r} was asked for but CUDA is not available here")
        if device.index is not None and device.index >= torch.cuda.device_count():
            raise RunRefused(f"device={name!r}: this machine has {torch.cuda.device_count()} CUDA device(s)")
    if device.type == "mps" and not torch.backends.mps.is_available():
        raise RunRefused(f"device={name!r} was asked for but MPS is not available here")
    return device


def check_run_settings(cfg: Any) -> tuple[int, torch.device, Optional[int], int]:
    """The run-level settings (seed, device, threads, checkpoint_every) checked; each bad one refused by name."""
    seed = cfg.seed
    if not _is_int(seed) or not 0 <= seed <= SEED_MAX:
        raise RunRefused(f"seed must be an integer in [0, {SEED_MAX}] (2**64 - 1), got {seed!r}")
    device = check_device(cfg.device)
    threads = cfg.get("threads")
    cores = os.cpu_count() or 1
    if threads is not None and (not _is_int(threads) or not 1 <= threads <= cores):
        raise RunRefused(f"threads must be null or an integer in [1, {cores}] (this machine's cores), got {threads!r}")
    every = cfg.get("checkpoint_every", 1)
    if not _is_int(every) or every < 0:
        raise RunRefused(f"checkpoint_every must be an integer >= 0 (0: no checkpoints), got {every!r}")
    return int(seed), device, threads, int(every)


#: The exceptions an experiment's ``check`` or a constructor raises for a bad value: refused in one line.
REFUSALS = (ValueError, TypeError, LookupError, OSError, ImportError, RuntimeError)


def _first_line(exc: BaseException) -> str:
    lines = str(exc).strip().splitlines()
    return lines[0] if lines else type(exc).__name__


def unknown_keys(node: Any, schema: Any, prefix: str = "") -> list[str]:
    """The dotted keys of ``node`` (a DictConfig) that ``schema`` (its structured schema) lacks."""
    from omegaconf import DictConfig

    out = []
    for key in node.keys():
        if key not in schema:
            out.append(f"{prefix}{key}")
        else:
            child, schema_child = node._get_node(key), schema._get_node(key)
            if isinstance(child, DictConfig) and isinstance(schema_child, DictConfig) and not child._is_missing() \
                    and not child._is_none() and not schema_child._is_none() and not schema_child._is_missing():
                out.extend(unknown_keys(child, schema_child, f"{prefix}{key}."))
    return out


def check_run_dir(run_dir: Any) -> Path:
    """The run folder as a Path; an empty one (the current folder) or one that cannot be made and
    written is refused. Nothing is created."""
    if run_dir is None or not str(run_dir).strip():
        raise RunRefused("hydra.run.dir is empty: give the run its own folder (an empty one would write into "
                         "the current folder)")
    path = Path(str(run_dir)).expanduser()
    from torchgf.atomic_files import check_writable_folder

    try:
        check_writable_folder(path, "the run folder (hydra.run.dir)")
    except (ValueError, OSError) as exc:
        raise RunRefused(_first_line(exc)) from None
    return path


_CHECKED: set[str] = set()  # configs whose experiment check passed in this process (the callback's, then the run's)


@dataclass
class Prepared:
    """A config :func:`prepare` accepted: what the run needs."""

    name: str
    module: Any
    exp_cfg: Any
    seed: int
    device: torch.device
    threads: Optional[int]
    every: int
    resume: bool
    takes_checkpoint: bool
    identity: dict


def prepare(cfg: Any, run_dir: str | Path | None = None) -> Prepared:
    """Check the whole config before anything is written; see the module docstring.

    Raises:
        RunRefused: one line naming the setting at fault.
    """
    from omegaconf import OmegaConf

    from torchgf.experiments import EXPERIMENTS

    extra = [k for k in cfg.keys() if k not in RunConfig.__dataclass_fields__ and k != "hydra"]
    if extra:
        raise RunRefused(f"unknown setting(s) {', '.join(extra)}: no experiment reads them (known: "
                         f"{', '.join(RunConfig.__dataclass_fields__)})")
    if cfg.experiment is None:
        raise RunRefused("no experiment selected: pass experiment=<name>, one of " + ", ".join(EXPERIMENTS))
    name = cfg.experiment.get("name")
    if name not in EXPERIMENTS:
        raise RunRefused(f"unknown experiment {name!r}; known: {', '.join(EXPERIMENTS)}")
    seed, device, threads, every = check_run_settings(cfg)
    module = importlib.import_module(EXPERIMENTS[name])
    unknown = unknown_keys(cfg.experiment, OmegaConf.structured(module.Config), "experiment.")
    if unknown:
        raise RunRefused(f"unknown setting(s) {', '.join(unknown)}: experiment {name} does not read them "
                         f"(`torchgf experiment={name} --cfg job` lists its settings)")
    takes_checkpoint = "checkpoint" in inspect.signature(module.run).parameters
    resume = bool(cfg.resume)
    if resume and not takes_checkpoint:
        raise RunRefused(f"experiment {name} keeps no checkpoint, so it cannot resume: drop resume=true")
    try:
        exp_cfg = OmegaConf.to_object(cfg.experiment)
        identity = run_identity(cfg)
    except Exception as exc:  # omegaconf's validation and interpolation errors
        raise RunRefused(f"experiment {name}: {_first_line(exc)}") from None
    if run_dir is not None:
        run_dir = check_run_dir(run_dir)
        check_folder(run_dir, identity, resume=resume)
    memo = json.dumps({"identity": identity, "run_dir": str(run_dir)}, sort_keys=True, default=str)
    if hasattr(module, "check") and memo not in _CHECKED:
        try:
            module.check(exp_cfg, run_dir)
        except RunRefused:
            raise
        except REFUSALS as exc:
            if os.environ.get("HYDRA_FULL_ERROR") == "1":
                raise
            raise RunRefused(f"experiment {name}: {_first_line(exc)}") from None
        _CHECKED.add(memo)
    return Prepared(name, module, exp_cfg, seed, device, threads, every, resume, takes_checkpoint, identity)


def _write_hydra_record(run_dir: Path, cfg: Any) -> None:
    """Hydra's ``.hydra/{config,hydra,overrides}.yaml``, written once the folder is ours
    (``hydra.output_subdir`` is null in ``configs/config.yaml``, so Hydra does not write them
    before the runner has checked the folder)."""
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf

    if not HydraConfig.initialized():
        return
    hydra_cfg = HydraConfig.get()
    record = run_dir / ".hydra"
    atomic_write_text(record / "config.yaml", OmegaConf.to_yaml(cfg))
    atomic_write_text(record / "hydra.yaml", OmegaConf.to_yaml(OmegaConf.create({"hydra": hydra_cfg})))
    atomic_write_text(record / "overrides.yaml", OmegaConf.to_yaml(hydra_cfg.overrides.task))


def summary_of(module: Any, metrics: dict) -> dict[str, Any]:
    """The key metrics to log: the experiment's ``summary(metrics)``, else the top-level numbers and strings."""
    if hasattr(module, "summary"):
        return dict(module.summary(metrics))
    return {k: v for k, v in metrics.items()
            if k not in ("experiment", "seed") and isinstance(v, (int, float, str)) and not isinstance(v, bool)}


def _remove_if_only(folder: Path, log_name: str) -> None:
    """Remove ``folder`` if it holds nothing but Hydra's job log (a job refused before it began:
    Hydra made the folder, the run leaves none behind)."""
    try:
        entries = [p.name for p in folder.iterdir()]
        if set(entries) <= {log_name}:
            for entry in entries:
                (folder / entry).unlink()
            folder.rmdir()
    except OSError:
        pass


def _fmt(value: Any) -> str:
    if isinstance(value, float) and math.isfinite(value):
        return f"{value:.4g}"
    return str(value)


def run_experiment(cfg: Any, run_dir: str | Path | None = None) -> dict:
    """Run the experiment that ``cfg.experiment`` describes; return (and write) its metrics.

    Raises:
        RunRefused: a bad run setting, a run folder in use or holding another run, or a resume
            that does not fit (each a one-line message naming the cause).
    """
    from omegaconf import OmegaConf

    created_by_hydra = None
    if run_dir is None:
        from hydra.core.hydra_config import HydraConfig

        hydra_cfg = HydraConfig.get()
        if not str(hydra_cfg.run.dir if not in_sweep() else hydra_cfg.sweep.dir).strip():
            raise RunRefused("hydra.run.dir is empty: give the run its own folder (an empty one would write "
                             "into the current folder)")
        run_dir = hydra_cfg.runtime.output_dir
        created_by_hydra = f"{hydra_cfg.job.name}.log"
    try:
        prepared = prepare(cfg, run_dir)
    except RunRefused:
        if created_by_hydra is not None:
            _remove_if_only(Path(run_dir), created_by_hydra)
        raise
    name, module, exp_cfg, seed, device = prepared.name, prepared.module, prepared.exp_cfg, prepared.seed, prepared.device
    threads, every, resume, identity = prepared.threads, prepared.every, prepared.resume, prepared.identity
    takes_checkpoint = prepared.takes_checkpoint
    run_dir = Path(run_dir)
    with RunFolder(run_dir, identity, resume=resume) as folder:
        _write_hydra_record(run_dir, cfg)
        if threads is None:  # parallel jobs share the cores: one thread each avoids oversubscription;
            # else the count the experiment runs fastest with, where its module names one (THREADS)
            threads = 1 if in_sweep() else getattr(module, "THREADS", None)
        if threads is not None:
            torch.set_num_threads(int(threads))
        if cfg.retain_freed_memory:
            retain_freed_memory(True)

        atomic_write_text(run_dir / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True))
        seed_everything(seed)
        log.info("experiment %s, seed %d, device %s, writing to %s", name, seed, device, run_dir)
        kwargs: dict[str, Any] = {"seed": seed, "device": device}
        checkpoint = None
        if takes_checkpoint:
            checkpoint = Checkpoint(run_dir / "checkpoint.pt", every=every, resume=resume, identity=identity)
            kwargs["checkpoint"] = checkpoint
        metrics = module.run(exp_cfg, run_dir, **kwargs)
        metrics = {"experiment": name, "seed": seed, **metrics}
        atomic_write_json(run_dir / "metrics.json", metrics)
        wall = folder.finish()
        if checkpoint is not None:
            if resume and not checkpoint.was_read:
                log.warning("experiment %s never read its checkpoint: resume=true had no effect", name)
            checkpoint.remove()  # the run is complete: its results, not its checkpoint, stay
    for key, value in summary_of(module, metrics).items():
        log.info("  %s: %s", key, _fmt(value))
    log.info("metrics written to %s (wall time %.1f s, in run_info.json)", run_dir / "metrics.json", wall)
    return metrics
