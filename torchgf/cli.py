"""The ``torchgf`` command (and ``python scripts/run.py``): one Hydra app over ``configs/``.

    torchgf                                   # the default experiment
    torchgf experiment=frame_transform seed=3
    torchgf -m experiment=exp1_body_schema seed=0,1,2   # a sweep, in parallel (joblib)
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from torchgf.experiments import register_configs, run_experiment
from torchgf.resources import config_dir

register_configs()


@hydra.main(version_base="1.3", config_path=str(config_dir()), config_name="config")
def _app(cfg: DictConfig) -> None:
    run_experiment(cfg)


def main() -> None:
    _app()


if __name__ == "__main__":
    main()
