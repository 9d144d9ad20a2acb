"""Experiments 1-3 of Pugach et al. 2019 end to end in their debug size: each runs through the
Hydra config tree and its metrics point the way the paper says (measured against the
simulator's ground truth, not only that files exist)."""

import dataclasses
import json

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import OmegaConf

from torchgf.experiments import register_configs, run_experiment
from torchgf.resources import config_dir


def compose_debug(name, cache, *extra):
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=[f"experiment={name}", f"debug={name}",
                                                        f"experiment.cache_dir={cache}", *extra])


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("body_schema_cache")


def run_debug(name, tmp_path, *extra, cache=None):
    cfg = compose_debug(name, cache or tmp_path / "cache", *extra)
    metrics = run_experiment(cfg, run_dir=tmp_path)
    assert json.loads((tmp_path / "metrics.json").read_text())["experiment"] == name
    return metrics


@pytest.fixture(scope="module")
def exp1(tmp_path_factory):
    path = tmp_path_factory.mktemp("exp1")
    return run_debug("exp1_body_schema", path), path


def test_exp1_body_schema_is_learned_from_touch(exp1):
    metrics, path = exp1
    gated = min(metrics["iou_by_angle"].values())
    assert gated > 0.25
    ungated_final = max(curve[-1][1] for k, curve in metrics["iou_curves"].items() if k.startswith("ungated"))
    assert gated > ungated_final  # the same stream without the touch gate learns less
    assert metrics["samples_to_iou_0.7"]["sample_budget"] == 400
    for fig in ("fig6_body_schema", "fig7_denoised_body_schema", "fig8_receptive_fields", "learning_curves"):
        assert (path / f"{fig}.png").stat().st_size > 20_000


def test_exp1_proximity_falls_with_distance_and_orientation_points_to_the_skin(exp1):
    metrics, _ = exp1
    assert metrics["n_targets_inside_peripersonal_space"] >= 5
    assert metrics["proximity_distance_spearman"] < -0.5
    assert metrics["orientation_error_deg_median"] < 45.0


def test_exp2_arm_moves(tmp_path, cache):
    metrics = run_debug("exp2_arm_moves", tmp_path, cache=cache)
    targets = metrics["targets"]
    # C lies on the arm's path: the arm touches it (proximity 1, confirmed by the skin)
    assert any(targets["C"]["touched"]) and max(p or 0.0 for p in targets["C"]["proximity"]) == 1.0
    # A stays near the arm, B far from it
    assert max(p or 0.0 for p in targets["A"]["proximity"]) > max(p or 0.0 for p in targets["B"]["proximity"])
    # proximity and the true distance move against each other along the sweep
    assert targets["A"]["proximity_distance_spearman"] < 0
    assert (tmp_path / "fig11_proximity_orientation.png").exists()


def test_exp3_targets_approach_to_contact(tmp_path, cache):
    metrics = run_debug("exp3_target_moves", tmp_path, cache=cache)
    for name, path in metrics["paths"].items():
        assert metrics["contact_at_end"][name], name
        assert path["proximity"][-1] == 1.0
        assert path["proximity"][-1] > path["proximity"][0]
        assert path["true_distance_m"][0] > path["true_distance_m"][-1]
    assert (tmp_path / "fig14_field_snapshots.png").exists()
    # no orientation below the proximity floor (a far target has no direction)
    for path in metrics["paths"].values():
        for p, o in zip(path["proximity"], path["orientation_rad"]):
            if p is None or p < 0.01:
                assert o is None


def test_the_learned_body_schema_is_an_artifact_reused_across_experiments(exp1, tmp_path, cache):
    """Exp. 2 learned HE into the cache (its test runs first); Exp. 3 of the same learning config
    loaded it: one cached file, the same weights, the same IoU; Exp. 1 saved its own."""
    import torch

    from torchgf.experiments.body_schema_store import learning_key

    files = sorted(cache.glob("*.pt"))
    assert len(files) == 1
    saved = torch.load(files[0], weights_only=True)
    assert set(saved) >= {"state_dict", "n_taxels", "height", "width", "touch_events"} and saved["n_taxels"] == 96
    cfg2 = OmegaConf.to_object(compose_debug("exp2_arm_moves", cache).experiment)
    cfg3 = OmegaConf.to_object(compose_debug("exp3_target_moves", cache).experiment)
    assert files[0].stem == learning_key(cfg2, 0) == learning_key(cfg3, 0)
    assert learning_key(cfg2, 1) != learning_key(cfg2, 0)
    from torchgf.experiments.sparse_weights import decode_state_dict

    _, exp1_dir = exp1
    own = torch.load(exp1_dir / "body_schema.pt", weights_only=True)
    assert decode_state_dict(own["state_dict"])["arm_in_eye.weight"].abs().sum() > 0
    # written once: the run folder's file is a hard link to the cache's
    (cached,) = (exp1_dir / "cache").glob("*.pt")
    assert (exp1_dir / "body_schema.pt").stat().st_ino == cached.stat().st_ino


def test_the_cache_key_follows_what_he_learns_from_and_not_the_readout():
    """A changed vision setting (it places every touch's teaching field) or learning setting
    re-learns HE; a changed readout setting (mask, TE, TH, the denoising) reads the same HE."""

    from torchgf.experiments.body_schema_store import _READOUT_KEYS, learning_key
    from torchgf.experiments.exp3_target_moves import Config

    cfg = Config()
    base = learning_key(cfg, 0)

    def changed(node: str, **values):
        return learning_key(dataclasses.replace(cfg, **{node: dataclasses.replace(getattr(cfg, node), **values)}), 0)

    assert changed("vision", subpixel="none") != base and changed("vision", smoothing_sigma=1.5) != base
    assert changed("model", lr=0.05) != base and changed("model", teaching_sigma_px=3.0) != base
    assert changed("learning", n_events=10) != base and changed("world", skin_noise_std=0.01) != base
    assert changed("learning", teaching="contact_point") != base
    readout = dataclasses.replace(cfg.model.readout(), mask_sigma_px=8.0, winner_subpixel="none", orientation_floor=0.02)
    assert changed("model", readout=readout) == base
    assert set(_READOUT_KEYS) <= {f.name for f in dataclasses.fields(cfg.model)}  # no stale name


def test_a_saved_body_schema_of_another_world_is_refused(exp1, tmp_path):
    _, exp1_dir = exp1
    with pytest.raises(ValueError, match=r"body_schema=.* was learned for \(taxels, height, width\) = \(96, 120, 160\), this world has \(16, 120, 160\)"):
        run_debug("exp2_arm_moves", tmp_path, f"experiment.body_schema={exp1_dir / 'body_schema.pt'}", "experiment.world.taxel_columns=2")


def test_resume_is_refused_in_one_line(tmp_path):
    with pytest.raises(ValueError, match=r"resume=true: exp2_arm_moves cannot resume a run"):
        run_debug("exp2_arm_moves", tmp_path, "resume=true")


def test_every_constructor_default_is_the_config_default():
    """No default written twice: each world and model argument the experiment configs do not
    override equals the constructor signature's default."""
    import inspect

    from torchgf.models.body_schema import BodySchema
    from torchgf.sim.jaco.world import JacoSkinWorld

    for name in ("exp1_body_schema", "exp2_arm_moves", "exp3_target_moves"):
        exp = compose_debug(name, "x").experiment
        for node, cls in ((exp.world, JacoSkinWorld), (exp.model, BodySchema)):
            values = OmegaConf.to_container(node)
            assert len(values) > 10
            for arg, p in inspect.signature(cls).parameters.items():
                if arg in values:
                    default, value = (list(p.default) if isinstance(p.default, tuple) else p.default), values[arg]
                    if dataclasses.is_dataclass(default):  # a nested settings node (the readout's)
                        default, value = dataclasses.asdict(default), {k: v for k, v in value.items() if k != "_target_"}
                    assert value == default, (name, arg)


def test_figure_orientations_drawn_on_the_truth_branch():
    """Figs. 11/13: each drawn orientation is the 2 pi shift of TH's angle nearest the (unwrapped)
    truth, against a naive search over shifts; a TH angle of +pi beside a truth of -pi + 0.04
    (Fig. 11 C's last steps) is drawn at -pi."""
    import math

    import numpy as np

    from torchgf.plotting.body_schema import on_branch

    rng = np.random.default_rng(0)
    angles = rng.uniform(-math.pi, math.pi, 200)
    reference = rng.uniform(-4 * math.pi, 4 * math.pi, 200)
    drawn = on_branch(angles, reference)
    shifts = angles[:, None] + 2 * math.pi * np.arange(-5, 6)[None]
    naive = shifts[np.arange(200), np.abs(shifts - reference[:, None]).argmin(1)]
    np.testing.assert_allclose(drawn, naive, atol=1e-12)
    np.testing.assert_allclose(on_branch([math.pi, math.pi], [-math.pi + 0.04, -3.0]), [-math.pi, -math.pi], atol=1e-12)
    out = on_branch([float("nan"), 0.5], [1.0, float("nan")])
    assert math.isnan(out[0]) and out[1] == 0.5


@pytest.mark.slow
def test_a_run_that_loads_the_stored_schema_gives_the_metrics_of_the_run_that_learned_it(tmp_path):
    """The stored form drops the weights under 1e-6 of the largest; the learning run evaluates
    that stored form too, so both runs give the same metrics.json, byte for byte."""
    cache = tmp_path / "cache"
    run_debug("exp3_target_moves", tmp_path / "learn", cache=cache)
    (cached,) = cache.glob("*.pt")
    run_debug("exp3_target_moves", tmp_path / "load", cache=cache)
    assert (tmp_path / "load" / "body_schema.pt").stat().st_ino == cached.stat().st_ino  # loaded, not learned
    assert (tmp_path / "learn" / "metrics.json").read_bytes() == (tmp_path / "load" / "metrics.json").read_bytes()
