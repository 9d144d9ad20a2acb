"""The ``torchgf`` command (and ``python scripts/run.py``): one Hydra app over ``configs/``.

    torchgf                                   # the default experiment
    torchgf experiment=frame_transform seed=3
    torchgf -m experiment=exp1_body_schema seed=0,1,2   # a sweep, in parallel (joblib)

A run that the runner refuses (a bad run or experiment setting, an unknown key, a run folder in
use or holding another run, a resume that does not fit) ends with one line on stderr and exit
status 1, in a sweep too (after Hydra's line naming the job's overrides); so does a run folder
that is empty or cannot be written. :class:`RunFolderCheck` checks the whole config
(:func:`torchgf.experiments.runner.prepare`) before Hydra creates the run folder, so a refused
run leaves no folder behind. A run that fails after it began with a refusal of a bad value
(``ValueError``, ``TypeError``, ``OSError``, ``ImportError``, ``FloatingPointError``) ends with
one line too, and is recorded as failed in its ``run_info.json``.
``HYDRA_FULL_ERROR=1`` gives the traceback instead.
"""

from __future__ import annotations

import logging
import os
import sys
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


def _check_writable(config: DictConfig, key: str) -> str | None:
    """The folder at ``key`` if it is not empty and can be made and written (nothing is created)."""
    from torchgf.atomic_files import check_writable_folder

    try:
        raw = OmegaConf.select(config, key)
    except Exception:  # an interpolation only Hydra's job context resolves: Hydra reports it itself
        return None
    if raw is None or not str(raw).strip():
        _refuse(f"{key} is empty: give the run its own folder (an empty one would write into the current folder)")
    try:
        check_writable_folder(Path(str(raw)), f"cannot write the run folder ({key}):")
    except (ValueError, OSError) as exc:
        if _full_errors():
            raise
        _refuse(str(exc))
    return str(raw)


def _refuse(message: str) -> None:
    raise SystemExit(f"torchgf: error: {message}")


class RunFolderCheck(Callback):
    """A Hydra callback: refuse, in one line, a run (or sweep) folder that is empty or cannot be
    written, and (for a single run) any config the runner would refuse, before Hydra creates the
    folder and opens its log file there."""

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        from torchgf.experiments.runner import prepare

        run_dir = _check_writable(config, "hydra.run.dir")
        try:
            prepare(config, run_dir)
        except RunRefused as exc:
            if _full_errors():
                raise
            _refuse(str(exc))

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        _check_writable(config, "hydra.sweep.dir")


#: The errors of a run that began and failed on a bad value (torchgf's refusals): one line, not a traceback.
RUN_ERRORS = (ValueError, TypeError, OSError, ImportError, FloatingPointError)


class SweepJobRefused(CompactHydraException):
    """A sweep job's :class:`RunRefused`, re-raised so that Hydra's sweeper reports it as one
    line (Hydra prints a CompactHydraException's message, not its traceback)."""


@hydra.main(version_base="1.3", config_path=str(config_dir()), config_name="config")
def _app(cfg: DictConfig) -> None:
    from torchgf.experiments.runner import in_sweep

    try:
        run_experiment(cfg)
    except (RunRefused, *RUN_ERRORS) as exc:
        if _full_errors():
            raise
        lines = str(exc).strip().splitlines()
        message = lines[0] if lines else type(exc).__name__
        if not isinstance(exc, RunRefused):
            message = f"the run failed: {message}"
        if in_sweep():  # the sweeper re-raises the first failed job's error after every job ran
            raise SweepJobRefused(f"torchgf: error: {message}") from None
        log.error("%s", message)
        raise SystemExit(f"torchgf: error: {message}") from None


def main() -> None:
    _app()


if __name__ == "__main__":
    sys.exit(main())
