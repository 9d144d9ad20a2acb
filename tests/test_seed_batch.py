"""SeedBatch (torchgf.models.seed_batch): S seeds' exploration and gate learning as one loop, each
seed against its own single-seed run (the single-seed methods are the reference)."""

import json

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from torchgf.models import SpatialLearningModel
from torchgf.models.seed_batch import SeedBatch
from torchgf.nn.gating import GatingNetwork


def _exploration_stream(model, seed, steps=40, views=3):
    """A made-up exploration stream (random images, strong touch at every third step so that the
    superior colliculus creates cells, a wandering odometry); ``seed`` sets where new locations are."""
    g = torch.Generator().manual_seed(seed)
    ir = torch.zeros(steps, 8)
    ir[::3, 2] = 400.0
    feats, prox, bright = model.sense(torch.rand(steps, 48, 64, generator=g) * 0.8, ir)
    position = torch.cumsum(torch.rand(steps, 2, generator=g) * 0.02 - 0.01, 0)
    new_at = sorted({0, *torch.randint(1, steps, (2 + seed,), generator=g).tolist()})
    new = torch.zeros(steps, dtype=torch.bool)
    new[new_at] = True
    snap_feats, snap_prox, _ = model.sense(torch.rand(len(new_at) * views, 48, 64, generator=g) * 0.8,
                                           torch.rand(len(new_at) * views, 8, generator=g) * 300)
    return {"features": feats, "proximity": prox, "brightness": bright, "position": position, "new_location": new,
            "snapshot_features": snap_feats, "snapshot_proximity": snap_prox}


def _state_equal(a, b):
    """Every grown row of two models equal (the capacities may differ: the batch preallocates to the largest)."""
    sa, sb = a.state_dict(), b.state_dict()
    for name, value in sa.items():
        other = sb[name]
        if value.ndim and value.shape != other.shape:  # a growing buffer: compare the rows both hold
            rows = min(value.shape[0], other.shape[0])
            assert not value[rows:].any() and not other[rows:].any(), name
            value, other = value[:rows], other[:rows]
        assert torch.equal(value, other), name


def test_batched_exploration_leaves_each_seed_as_its_own_run_bit_for_bit():
    """Three seeds whose new locations and SC creations fall at different steps (so each grows its
    own number of cells, one of them past the preallocated capacity) explored as one batch: every
    cell and weight is the one the seed's single-seed explore_sequence gives."""
    singles = [SpatialLearningModel(48, 64, capacity=8) for _ in range(3)]
    streams = [_exploration_stream(m, s) for s, m in enumerate(singles)]
    for m, st in zip(singles, streams):
        m.explore_sequence(**st)
    batched = [SpatialLearningModel(48, 64, capacity=8) for _ in range(3)]
    SeedBatch(batched).explore_sequence(streams)
    counts = [m.place_cells.n_cells for m in singles]
    assert len(set(counts)) == 3 and max(counts) > 8, counts  # different sizes, one grown past capacity
    assert min(m.colliculus.multimodal.n_cells for m in singles) >= 1
    for single, batch in zip(singles, batched):
        _state_equal(single, batch)
        # the views into the shared storage are released: each bank owns its buffer again
        assert batch.place_cells.visual.weight._base is None


@pytest.mark.parametrize("quality,baseline,decay", [("place_code", "unperturbed", "modulated"),
                                                    ("path_integration", "unperturbed", "modulated"),
                                                    ("place_code", "running", "modulated"),
                                                    ("path_integration", "unperturbed", "none"),
                                                    ("place_code", "unperturbed", "bounded"),
                                                    ("path_integration", "unperturbed", "normalised")])
def test_batched_gate_learning_is_each_seeds_learn_sequence_bit_for_bit(quality, baseline, decay):
    """Seeds with different place-cell counts (their codes padded to the largest) and their own
    generators: the batched gates, rewards and weights are those of each seed's learn_sequence_
    (for each form of eq. 2's decay term)."""
    # "normalised": the paper's rule with the terms read on their own scale (combination)
    combination = "normalised" if decay == "normalised" else "sum"
    decay = "modulated" if decay == "normalised" else decay
    kw = dict(quality=quality, gate_baseline=baseline, gate_decay=decay, combination=combination,
              gate_min_weight=0.0 if decay != "modulated" else -5.0)
    singles, batched, outs, positions = [], [], [], []
    for s in range(3):
        pair = [SpatialLearningModel(48, 64, **kw) for _ in range(2)]
        st = _exploration_stream(pair[0], s)
        for m in pair:
            m.explore_sequence(**st)
            m.calibrate_reward(st["position"])
        out = pair[0].step(st["features"], st["proximity"], st["brightness"])
        singles.append(pair[0])
        batched.append(pair[1])
        outs.append(out)
        positions.append(st["position"])
    assert len({m.place_cells.n_cells for m in singles}) == 3
    single_gens = [torch.Generator().manual_seed(10 + s) for s in range(3)]
    expected = [m.learn_sequence_(o, g, position=p) for m, o, g, p in zip(singles, outs, single_gens, positions)]
    gens = [torch.Generator().manual_seed(10 + s) for s in range(3)]
    got = SeedBatch(batched).learn_sequence_(outs, gens, positions)
    for s in range(3):
        for want, have in zip(expected[s], got[s]):
            assert torch.equal(want, have), s
        _state_equal(singles[s], batched[s])
        # the generator advanced as the single-seed run's did
        assert torch.equal(torch.randn(3, generator=gens[s]), torch.randn(3, generator=single_gens[s])), s


def test_noise_is_drawn_as_the_gating_network_draws_it():
    """The pre-drawn noise of a seed is the numbers GatingNetwork.explore draws step by step."""
    net = GatingNetwork()
    gen = torch.Generator().manual_seed(3)
    gates = torch.ones(1, 2)
    steps = torch.cat([net.explore(gates, gen) for _ in range(30)])
    noise = SeedBatch._noise(torch.Generator().manual_seed(3), 30, 2, torch.float32, "cpu")
    assert torch.equal(steps, (gates + net.exploration_std * noise).clamp(0.0, net.max_gate))
    assert not torch.equal(noise, torch.randn(30, 2, generator=torch.Generator().manual_seed(3)))  # one draw differs


def test_seed_batch_refuses_models_that_cannot_share_a_loop():
    a, b = SpatialLearningModel(48, 64), SpatialLearningModel(48, 64, gate_lr=0.5)
    with pytest.raises(ValueError, match="gating"):
        SeedBatch([a, b])
    with pytest.raises(ValueError, match="distinct"):
        SeedBatch([a, a])
    with pytest.raises(ValueError, match="at least one"):
        SeedBatch([])
    with pytest.raises(TypeError, match="models\\[1\\]"):
        SeedBatch([a, object()])
    with pytest.raises(ValueError, match="egocentric tactile cells only"):
        SeedBatch([SpatialLearningModel(48, 64, tactile="allocentric"), SpatialLearningModel(48, 64, tactile="allocentric")])
    batch = SeedBatch([a, SpatialLearningModel(48, 64)])
    with pytest.raises(ValueError, match="one stream per seed"):
        batch.explore_sequence([_exploration_stream(a, 0)])
    s0, s1 = _exploration_stream(a, 0), _exploration_stream(a, 1, steps=30)
    with pytest.raises(ValueError, match="same number of steps"):
        batch.explore_sequence([s0, s1])
    bad = dict(s0, position=torch.full_like(s0["position"], float("nan")))
    with pytest.raises(ValueError, match="position"):
        batch.explore_sequence([s0, bad])


def _compose(*overrides):
    from torchgf.experiments import register_configs
    from torchgf.resources import config_dir

    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=["experiment=gating_light_dark", "threads=1", *overrides])


@pytest.mark.slow
def test_batched_debug_runs_write_each_seeds_single_seed_metrics_bytes(tmp_path):
    """+debug=gating_light_dark for seeds 0, 1, 2: each seed's independent single-seed run (live,
    recording its stream), then the three seeds' model phases as one batch (the streams replayed
    from their sensed caches): every seed's metrics.json has its single-seed run's bytes."""
    from omegaconf import OmegaConf

    from torchgf.experiments import run_experiment
    from torchgf.experiments.gating_light_dark import _BATCHED, run_batched

    seeds = [0, 1, 2]
    for seed in seeds:
        run_experiment(_compose("debug=gating_light_dark", f"seed={seed}",
                                f"experiment.record={tmp_path / f'seed{seed}.tgfrec'}"), run_dir=tmp_path / f"single{seed}")
    replays = [_compose("debug=gating_light_dark", f"seed={seed}", f"experiment.replay={tmp_path / f'seed{seed}.tgfrec'}")
               for seed in seeds]
    phases = run_batched([OmegaConf.to_object(c.experiment) for c in replays], seeds)
    assert len({len(p["learned"]["gates"]) for p in phases}) == 1 and len(_BATCHED) == 3
    for seed, cfg in zip(seeds, replays):
        metrics = run_experiment(cfg, run_dir=tmp_path / f"batched{seed}")
        assert metrics["seed"] == seed
        single = (tmp_path / f"single{seed}" / "metrics.json").read_bytes()
        assert (tmp_path / f"batched{seed}" / "metrics.json").read_bytes() == single, seed
    assert not _BATCHED  # every seed's run took its batched results
    cells = [json.loads((tmp_path / f"single{s}" / "metrics.json").read_text())["cells"]["place"] for s in seeds]
    assert len(set(cells)) > 1  # the seeds grew different populations


def test_run_batched_refuses_seeds_that_cannot_share_a_batch():
    """The configs of a batch may differ only in their recorded stream; the seeds must differ."""
    from dataclasses import replace

    from omegaconf import OmegaConf

    from torchgf.experiments.gating_light_dark import run_batched

    cfg = OmegaConf.to_object(_compose("debug=gating_light_dark").experiment)
    with pytest.raises(ValueError, match="may differ only in record, replay"):
        run_batched([cfg, replace(cfg, learn_steps=cfg.learn_steps + 1)], [0, 1])
    with pytest.raises(ValueError, match="must differ"):
        run_batched([cfg, cfg], [3, 3])
    with pytest.raises(ValueError, match="one config per seed"):
        run_batched([cfg], [0, 1])


def test_batched_gate_learning_refuses_a_bad_stream():
    models = [SpatialLearningModel(48, 64) for _ in range(2)]
    outs = []
    for s, m in enumerate(models):
        st = _exploration_stream(m, s)
        m.explore_sequence(**st)
        outs.append(m.step(st["features"], st["proximity"], st["brightness"]))
    batch = SeedBatch(models)
    with pytest.raises(ValueError, match="one output, generator and position stream per seed"):
        batch.learn_sequence_(outs[:1], [None])
    short = outs[1]._replace(inputs=outs[1].inputs[:-1])
    with pytest.raises(ValueError, match="outs\\[1\\].inputs"):
        batch.learn_sequence_([outs[0], short], [None, None])
    before = [m.gating.weight.clone() for m in models]
    nan = outs[1]._replace(visual_term=torch.full_like(outs[1].visual_term, float("nan")))
    with pytest.raises(ValueError, match="outs\\[1\\].visual_term"):
        batch.learn_sequence_([outs[0], nan], [None, None])
    assert all(torch.equal(b, m.gating.weight) for b, m in zip(before, models))
