"""The ``torchgf`` command (and ``python scripts/run.py``): one Hydra app over ``configs/``.

    torchgf                                   # the default experiment
    torchgf experiment=frame_transform seed=3
    torchgf -m experiment=exp1_body_schema seed=0,1,2   # a sweep, in parallel (joblib)

A run that the runner refuses (a bad run setting, a run folder in use or holding another run, a
resume that does not fit) ends with one line on stderr and exit status 1, in a sweep too (after
Hydra's line naming the job's overrides); so does a run folder
that cannot be written (checked by :class:`RunFolderCheck` before Hydra writes its log there).
``HYDRA_FULL_ERROR=1`` gives the traceback instead.
"""

from __future__ import annotations

import logging
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

import hydra
from hydra.errors import CompactHydraException
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from torchgf.experiments import register_configs, run_experiment
from torchgf.experiments.run_folder import RunRefused
from torchgf.resources import config_dir

register_configs()
log = logging.getLogger("torchgf")


def _full_errors() -> bool:
    return os.environ.get("HYDRA_FULL_ERROR") == "1"


def _check_writable(config: DictConfig, key: str) -> None:
    try:
        folder = Path(str(OmegaConf.select(config, key)))
    except Exception:  # an interpolation only Hydra's job context resolves: Hydra reports it itself
        return
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        if _full_errors():
            raise
        raise SystemExit(f"torchgf: error: cannot write the run folder {folder} ({key}): {exc.strerror or exc}") from None


class RunFolderCheck(Callback):
    """A Hydra callback: refuse, in one line, a run (or sweep) folder that cannot be written,
    before Hydra opens its log file there (which would end in Hydra's internal traceback)."""

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        _check_writable(config, "hydra.run.dir")

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        _check_writable(config, "hydra.sweep.dir")


class SweepJobRefused(CompactHydraException):
    """A sweep job's :class:`RunRefused`, re-raised so that Hydra's sweeper reports it as one
    line (Hydra prints a CompactHydraException's message, not its traceback)."""


@hydra.main(version_base="1.3", config_path=str(config_dir()), config_name="config")
def _app(cfg: DictConfig) -> None:
    from torchgf.experiments.runner import in_sweep

    try:
        run_experiment(cfg)
    except RunRefused as exc:
        if _full_errors():
            raise
        if in_sweep():  # the sweeper re-raises the first failed job's error after every job ran
            raise SweepJobRefused(f"torchgf: error: {exc}") from None
        log.error("%s", exc)
        raise SystemExit(f"torchgf: error: {exc}") from None


def main() -> None:
    _app()


if __name__ == "__main__":
    sys.exit(main())
