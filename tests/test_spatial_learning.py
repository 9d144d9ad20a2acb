"""SpatialLearningModel without the simulator: made-up images and IR readings, state_dict round
trips of the grown model, gain control, the fused step against the modules one by one."""

import pytest
import torch

from torchgf.models import SpatialLearningModel
from torchgf.vision.gabor import GaborFilterBank


def _synthetic_model(n_places=5, views=3, **kwargs):
    """The model fed with made-up images and IR readings: no simulator."""
    torch.manual_seed(0)
    model = SpatialLearningModel(48, 64, **kwargs)
    for k in range(n_places):
        images = torch.rand(views, 48, 64) * 0.6
        ir = torch.zeros(views, 8)
        ir[:, k % 8] = 200.0 * (k % 2)
        feats, prox, _ = model.sense(images, ir)
        model.create_place(feats, prox, torch.tensor([0.1 * k, -0.05 * k]))
    for _ in range(3):
        feats, prox, bright = model.sense(torch.rand(1, 48, 64), torch.full((1, 8), 150.0))
        model.explore_step(feats, prox, float(bright), torch.tensor([0.1, 0.0]))
    return model


def test_model_without_the_simulator_and_state_dict_round_trip():
    model = _synthetic_model()
    assert model.place_cells.n_cells == 15 and model.path_integration.n_cells == 5
    model.calibrate_reward(torch.tensor([[0.0, 0.0], [0.2, -0.1]]))
    gen = torch.Generator().manual_seed(0)
    feats, prox, bright = model.sense(torch.rand(2, 48, 64), torch.full((2, 8), 100.0))
    gates, emitted, reward = model.learn_(feats, prox, bright, gen)
    assert gates.shape == emitted.shape == (2, 2) and reward.shape == (2,)

    fresh = SpatialLearningModel(48, 64)
    fresh.load_state_dict(model.state_dict())
    a, b = model.step(feats, prox, bright), fresh.step(feats, prox, bright)
    for x, y in zip(a, b):
        torch.testing.assert_close(x, y)
    torch.testing.assert_close(fresh.decode(fresh.place_code(b, b.gates)), model.decode(model.place_code(a, a.gates)))

    # .to() moves every buffer (the cached read-outs follow); float64 gives the same numbers
    double = SpatialLearningModel(48, 64).double()
    double.load_state_dict(model.state_dict())
    c = double.step(feats.double(), prox.double(), bright.double())
    assert c.gates.dtype == torch.float64
    torch.testing.assert_close(c.visual_term.float(), a.visual_term, atol=1e-5, rtol=1e-4)
    fresh.reset_state()
    assert fresh.place_cells.n_cells == 0 and fresh.view_cells.n_cells == 0


def test_the_view_features_scale_with_the_illumination():
    """The Gabor bank sees the camera's image as it is (a fixed-gain camera): its magnitudes scale
    with the brightness, and rV is the image's mean brightness."""
    model = _synthetic_model()
    torch.manual_seed(1)
    image = torch.rand(1, 48, 64, dtype=torch.float64) * 0.6 + 0.2
    ir = torch.zeros(1, 8)
    model = model.double()
    lit, _, lit_brightness = model.sense(image, ir)
    dim, _, dim_brightness = model.sense(0.2 * image, ir)
    torch.testing.assert_close(dim, 0.2 * lit)
    assert dim_brightness.item() == pytest.approx(0.2 * float(image.mean()))
    assert lit_brightness.item() == pytest.approx(float(image.mean()))
    g = model.gabor
    bank = GaborFilterBank(g.wavelengths, g.n_orientations, g.stride, g.pool, dtype=torch.float64)
    torch.testing.assert_close(lit, bank.features(image))


def test_the_models_fused_step_equals_the_modules_one_by_one():
    model = _synthetic_model()
    feats, prox, bright = model.sense(torch.rand(2, 48, 64), torch.full((2, 8), 120.0))
    out = model.step(feats, prox, bright)
    vc, tc = model.view_cells(feats), model.tactile_cells(prox)
    sc = model.colliculus(vc, tc)
    from torchgf.nn.gating import gating_inputs

    torch.testing.assert_close(out.inputs, gating_inputs(*sc, bright, prox))
    visual, tactile = model.place_cells.terms(vc, tc)
    torch.testing.assert_close(out.visual_term, visual)
    torch.testing.assert_close(out.tactile_term, tactile)
    torch.testing.assert_close(model.place_code(out, out.gates), model.place_cells(vc, tc, out.gates))
    with pytest.raises(ValueError, match="images holds non-finite"):  # values are checked where they enter
        model.sense(torch.full((1, 48, 64), float("nan")), torch.zeros(1, 8))
    with pytest.raises(ValueError, match="readings holds non-finite"):
        model.sense(torch.rand(1, 48, 64), torch.full((1, 8), float("nan")))
    with pytest.raises(ValueError, match="batch size"):
        model.step(feats, prox[:1], bright)


# -- every module of the model: torch.compile, parameters_to_vector, functional_call, deepcopy --------

def _built_modules():
    """Each Strösslin module with a built population and an input for its forward."""
    from torchgf.nn import (AllotheticPlaceCells, GatingNetwork, IdiotheticPlaceCells, MultimodalCells,
                            PlaceCodeReward, SuperiorColliculus, TactileCells, UnimodalCells, ViewCells)

    torch.manual_seed(0)
    view, touch = ViewCells(6), TactileCells()
    view.create(torch.rand(3, 6))
    touch.create(torch.rand(2, 8))
    sc = SuperiorColliculus(novelty_threshold=0.99)
    for _ in range(3):
        sc.explore(torch.rand(3), torch.rand(2), 0.6, 0.4)
    uni, multi = UnimodalCells(2), MultimodalCells(fan_in=2)
    uni.create(torch.rand(3))
    multi.create(torch.rand(3), torch.rand(2))
    allo, idio = AllotheticPlaceCells(2, 2), IdiotheticPlaceCells()
    allo.create(torch.rand(3), torch.rand(2), torch.tensor([0.1, 0.0]))
    idio.create(torch.tensor([0.0, 0.1]))
    return {
        "ViewCells": (view, (torch.rand(2, 6),)),
        "TactileCells": (touch, (torch.rand(2, 8),)),
        "UnimodalCells": (uni, (torch.rand(2, 3),)),
        "MultimodalCells": (multi, (torch.rand(2, 3), torch.rand(2, 2))),
        "SuperiorColliculus": (sc, (torch.rand(2, 3), torch.rand(2, 2))),
        "AllotheticPlaceCells": (allo, (torch.rand(2, 3), torch.rand(2, 2), torch.rand(2, 2))),
        "IdiotheticPlaceCells": (idio, (torch.rand(2, 2),)),
        "GatingNetwork": (GatingNetwork(), (torch.rand(2, 5),)),
        "PlaceCodeReward": (PlaceCodeReward(), (torch.rand(2), torch.rand(2))),
        "GaborFilterBank": (GaborFilterBank(), (torch.rand(2, 24, 32),)),
    }


MODULES = list(_built_modules())


@pytest.mark.parametrize("name", MODULES)
def test_forward_compiles_to_one_graph(name):
    import torch._dynamo

    module, args = _built_modules()[name]
    torch._dynamo.reset()
    compiled = torch.compile(module, fullgraph=True, backend="eager")  # graph capture: no graph breaks
    for got, want in zip(torch.utils._pytree.tree_leaves(compiled(*args)), torch.utils._pytree.tree_leaves(module(*args))):
        torch.testing.assert_close(got, want)


@pytest.mark.parametrize("name", MODULES + ["SpatialLearningModel"])
def test_parameters_functional_call_and_deepcopy(name):
    import copy

    if name == "SpatialLearningModel":
        module = _synthetic_model()
        feats, prox, bright = module.sense(torch.rand(2, 48, 64), torch.full((2, 8), 120.0))
        call, args = module.step, (feats, prox, bright)
    else:
        module, args = _built_modules()[name]
        call = module
    # learned state lives in buffers (Hebbian rules, not autograd): no parameters, and
    # parameters_to_vector of an empty list is torch's own error; the buffers flatten
    assert list(module.parameters()) == []
    floating = [b for b in module.buffers() if b.is_floating_point()]
    if floating:  # PlaceCodeReward holds only floats
        assert torch.nn.utils.parameters_to_vector(floating).numel() == sum(b.numel() for b in floating)
    clone = copy.deepcopy(module)
    want = torch.utils._pytree.tree_leaves(call(*args))
    got = clone.step(*args) if name == "SpatialLearningModel" else clone(*args)
    for g, w in zip(torch.utils._pytree.tree_leaves(got), want):
        torch.testing.assert_close(g, w)
    # the same module with its buffers swapped for copies gives the same numbers
    state = {k: v.clone() for k, v in module.state_dict().items()}
    if name != "SpatialLearningModel":
        out = torch.func.functional_call(module, state, args)
        for g, w in zip(torch.utils._pytree.tree_leaves(out), want):
            torch.testing.assert_close(g, w)


def test_quality_signals():
    """``quality="path_integration"`` rates the code by its distance to the idiothetic code."""
    model = _synthetic_model()
    feats, prox, bright = model.sense(torch.rand(2, 48, 64), torch.full((2, 8), 100.0))
    out = model.step(feats, prox, bright)
    code = model.place_code(out, out.gates)
    position = torch.tensor([[0.1, 0.0], [0.3, -0.15]])
    model.quality = "path_integration"
    q = model.code_quality(code, position)
    from torchgf.functional.place_cells import population_vector

    centres = model.path_integration.active_centres
    pi = population_vector(model.path_integration(position), centres, threshold=model.code_threshold)
    torch.testing.assert_close(q, -(model.decode(code) - pi).norm(dim=-1) / model.path_integration.sigma)
    gen = torch.Generator().manual_seed(0)
    gates, emitted, reward = model.learn_(feats, prox, bright, gen, position=position)
    assert reward.shape == (2,) and bool((reward <= 0).all())
    with pytest.raises(ValueError, match="odometry position"):
        model.learn_(feats, prox, bright, gen)
    with pytest.raises(ValueError, match="quality must be one of"):
        SpatialLearningModel(48, 64, quality="accuracy")


def test_the_normalised_combination_is_the_gate_weighted_mean_of_the_two_estimates():
    """``combination="normalised"``: each term is its part above half its own peak as a unit mass,
    so the population vector of the gated sum is the convex combination, by the gates, of the
    two single-modality population vectors of the paper's read-out (worked out independently here
    from the raw terms of a ``"sum"`` model with the same cells)."""
    from torchgf.functional.place_cells import population_vector

    paper = _synthetic_model()
    model = _synthetic_model(combination="normalised")
    ir = torch.zeros(4, 8)
    ir[0, 1], ir[1, 3], ir[3, 1] = 200.0, 200.0, 100.0  # contacts as two of the places were made with
    feats, prox, bright = model.sense(torch.rand(4, 48, 64), ir)
    raw, out = paper.step(feats, prox, bright), model.step(feats, prox, bright)
    assert bool((raw.tactile_term.amax(-1) > 0).all())
    centres = paper.place_cells.active_centres
    x_v = population_vector(raw.visual_term, centres, threshold=0.5)
    x_t = population_vector(raw.tactile_term, centres, threshold=0.5)
    torch.testing.assert_close(out.visual_term.sum(-1), torch.ones(4))
    torch.testing.assert_close(out.tactile_term.sum(-1), torch.ones(4))
    torch.testing.assert_close(paper.decode(paper.place_code(raw, torch.tensor([1.0, 0.0]))), x_v)
    for g_v, g_t in ((1.0, 0.0), (0.3, 0.9), (2.0, 0.5)):
        want = (g_v * x_v + g_t * x_t) / (g_v + g_t)
        torch.testing.assert_close(model.decode(model.place_code(out, torch.tensor([g_v, g_t]))), want)
    with pytest.raises(ValueError, match="combination must be one of"):
        SpatialLearningModel(48, 64, combination="product")


def test_the_default_model_is_the_tuned_one():
    """Each default is written once: the model's forwarded defaults are the modules' own."""
    import inspect

    from torchgf.nn import GatingNetwork

    model = SpatialLearningModel(48, 64)
    net, sig = model.gating, inspect.signature(GatingNetwork).parameters
    assert (net.gain, net.initial_weight, net.lr, net.post) == (10.0, 0.01, 1.0, "fluctuation")
    for arg in ("gain", "initial_weight", "lr", "exploration_std", "max_gate", "post", "baseline_rate"):
        assert getattr(net, arg) == sig[arg].default


@pytest.mark.parametrize("name", MODULES)
def test_modules_give_the_cpu_numbers_on_the_device(name, device):
    """Moved by .to(), the built module gives the CPU numbers; its state_dict carries it back."""
    import copy

    module, args = _built_modules()[name]
    want = torch.utils._pytree.tree_leaves(module(*args))
    moved = copy.deepcopy(module).to(device)
    for t in moved.buffers():
        assert t.device.type == device.type
    got = torch.utils._pytree.tree_leaves(moved(*[a.to(device) for a in args]))
    for g, w in zip(got, want):
        assert g.device.type == device.type
        torch.testing.assert_close(g.cpu(), w, rtol=1e-4, atol=1e-5)
    back = _built_modules()[name][0]
    back.load_state_dict({k: v.cpu() for k, v in moved.state_dict().items()})
    for g, w in zip(torch.utils._pytree.tree_leaves(back(*args)), want):
        torch.testing.assert_close(g, w)


def test_the_model_on_the_device(device):
    model = _synthetic_model()
    images, ir = torch.rand(2, 48, 64), torch.full((2, 8), 120.0)
    want = model.step(*model.sense(images, ir))
    moved = model.to(device)  # the fused read-outs rebuild for the moved buffers
    got = moved.step(*moved.sense(images.to(device), ir.to(device)))
    for g, w in zip(got, want):
        assert g.device.type == device.type
        torch.testing.assert_close(g.cpu(), w.cpu(), rtol=1e-4, atol=1e-5)


def test_learning_from_one_batched_step_equals_learning_step_by_step():
    """While the gates learn nothing else does, so the experiment runs :meth:`step` once over a
    whole stream and learns from its rows: the same gates, rewards and weights as learning_step
    on each sample in turn (in float64: the update is a difference of two close rewards times the
    gate fluctuation, which lifts float32 rounding of the batched product to about 1e-4)."""
    import copy

    model = _synthetic_model().double()
    model.calibrate_reward(torch.tensor([[0.0, 0.0], [0.2, -0.1]], dtype=torch.float64))  # a float64 model calibrates
    batched = copy.deepcopy(model)
    torch.manual_seed(3)
    feats, prox, bright = model.sense(torch.rand(6, 48, 64, dtype=torch.float64), torch.rand(6, 8) * 300)
    gen_a, gen_b = torch.Generator().manual_seed(4), torch.Generator().manual_seed(4)
    steps = [model.learn_(feats[t:t + 1], prox[t:t + 1], bright[t:t + 1], gen_a) for t in range(6)]
    out = batched.step(feats, prox, bright)
    rows = [batched.learn_from_(type(out)(*(x[t:t + 1] for x in out)), gen_b) for t in range(6)]
    for (g, e, q), (g2, e2, q2) in zip(steps, rows):
        for x, y in ((g, g2), (e, e2), (q, q2)):
            torch.testing.assert_close(x, y, rtol=1e-9, atol=1e-12)
    torch.testing.assert_close(model.gating.weight, batched.gating.weight, rtol=1e-9, atol=1e-12)
    assert not torch.equal(model.gating.weight, torch.full_like(model.gating.weight, model.gating.initial_weight))


@pytest.mark.parametrize("quality", ["place_code", "path_integration"])
@pytest.mark.parametrize("baseline", ["unperturbed", "running"])
def test_learn_sequence_is_learn_from_row_by_row_bit_for_bit(quality, baseline):
    """learn_sequence lays out the twice-rated rows once; the gates, rewards and weights are
    learn_from's on each row in turn, bit for bit (float32)."""
    import copy

    model = _synthetic_model(quality=quality, gate_baseline=baseline)
    model.calibrate_reward(torch.tensor([[0.0, 0.0], [0.2, -0.1]]))
    other = copy.deepcopy(model)
    torch.manual_seed(5)
    out = model.step(*model.sense(torch.rand(7, 48, 64), torch.rand(7, 8) * 300))
    position = torch.rand(7, 2) * 0.4 - 0.2
    gen_a, gen_b = torch.Generator().manual_seed(6), torch.Generator().manual_seed(6)
    rows = [model.learn_from_(type(out)(*(x[t:t + 1] for x in out)), gen_a, position[t:t + 1]) for t in range(7)]
    seq = other.learn_sequence_(out, gen_b, position)
    for want, got in zip((torch.cat(x) for x in zip(*rows)), seq):
        assert torch.equal(want, got)
    assert torch.equal(model.gating.weight, other.gating.weight)
    assert [x.shape[0] for x in other.learn_sequence_(type(out)(*(x[:0] for x in out)), gen_b, position[:0])] == [0, 0, 0]


def test_exploration_refuses_non_finite_input_at_the_model_and_changes_nothing():
    """The one value check of an exploration step is at the model's entry (the populations below
    do not check again): a NaN feature or position is refused there and no weight moves."""
    model = _synthetic_model()
    feats, prox, bright = model.sense(torch.rand(1, 48, 64), torch.full((1, 8), 150.0))
    before = {k: v.clone() for k, v in model.state_dict().items()}
    for name, args in (("features", (torch.full_like(feats, float("nan")), prox, torch.tensor([0.1, 0.0]))),
                       ("position", (feats, prox, torch.tensor([float("nan"), 0.0])))):
        with pytest.raises(ValueError, match=name):
            model.explore_step(args[0], args[1], float(bright), args[2])
    assert all(torch.equal(v, model.state_dict()[k]) for k, v in before.items())
    model.explore_step(feats, prox, float(bright), torch.tensor([0.1, 0.0]))
    assert not torch.equal(before["place_cells.visual.weight"], model.place_cells.visual.weight)


def _exploration_stream(model, steps=40, new_at=(0, 9, 23), views=3):
    """A made-up exploration stream: features, proximity and brightness from random images and IR
    readings (strong touch at some steps, so the superior colliculus creates cells), a wandering
    odometry, new locations at ``new_at`` with ``views`` snapshots each."""
    torch.manual_seed(7)
    ir = torch.zeros(steps, 8)
    ir[::3, 2] = 400.0
    feats, prox, bright = model.sense(torch.rand(steps, 48, 64) * 0.8, ir)
    position = torch.cumsum(torch.rand(steps, 2) * 0.02 - 0.01, 0)
    new = torch.zeros(steps, dtype=torch.bool)
    new[list(new_at)] = True
    snap_feats, snap_prox, _ = model.sense(torch.rand(len(new_at) * views, 48, 64) * 0.8,
                                           torch.rand(len(new_at) * views, 8) * 300)
    return feats, prox, bright, position, new, snap_feats, snap_prox


@pytest.mark.parametrize("rows", [64, 4])
def test_explore_sequence_is_the_explore_step_loop_bit_for_bit(monkeypatch, rows):
    """explore_sequence rates the sensory cells of the steps between new locations at once (and in
    stretches of at most EXPLORE_ROWS); every cell and weight is the per-step loop's, bit for bit."""
    import torchgf.models.spatial_exploration as exploration

    monkeypatch.setattr(exploration, "EXPLORE_ROWS", rows)
    loop, seq = SpatialLearningModel(48, 64), SpatialLearningModel(48, 64)
    feats, prox, bright, position, new, snap_feats, snap_prox = _exploration_stream(loop)
    snap = 0
    for t in range(feats.shape[0]):
        if new[t]:
            loop.create_place(snap_feats[snap:snap + 3], snap_prox[snap:snap + 3], position[t])
            snap += 3
        loop.explore_step(feats[t:t + 1], prox[t:t + 1], float(bright[t]), position[t])
    explored = []
    seq.explore_sequence(feats, prox, bright, position, new, snap_feats, snap_prox, on_steps=explored.append)
    assert sum(explored) == feats.shape[0] and (rows == 64 or max(explored) <= rows)
    assert loop.colliculus.multimodal.n_cells > 1 and loop.place_cells.n_cells == 9
    state = seq.state_dict()
    for name, value in loop.state_dict().items():
        assert torch.equal(value, state[name]), name


def test_explore_sequence_refuses_a_bad_stream_before_any_weight_moves():
    model = SpatialLearningModel(48, 64)
    stream = _exploration_stream(model)
    before = {k: v.clone() for k, v in model.state_dict().items()}
    nan_position = stream[3].clone()
    nan_position[30, 0] = float("nan")  # late in the stream: refused before the first step
    with pytest.raises(ValueError, match="position holds non-finite"):
        model.explore_sequence(*stream[:3], nan_position, *stream[4:])
    with pytest.raises(ValueError, match="do not split evenly"):
        model.explore_sequence(*stream[:5], stream[5][:-1], stream[6][:-1])
    with pytest.raises(ValueError, match=r"proximity must have shape \(40, 8\)"):
        model.explore_sequence(stream[0], stream[1][:-1], *stream[2:])
    assert all(torch.equal(v, model.state_dict()[k]) for k, v in before.items())


def test_learn_sequence_refuses_non_finite_rows_before_any_weight_moves():
    """learn_sequence checks the whole sequence once, so its rows run unchecked: a NaN in the last
    row is refused before the first row's update."""
    model = _synthetic_model()
    model.calibrate_reward(torch.tensor([[0.0, 0.0], [0.2, -0.1]]))
    out = model.step(*model.sense(torch.rand(5, 48, 64), torch.rand(5, 8) * 300))
    weight = model.gating.weight.clone()
    visual = out.visual_term.clone()
    visual[-1, 0] = float("inf")
    with pytest.raises(ValueError, match="out.visual_term holds non-finite"):
        model.learn_sequence_(out._replace(visual_term=visual), torch.Generator().manual_seed(0))
    with pytest.raises(ValueError, match=r"out.tactile_term must have shape \(5, "):
        model.learn_sequence_(out._replace(tactile_term=out.tactile_term[:-1]), torch.Generator().manual_seed(0))
    assert torch.equal(model.gating.weight, weight) and int(model.gating.n_updates) == 0
