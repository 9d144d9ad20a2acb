"""The experiments, each a Hydra config group entry ``experiment=<name>``.

Every experiment module defines

- ``Config``: a dataclass, the structured schema (an unknown key or a wrong type is a one-line
  error at composition). What the experiment constructs is a node generated from the
  constructor's signature (``hydra_zen.builds(..., populate_full_signature=True)``), so each
  default is written once, in the signature; experiment-only settings are plain fields;
- ``run(cfg, run_dir, *, seed, device[, checkpoint]) -> dict``: runs it, writes its figures into
  ``run_dir`` and returns the metrics, which the runner writes atomically to ``run_dir/metrics.json``;
  a ``run`` that takes ``checkpoint`` gets a :class:`~torchgf.experiments.checkpoint.Checkpoint`
  and can resume (``resume=true``), one that does not has ``resume=true`` refused;
- optionally ``summary(metrics) -> dict``: the key metrics the runner logs at the end, one line each.

The YAML files in ``configs/experiment/`` extend the schema and hold only overrides. The run
plumbing: :mod:`~torchgf.experiments.runner` (settings, seeding, metrics),
:mod:`~torchgf.experiments.run_folder` (one run per folder, its record ``run_info.json``),
:mod:`~torchgf.experiments.checkpoint`, :mod:`~torchgf.experiments.progress` (progress that
does not flood a log), :mod:`~torchgf.atomic_files` (atomic writes) and
:mod:`~torchgf.experiments.summarize` (``torchgf-summarize`` over a sweep).
"""

from __future__ import annotations

EXPERIMENTS: dict[str, str] = {
    "frame_transform": "torchgf.experiments.frame_transform",
    "exp1_body_schema": "torchgf.experiments.exp1_body_schema",
    "exp2_arm_moves": "torchgf.experiments.exp2_arm_moves",
    "exp3_target_moves": "torchgf.experiments.exp3_target_moves",
    "multi_joint": "torchgf.experiments.multi_joint",
    "tool_use": "torchgf.experiments.tool_use",
    "gating_light_dark": "torchgf.experiments.gating_light_dark",
}

from torchgf.experiments.runner import register_configs, run_experiment  # noqa: E402

__all__ = ["EXPERIMENTS", "register_configs", "run_experiment"]
