"""The gating experiment's config, composed as a run would compose it: shared by the benchmarks."""

from __future__ import annotations


def compose_gating(overrides):
    """``experiment=gating_light_dark`` with one thread, no progress bars and ``overrides``."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from torchgf.experiments import register_configs
    from torchgf.resources import config_dir

    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=["experiment=gating_light_dark", "threads=1",
                                                        "experiment.progress=false", *overrides])
