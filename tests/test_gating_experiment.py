"""The gating experiment: the debug run through the Hydra config tree (metrics, figures and the
paper's gate ordering in a simplified scene), reproducibility of the exploration, config errors
(the model itself: tests/test_spatial_learning.py)."""

import json
import math
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import OmegaConf

from torchgf.experiments import EXPERIMENTS, register_configs, run_experiment
from torchgf.experiments.gating_light_dark import Config, explore, make_model, make_world, run
from torchgf.experiments.sensed_stream import collect
from torchgf.resources import config_dir


def _compose(*overrides):
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=["experiment=gating_light_dark", *overrides])


@pytest.fixture(scope="module")
def debug_run(tmp_path_factory):
    """The debug run, live, recording its sensor stream."""
    path = tmp_path_factory.mktemp("gating_light_dark")
    metrics = run_experiment(_compose("debug=gating_light_dark", f"experiment.record={path / 'stream.tgfrec'}"),
                             run_dir=path)
    return metrics, path


def test_replay_gives_the_live_runs_metrics_bytes(debug_run, tmp_path, monkeypatch):
    """The recording replayed through the model (no simulator, the sensor models and the Gabor bank
    run anew) writes the same metrics.json bytes; so does a replay from the sensed stream that the
    recording run cached beside the recording (the model only: it builds no world)."""
    import torchgf.experiments.gating_light_dark as experiment

    _, live = debug_run
    stream = live / "stream.tgfrec"
    assert len(list(Path(f"{stream}.sensed").glob("*.pt"))) == 1
    for run, cache in (("sensed anew", "false"), ("cached", "true")):
        if cache == "true":
            monkeypatch.setattr(experiment, "make_world", lambda *a, **k: pytest.fail("a cached replay built a world"))
        run_experiment(_compose("debug=gating_light_dark", f"experiment.replay={stream}",
                                f"experiment.sensed_cache={cache}"), run_dir=tmp_path / run)
        assert (tmp_path / run / "metrics.json").read_bytes() == (live / "metrics.json").read_bytes(), run
    assert len(list(Path(f"{stream}.sensed").glob("*.pt"))) == 1


def test_a_truncated_recording_is_refused_even_with_its_sensed_stream_cached(debug_run, tmp_path):
    import shutil

    from torchgf.sim.recording import RecordingError

    _, live = debug_run
    copy = tmp_path / "stream.tgfrec"
    copy.write_bytes((live / "stream.tgfrec").read_bytes()[:-1])  # the header (and the cache key) intact
    shutil.copytree(live / "stream.tgfrec.sensed", tmp_path / "stream.tgfrec.sensed")
    with pytest.raises(ValueError, match="truncated"):  # a RecordingError, or before the run starts a RunRefused
        run_experiment(_compose("debug=gating_light_dark", f"experiment.replay={copy}"), run_dir=tmp_path / "run")
    assert not (tmp_path / "run").exists() and issubclass(RecordingError, ValueError)


def test_the_sensed_stream_cache_key_and_a_damaged_cache(debug_run, tmp_path):
    """The cache key follows what the sensed stream depends on (the seed, a sensor setting, the
    Gabor bank) and not the gate settings; a damaged cache file reads as no cache."""
    from torchgf.experiments import sensed_stream
    from torchgf.experiments.gating_light_dark import _settings

    _, live = debug_run
    stream = live / "stream.tgfrec"

    def key(seed=0, **changes):
        overrides = (f"experiment.{k}={v}" for k, v in changes.items())
        cfg = OmegaConf.to_object(_compose("debug=gating_light_dark", *overrides).experiment)
        return sensed_stream.cache_path(stream, seed=seed, settings=_settings(cfg), model=make_model(cfg))

    base = key()
    assert key(**{"model.gate_lr": 0.5, "model.quality": "path_integration"}) == base
    for other in (key(seed=1), key(**{"world.camera_sensor.read_noise_electrons": 10.0}),
                  key(**{"world.dark_illumination": 0.5}), key(**{"model.gabor_stride": 3})):
        assert other != base
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a cache")
    assert sensed_stream.load_cache(bad) is None and sensed_stream.load_cache(tmp_path / "missing.pt") is None


def test_replay_of_another_seed_is_refused(debug_run, tmp_path):
    from torchgf.sim.recording import RecordingError

    _, live = debug_run
    with pytest.raises(RecordingError, match="seed=0 \\(here 1\\)"):
        run_experiment(_compose("debug=gating_light_dark", "seed=1", f"experiment.replay={live / 'stream.tgfrec'}"),
                       run_dir=tmp_path)


def _finite(obj):
    if isinstance(obj, dict):
        return all(_finite(v) for v in obj.values())
    if isinstance(obj, list):
        return all(_finite(v) for v in obj)
    return obj is None or isinstance(obj, (bool, str)) or math.isfinite(obj)


def test_debug_run_writes_metrics_and_figures(debug_run):
    metrics, path = debug_run
    written = json.loads((path / "metrics.json").read_text())
    assert written["experiment"] == "gating_light_dark"
    for cond in ("light", "dark"):
        for place in ("open", "border"):
            assert set(written["gates"][cond][place]) == {"vision", "touch"}
        assert set(written["localisation_error_m"][cond]) >= {"learned", "vision_only", "touch_only", "equal"}
    assert _finite(written)
    # the regions split the same steps: the overall error is their border-fraction-weighted mean
    for cond in ("light", "dark"):
        f = written["border_fraction"][cond]
        by_region = written["localisation_error_by_region_m"][cond]
        for name, overall in written["localisation_error_m"][cond].items():
            parts = [(1 - f, by_region["open"][name]), (f, by_region["border"][name])]
            assert overall == pytest.approx(sum(w * v for w, v in parts if w > 0), rel=1e-5)
        for place in ("open", "border"):
            assert set(written["reward_by_region"][cond][place]) == {"learned", "vision_only", "touch_only", "equal"}
    for cond in ("light", "dark"):  # the sensor's pixel SNR: 5x fewer photons give about sqrt(5) less
        assert written["pixel_snr"][cond] > 1
    assert written["pixel_snr"]["light"] > 1.8 * written["pixel_snr"]["dark"]
    for fig in ("fig3_gates", "gate_learning", "localisation"):
        assert (path / f"{fig}.png").stat().st_size > 15_000
    # the scene was explored: one place per location and snapshot, cells in the superior colliculus
    cells = metrics["cells"]
    assert cells["place"] == cells["view"] == cells["tactile"] == 12 * cells["locations"] > 0
    assert cells["multimodal"] > 0


def test_debug_run_with_allocentric_touch(debug_run, tmp_path):
    """``experiment.model.tactile=allocentric`` on the debug run's recording (its sensed cache: the
    same stream): the tactile cells read the 80 boundary-vector cells, the stream-only decoders
    are unchanged, and in the dark the touch-only code localises at the border, below the centre
    guess and below the egocentric tactile cells' code (the four boards of the debug arena alias
    for egocentric touch, not once the heading turns the contact allocentric)."""
    metrics, live = debug_run
    cfg = _compose("debug=gating_light_dark", f"experiment.replay={live / 'stream.tgfrec'}",
                   "experiment.model.tactile=allocentric")
    assert make_model(OmegaConf.to_object(cfg.experiment)).tactile_cells.n_inputs == 80
    allocentric = run_experiment(cfg, run_dir=tmp_path / "allocentric")
    assert _finite(json.loads((tmp_path / "allocentric" / "metrics.json").read_text()))
    assert allocentric["cells"]["tactile"] == metrics["cells"]["tactile"]
    ego = metrics["localisation_error_by_region_m"]["dark"]["border"]
    allo = allocentric["localisation_error_by_region_m"]["dark"]["border"]
    for name in ("centre_guess", "idiothetic", "vision_only"):
        assert allo[name] == ego[name], name
    assert allo["touch_only"] < 0.75 * allo["centre_guess"]
    assert allo["touch_only"] < ego["touch_only"]


def test_share_sweep_evaluates_fixed_weightings_on_the_same_steps(debug_run, tmp_path):
    """``experiment.share_sweep``: the shares 1 and 0 are the vision-only and touch-only
    weightings and 0.5 the equal one (the same codes: the same mean squared errors, by region),
    and every other metric keeps its value (the default run has no such key)."""
    metrics, live = debug_run
    assert "localisation_mse_by_share_m2" not in metrics
    swept = run_experiment(_compose("debug=gating_light_dark", f"experiment.replay={live / 'stream.tgfrec'}",
                                    "experiment.share_sweep=[0,0.25,0.5,1]"), run_dir=tmp_path / "swept")
    by_share = swept.pop("localisation_mse_by_share_m2")
    for cond in ("light", "dark"):
        for place in ("open", "border"):
            mse = metrics["localisation_mse_by_region_m2"][cond][place]
            got = by_share[cond][place]
            assert sorted(got) == ["0", "0.25", "0.5", "1"]
            for share, name in (("1", "vision_only"), ("0", "touch_only"), ("0.5", "equal")):
                if mse[name] is None:
                    assert got[share] is None
                else:
                    assert got[share] == pytest.approx(mse[name], rel=1e-6), (cond, place, share)
    for key in ("gates", "localisation_error_m", "localisation_mse_by_region_m2", "targets"):
        assert swept[key] == metrics[key], key
    with pytest.raises(ValueError, match=r"share_sweep\[1\] must be a vision share in \[0, 1\]"):
        run(Config(share_sweep=[0.5, 1.5]), None, seed=0, device=torch.device("cpu"))


def test_debug_run_shows_the_camera_failing_in_the_dark(debug_run):
    """Fig. 3a in the textured debug arena: in good light vision localises and the learned gate
    favours it in the open field. (Whether the short debug run raises the reward of eq. (6) is not
    asserted: on this seed it moves by a few per cent either way with float-level changes of the
    model.) With 5x fewer photons
    the fixed-gain camera's Gabor magnitudes are 5x smaller than those stored in good light, so
    vision-only decoding falls to about the centre guess and the learned vision gate drops."""
    metrics, _ = debug_run
    g = metrics["gates"]
    err = metrics["localisation_error_by_region_m"]
    assert g["light"]["open"]["vision"] > 2 * g["light"]["open"]["touch"]
    assert err["light"]["open"]["vision_only"] < 0.75 * err["light"]["open"]["centre_guess"]
    assert err["dark"]["open"]["vision_only"] > 0.9 * err["dark"]["open"]["centre_guess"]
    assert g["dark"]["open"]["vision"] < 0.5 * g["light"]["open"]["vision"]


def test_registered_and_yaml_overrides_only():
    assert EXPERIMENTS["gating_light_dark"] == "torchgf.experiments.gating_light_dark"
    cfg = _compose()
    assert cfg.experiment.name == "gating_light_dark"
    assert cfg.experiment.learn_steps == Config().learn_steps  # the experiment YAML restates nothing
    debug = _compose("debug=gating_light_dark")
    assert debug.experiment.learn_steps < Config().learn_steps and list(debug.experiment.world.object_size) == [0.0, 0.0]
    # the world's defaults are its constructor's (generated from the signature)
    import inspect

    from torchgf.sim.khepera.world import KheperaWorld

    for name, parameter in inspect.signature(KheperaWorld).parameters.items():
        if name in cfg.experiment.world and name != "camera_sensor":
            default = parameter.default
            value = cfg.experiment.world[name]
            assert (list(value) if not isinstance(value, (str, int, float, bool)) else value) == \
                (list(default) if isinstance(default, tuple) else default), name
    with pytest.raises(Exception, match="no_such_setting"):
        _compose("experiment.world.no_such_setting=1")


def test_config_errors_are_one_line():
    with pytest.raises(Exception, match="learn_steps"):
        _compose("experiment.learn_steps=abc")
    with pytest.raises(Exception, match="no_such_key"):
        _compose("experiment.no_such_key=1")
    with pytest.raises(ValueError, match="views_per_place must be an integer >= 1"):
        run(Config(views_per_place=0), None, seed=0, device=torch.device("cpu"))


def test_exploration_is_reproducible_and_builds_one_cell_set_per_location():
    from torchgf.sim.khepera.world import RandomExploration

    cfg = Config(explore_steps=80, learn_steps=1, eval_steps=1, views_per_place=4, progress=False)
    states = []
    for _ in range(2):
        with torch.no_grad(), make_world(cfg, seed=5) as world:
            model = make_model(cfg)
            policy = RandomExploration(world.robot, seed=world.exploration_seed)
            explore(cfg, model, collect(cfg, world, model, policy, seed=5)["explore"])
            states.append(model.state_dict())
    assert states[0].keys() == states[1].keys()
    for k in states[0]:
        assert torch.equal(states[0][k], states[1][k]), k
    n = int(states[0]["path_integration.n_active"])
    assert n >= 2 and int(states[0]["view_cells.n_active"]) == 4 * n
    # locations are at least the creation distance apart (where the idiothetic rate halves)
    c = states[0]["path_integration.centres"][:n]
    d = torch.cdist(c, c) + torch.eye(n)
    cells = model.path_integration
    assert d.min() > cells.sigma * math.sqrt(2 * math.log(1 / cells.creation_threshold)) - 1e-6
