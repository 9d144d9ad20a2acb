"""The experiments, each a Hydra config group entry ``experiment=<name>``.

Every experiment module defines

- ``Config``: a dataclass holding all its parameters with their one default each (the
  structured schema: an unknown key or a wrong type is a one-line error at composition);
- ``run(cfg, run_dir, *, seed, device) -> dict``: runs it, writes its figures into ``run_dir``
  and returns the metrics, which the runner writes atomically to ``run_dir/metrics.json``.

The YAML files in ``configs/experiment/`` extend the schema and hold only overrides.
"""

from __future__ import annotations

EXPERIMENTS: dict[str, str] = {
    "frame_transform": "torchgf.experiments.frame_transform",
    "exp1_body_schema": "torchgf.experiments.exp1_body_schema",
    "exp2_arm_moves": "torchgf.experiments.exp2_arm_moves",
    "exp3_target_moves": "torchgf.experiments.exp3_target_moves",
    "gating_light_dark": "torchgf.experiments.gating_light_dark",
}

from torchgf.experiments.runner import register_configs, run_experiment  # noqa: E402

__all__ = ["EXPERIMENTS", "register_configs", "run_experiment"]
