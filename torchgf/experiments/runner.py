"""Runs one composed Hydra config: seeds, calls the experiment, writes ``metrics.json`` atomically."""

from __future__ import annotations

import importlib
import inspect
import logging
import random
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

import torch

from torchgf.experiments.checkpoint import Checkpoint
from torchgf.experiments.io import atomic_write_json, atomic_write_text

log = logging.getLogger("torchgf")


@dataclass
class RunConfig:
    """The top of the config tree; ``experiment`` is filled by the ``experiment`` group."""

    seed: int = 0
    device: str = "cpu"
    resume: bool = False  # continue a learning run from run_dir/checkpoint.pt (same hydra.run.dir)
    checkpoint_every: int = 1  # epochs (or the experiment's learning steps) between checkpoints; 0: none
    threads: Optional[int] = None  # torch's CPU threads; None: 1 per job in a sweep (-m), torch's default otherwise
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


def _in_sweep() -> bool:
    try:
        from hydra.core.hydra_config import HydraConfig
        from hydra.types import RunMode

        return HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN
    except Exception:  # pragma: no cover - outside Hydra
        return False


def run_experiment(cfg: Any, run_dir: str | Path | None = None) -> dict:
    """Run the experiment that ``cfg.experiment`` describes; return (and write) its metrics."""
    from omegaconf import OmegaConf

    from torchgf.experiments import EXPERIMENTS

    if run_dir is None:
        from hydra.core.hydra_config import HydraConfig

        run_dir = HydraConfig.get().runtime.output_dir
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)

    if cfg.experiment is None:
        raise ValueError("no experiment selected: pass experiment=<name>, one of " + ", ".join(EXPERIMENTS))
    name = cfg.experiment.name
    if name not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {name!r}; known: {', '.join(EXPERIMENTS)}")
    device = torch.device(cfg.device)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"device={cfg.device!r} was asked for but CUDA is not available here")

    threads = cfg.get("threads")
    if threads is None and _in_sweep():
        threads = 1  # parallel jobs share the cores: one thread each avoids oversubscription
    if threads is not None:
        if threads < 1:
            raise ValueError(f"threads must be >= 1 or null, got {threads}")
        torch.set_num_threads(int(threads))

    atomic_write_text(run_dir / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True))
    module = importlib.import_module(EXPERIMENTS[name])
    exp_cfg = OmegaConf.to_object(cfg.experiment)
    seed_everything(cfg.seed)
    log.info("experiment %s, seed %d, device %s, writing to %s", name, cfg.seed, device, run_dir)
    kwargs: dict[str, Any] = {"seed": int(cfg.seed), "device": device}
    checkpoint = None
    if "checkpoint" in inspect.signature(module.run).parameters:
        checkpoint = Checkpoint(run_dir / "checkpoint.pt", every=int(cfg.checkpoint_every), resume=bool(cfg.resume))
        kwargs["checkpoint"] = checkpoint
    metrics = module.run(exp_cfg, run_dir, **kwargs)
    metrics = {"experiment": name, "seed": int(cfg.seed), **metrics}
    atomic_write_json(run_dir / "metrics.json", metrics)
    if checkpoint is not None:
        checkpoint.remove()  # the run is complete: its results, not its checkpoint, stay
    log.info("metrics written to %s", run_dir / "metrics.json")
    return metrics
