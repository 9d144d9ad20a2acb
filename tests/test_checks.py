"""Issue 21 item 4 and issue 25 items 3, 5 and 6: one checks module (value first, name second), no
``check=`` switch in torchgf, learning rules that never leave a non-finite weight (at float16,
float32 and float64), the renamed learning verbs' deprecation aliases, constructors that name a
wrong type and bound their sizes, and ``PopulationCode.decode`` of a code that stands for nothing."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import pytest
import torch

import torchgf
from torchgf._checks import (MAX_CAPACITY, MAX_CODE_UNITS, MAX_FAN_IN, MAX_IMAGE_SIDE, ArgumentTypeError, check_int,
                             check_number, check_same_device, check_size, check_step_finite)
from torchgf.models import BodySchema, MultiJointBodySchema, SpatialLearningModel
from torchgf.nn import (AllotheticPlaceCells, GainField, GatingNetwork, GaussianField2d, GoSignalSGD, HebbianSynapses,
                        IdiotheticPlaceCells, MeanFieldFilter, MultimodalCells, PlaceCodeReward, PopulationCode,
                        SuperiorColliculus, TactileCells, UnimodalCells, ViewCells)
from torchgf.vision.gabor import GaborFilterBank

DTYPES = [torch.float16, torch.float32, torch.float64]


# -- one checks module, no check= keyword ----------------------------------------------------------

def test_no_check_keyword_is_left_in_torchgf():
    root = Path(torchgf.__file__).parent
    pattern = re.compile(r"\bcheck\s*[:=]")
    hits = [f"{path.relative_to(root)}:{i}: {line.strip()}" for path in sorted(root.rglob("*.py"))
            for i, line in enumerate(path.read_text().splitlines(), 1)
            if pattern.search(line) and not re.search(r"def check|check_", line)]
    assert hits == []


def test_the_checks_take_the_value_first_and_name_it():
    assert check_number(2, "lr", low=0.0) == 2.0 and isinstance(check_number(2, "lr"), float)
    assert check_int(3, "n") == 3
    with pytest.raises(ValueError, match=r"lr must lie in \(0, inf\), got 0.0"):
        check_number(0.0, "lr", low=0.0, low_open=True)
    with pytest.raises(ValueError, match="lr must be a finite number, got nan"):
        check_number(float("nan"), "lr")
    for bad in (None, "0.1", 1 + 2j, True):
        with pytest.raises(TypeError, match=re.escape(f"lr must be a finite number, got {bad!r} (a {type(bad).__name__}")):
            check_number(bad, "lr")
    for bad in (None, "3", 1 + 2j, True, 2.5, 3.0):
        with pytest.raises(TypeError, match=re.escape(f"n must be an int, got {bad!r} (a {type(bad).__name__})")):
            check_int(bad, "n")
    # a wrong type is a TypeError, and a ValueError too (what these checks raised for it before)
    assert issubclass(ArgumentTypeError, TypeError) and issubclass(ArgumentTypeError, ValueError)
    with pytest.raises(ValueError, match=r"n must be an int in \[1, 8\] \(px, the limit keeps memory bounded\), got 9"):
        check_size(9, "n", 8, unit="px")
    with pytest.raises(ValueError, match=r"n must be an int >= 2, got 1"):
        check_int(1, "n", low=2)
    a = torch.zeros(1, device="meta")
    with pytest.raises(ValueError, match="x is on meta but y is on cpu"):
        check_same_device(a, "x", torch.zeros(1), "y")


def test_the_world_checks_take_the_value_first():
    from torchgf._checks import check_bool, check_pair

    assert check_int(8, "rays", low=1, high=16, why="(one batch)") == 8
    with pytest.raises(ValueError, match=r"rays must be an int in \[1, 16\] \(one batch\), got 17"):
        check_int(17, "rays", low=1, high=16, why="(one batch)")
    assert check_bool(True, "gui") is True
    with pytest.raises(TypeError, match="gui must be True or False, got 1"):
        check_bool(1, "gui")
    assert check_pair([0.1, 0.2], "look_at") == (0.1, 0.2)
    with pytest.raises(ValueError, match="look_at must be a pair"):
        check_pair((1, 2, 3), "look_at")


# -- learning rules never leave a non-finite weight (issue 25 item 3) ------------------------------

def _huge(dtype: torch.dtype) -> float:
    """A finite learning rate whose step overflows ``dtype`` (1.7e38 in float32, 3.3e4 in float16)."""
    return float(torch.finfo(dtype).max) / 2


def _lr(lr: float) -> str:
    """The learning rate as the refusal names it, as a regular expression."""
    return re.escape(f"lr={lr:g}")


def _state(module: torch.nn.Module) -> dict:
    return {k: v.clone() for k, v in module.state_dict().items() if isinstance(v, torch.Tensor)}


def _assert_unchanged(module: torch.nn.Module, before: dict) -> None:
    after = module.state_dict()
    for k, v in before.items():
        assert torch.equal(after[k], v), k
    for k, v in after.items():
        if isinstance(v, torch.Tensor) and v.is_floating_point():
            assert bool(torch.isfinite(v).all()), f"{k} holds a non-finite value"


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("mode", ["sparse", "full", "factored"])
def test_go_signal_sgd_refuses_an_overflowing_step(mode, dtype):
    """GoSignalSGD(lr=3e38) left 11 weights inf and reported a finite loss; then the next step said
    'the weights were left unchanged'. Now the step is refused, naming the rule and lr."""
    torch.manual_seed(0)
    layer = GainField(4, 2, 3, mode=mode, rank=2 if mode == "factored" else None, dtype=dtype)
    x, y = torch.full((2, 4), 2.0, dtype=dtype), torch.full((2, 2), 2.0, dtype=dtype)
    target = torch.full((2, 3), -10.0, dtype=dtype)
    lr = _huge(dtype)
    before = _state(layer)
    with pytest.raises(FloatingPointError, match=rf"GoSignalSGD .* {_lr(lr)} would leave \d+ of \d+ weights non-finite"):
        GoSignalSGD(lr=lr).step(layer, x, y, target, torch.ones(2, dtype=dtype))
    _assert_unchanged(layer, before)
    GoSignalSGD(lr=1e-3).step(layer, x, y, target, torch.ones(2, dtype=dtype))  # a sane step still learns
    assert not torch.equal(layer.state_dict()["bias"], before["bias"])


@pytest.mark.parametrize("dtype", DTYPES)
def test_body_schemas_refuse_an_overflowing_step(dtype):
    h, w, t = 6, 8, 3
    model = BodySchema(t, h, w, n_motor_units=10, lr=_huge(dtype), dtype=dtype)
    touch = torch.ones(2, t, dtype=dtype)
    target = torch.full((2, h, w), 8.0, dtype=dtype)  # the error (half its square, summed) stays finite in float16
    before = _state(model)
    with pytest.raises(FloatingPointError, match="GoSignalSGD"):
        model.learn_(torch.tensor([20.0, 60.0], dtype=dtype), touch, target)
    _assert_unchanged(model, before)

    parts = {"upper_arm": (2, (0,)), "hand": (2, (0, 1))}
    lr = float(torch.finfo(dtype).max)  # the product code is unit length: its steps are small
    mj = MultiJointBodySchema(parts, h, w, joint_ranges_deg=((0.0, 100.0), (-50.0, 50.0)), units_by_depth=(7, 6),
                              lr=lr, dtype=dtype)
    before = _state(mj)
    with pytest.raises(FloatingPointError, match=rf"MultiJointBodySchema.learn_ .* {_lr(lr)}"):
        mj.learn_(torch.tensor([[20.0, 0.0], [70.0, 10.0]], dtype=dtype), torch.ones(2, 4, dtype=dtype),
                  torch.full((2, h, w), 8.0, dtype=dtype))
    _assert_unchanged(mj, before)


@pytest.mark.parametrize("dtype", DTYPES)
def test_hebbian_rules_refuse_an_overflowing_step(dtype):
    torch.manual_seed(1)
    lr = _huge(dtype)
    bank = HebbianSynapses(3, dtype=dtype)
    bank.connect(torch.rand(5, dtype=dtype))
    pre, post = torch.full((2, 5), 4.0, dtype=dtype), torch.full((2, 1), 4.0, dtype=dtype)
    for learn in (lambda: bank.learn_(pre, post, lr), lambda: bank.learn_sequence_(pre, post, lr)):
        before = _state(bank)
        with pytest.raises(FloatingPointError, match=rf"HebbianSynapses.learn_\w* \(eq. 2\): the step at {_lr(lr)}"):
            learn()
        _assert_unchanged(bank, before)

    cells = AllotheticPlaceCells(visual_fan_in=2, tactile_fan_in=2, lr=lr, dtype=dtype)
    cells.create(torch.rand(3, dtype=dtype), torch.rand(4, dtype=dtype), torch.zeros(2, dtype=dtype))
    vc, tc, post = torch.full((2, 3), 4.0, dtype=dtype), torch.full((2, 4), 4.0, dtype=dtype), torch.full((2, 1), 4.0, dtype=dtype)
    for learn in (lambda: cells.learn_(vc, tc, post), lambda: cells.learn_sequence_(vc, tc, post)):
        before = _state(cells)
        with pytest.raises(FloatingPointError, match=rf"AllotheticPlaceCells.learn_\w* .* {_lr(lr)}"):
            learn()
        _assert_unchanged(cells, before)

    sc = SuperiorColliculus(lr=lr, dtype=dtype)
    sc.explore(torch.rand(5, dtype=dtype), torch.rand(4, dtype=dtype), 0.9, 0.9)  # creates cells (w = rates)
    before = _state(sc)
    with pytest.raises(FloatingPointError, match=rf"SuperiorColliculus.explore .* {_lr(lr)}"):
        sc.explore(torch.full((5,), 4.0, dtype=dtype), torch.full((4,), 4.0, dtype=dtype), 0.0, 0.0)
    _assert_unchanged(sc, before)
    # a refused step takes the cells it created with it: a novel input creates cells, then the
    # old cells' step (their rates far from their weights) overflows
    sc2 = SuperiorColliculus(lr=lr, dtype=dtype)
    sc2.explore(torch.tensor([0.0, 0.0, 0.0, 0.0, 100.0], dtype=dtype), torch.tensor([0.0, 0.0, 0.0, 100.0], dtype=dtype),
                0.9, 0.9)  # the first cells: weights = rates, so their first step moves nothing
    n_cells, before = sc2.multimodal.n_cells, _state(sc2)
    with pytest.raises(FloatingPointError, match="SuperiorColliculus.explore"):
        sc2.explore(torch.tensor([4.0, 0.0, 0.0, 0.0, 0.3], dtype=dtype), torch.tensor([4.0, 0.0, 0.0, 0.3], dtype=dtype),
                    0.9, 0.9)
    _assert_unchanged(sc2, before)
    assert sc2.multimodal.n_cells == sc2.unimodal_visual.n_cells == n_cells == 1

    for module, learn in ((UnimodalCells(dtype=dtype), None), (MultimodalCells(fan_in=2, dtype=dtype), None)):
        if isinstance(module, UnimodalCells):
            module.create(torch.rand(5, dtype=dtype))
            learn = lambda m=module: m.learn_(torch.full((1, 5), 4.0, dtype=dtype), lr)  # noqa: E731
            name = "UnimodalCells"
        else:
            module.create(torch.rand(3, dtype=dtype), torch.rand(3, dtype=dtype))
            learn = lambda m=module: m.learn_(torch.full((1, 3), 4.0, dtype=dtype), torch.full((1, 3), 4.0, dtype=dtype), lr)  # noqa: E731
            name = "MultimodalCells"
        before = _state(module)
        with pytest.raises(FloatingPointError, match=rf"{name}.learn_ .* {_lr(lr)}"):
            learn()
        _assert_unchanged(module, before)


@pytest.mark.parametrize("dtype", DTYPES)
def test_the_gating_sequence_is_refused_as_a_whole(dtype):
    """GatingNetwork: a step whose update is NaN (inf - inf: huge, finite inputs and rewards)
    is refused; in learn_sequence_ the whole sequence is (no weight, baseline or count moves)."""
    net = GatingNetwork(post="rate", dtype=dtype)
    big = float(torch.finfo(dtype).max)
    before = _state(net)
    with pytest.raises(FloatingPointError, match=r"GatingNetwork.learn_sequence_ .* lr=1 "):
        net.learn_sequence_(torch.full((3, 5), big, dtype=dtype),
                            lambda t, emitted, gates: (torch.full((1,), big, dtype=dtype), None))
    _assert_unchanged(net, before)
    with pytest.raises(FloatingPointError, match=r"GatingNetwork.learn_ .* lr=1 "):
        net.learn_(torch.full((2, 5), big, dtype=dtype), torch.ones(2, 2, dtype=dtype), torch.full((2,), big, dtype=dtype))
    _assert_unchanged(net, before)
    x = torch.rand(2, 5, dtype=dtype)
    net.learn_(x, net(x), torch.ones(2, dtype=dtype))  # a sane step learns
    assert int(net.n_updates) == 1


def test_a_non_finite_input_is_named_before_the_step_is_blamed():
    bank = HebbianSynapses(2)
    bank.connect(torch.rand(3))
    with pytest.raises(ValueError, match="post_rates holds non-finite values"):
        bank.learn_(torch.rand(1, 3), torch.full((1, 1), float("nan")), 0.1)


# -- the learning verbs: old names warn for one release ----------------------------------------------

def _twin(factory):
    torch.manual_seed(3)
    a = factory()
    b = factory()
    b.load_state_dict(a.state_dict())
    return a, b


def test_renamed_learning_verbs_warn_and_do_what_the_new_ones_do():
    h, w, t = 6, 8, 3
    a, b = _twin(lambda: BodySchema(t, h, w, n_motor_units=10))
    args = (torch.tensor([30.0]), torch.ones(1, t), b.teaching_field(torch.tensor([[3.0, 2.0]])))
    with pytest.warns(DeprecationWarning, match=r"BodySchema.learn is deprecated .* use BodySchema.learn_"):
        loss_old = a.learn(*args)
    assert torch.equal(loss_old, b.learn_(*args)) and torch.equal(a.arm_in_eye.weight, b.arm_in_eye.weight)

    parts = {"arm": (2, (0,))}
    a, b = _twin(lambda: MultiJointBodySchema(parts, h, w, joint_ranges_deg=((0.0, 100.0),), units_by_depth=(7,)))
    args = (torch.tensor([[30.0]]), torch.ones(1, 2), b.teaching_field(torch.tensor([[3.0, 2.0]])))
    with pytest.warns(DeprecationWarning, match="MultiJointBodySchema.learn is deprecated"):
        a.learn(*args)
    b.learn_(*args)
    assert all(torch.equal(v, b.state_dict()[k]) for k, v in a.state_dict().items() if isinstance(v, torch.Tensor))

    a, b = _twin(lambda: HebbianSynapses(2))
    for bank in (a, b):
        if bank.n_cells == 0:
            bank.connect(torch.rand(3))
    b.load_state_dict(a.state_dict())
    pre, post = torch.rand(3, 3), torch.rand(3, 1)
    with pytest.warns(DeprecationWarning, match="HebbianSynapses.learn_rows_ is deprecated"):
        a.learn_rows_(pre, post, 0.2)
    b.learn_sequence_(pre, post, 0.2)
    assert torch.equal(a.weight, b.weight)

    cells = AllotheticPlaceCells(visual_fan_in=2, tactile_fan_in=2)
    cells.create(torch.rand(3), torch.rand(4), torch.zeros(2))
    with pytest.warns(DeprecationWarning, match="AllotheticPlaceCells.learn_rows_ is deprecated"):
        cells.learn_rows_(torch.rand(2, 3), torch.rand(2, 4), torch.rand(2, 1))


def test_the_spatial_models_renamed_verbs_warn_and_match():
    def build():
        torch.manual_seed(0)
        model = SpatialLearningModel(48, 64)
        feats, prox, _ = model.sense(torch.rand(3, 48, 64) * 0.6, torch.zeros(3, 8))
        model.create_place(feats, prox, torch.tensor([0.0, 0.0]))
        model.calibrate_reward(torch.tensor([[0.0, 0.0], [0.1, 0.0]]))
        return model

    new, old = build(), build()
    feats, prox, bright = new.sense(torch.rand(2, 48, 64), torch.full((2, 8), 100.0))
    out = new.step(feats, prox, bright)
    for old_name, new_name, args in (("learning_step", "learn_", (feats, prox, bright)), ("learn_from", "learn_from_", (out,)),
                                     ("learn_sequence", "learn_sequence_", (out,))):
        with pytest.warns(DeprecationWarning, match=rf"SpatialLearningModel.{old_name} is deprecated .*\.{new_name}$"):
            got = getattr(old, old_name)(*args, torch.Generator().manual_seed(1))
        want = getattr(new, new_name)(*args, torch.Generator().manual_seed(1))
        assert all(torch.equal(g, w) for g, w in zip(got, want)), old_name
    assert all(torch.equal(v, new.state_dict()[k]) for k, v in old.state_dict().items() if isinstance(v, torch.Tensor))


def test_the_exploration_is_an_object_the_model_holds():
    from torchgf.models.spatial_exploration import Exploration

    model = SpatialLearningModel(48, 64)
    assert not isinstance(model, Exploration) and isinstance(model.exploration, Exploration)
    assert model.exploration.place_cells is model.place_cells and model.exploration.colliculus is model.colliculus
    assert not any(k.startswith("exploration.") for k in model.state_dict())  # the state lives once
    moved = model.double()
    assert moved.exploration.view_cells is moved.view_cells and moved.view_cells.stored.dtype == torch.float64


# -- constructors name a wrong type; sizes are bounded (issue 25 item 5) -----------------------------

CONSTRUCTORS = [  # (constructor, the arguments it needs, {argument: "int", "float" or "float?" (None allowed)})
    (PopulationCode, {}, {"n_units": "int", "low": "float", "high": "float", "sigma": "float?", "truncate": "float?"}),
    (GaussianField2d, {"height": 4, "width": 5, "sigma": 1.0}, {"height": "int", "width": "int", "sigma": "float"}),
    (MeanFieldFilter, {"kernel_size": 3}, {"kernel_size": "int", "threshold": "float?"}),
    (GainField, {"in1_features": 2, "in2_features": 3, "out_features": 4},
     {"in1_features": "int", "in2_features": "int", "out_features": "int"}),
    (GoSignalSGD, {}, {"lr": "float"}),
    (HebbianSynapses, {"fan_in": 2}, {"fan_in": "int", "capacity": "int", "min_rate": "float"}),
    (ViewCells, {"n_features": 4}, {"n_features": "int", "sigma": "float", "capacity": "int"}),
    (TactileCells, {}, {"sigma": "float", "n_sensors": "int", "capacity": "int"}),
    (UnimodalCells, {}, {"fan_in": "int", "capacity": "int"}),
    (MultimodalCells, {}, {"k": "float", "fan_in": "int", "capacity": "int"}),
    (SuperiorColliculus, {}, {"visual_threshold": "float", "k": "float", "unimodal_fan_in": "int",
                              "multimodal_fan_in": "int", "lr": "float", "capacity": "int"}),
    (IdiotheticPlaceCells, {}, {"sigma": "float", "creation_threshold": "float", "capacity": "int"}),
    (AllotheticPlaceCells, {}, {"visual_fan_in": "int", "tactile_fan_in": "int", "min_rate": "float", "lr": "float",
                                "capacity": "int"}),
    (GatingNetwork, {}, {"n_inputs": "int", "n_outputs": "int", "gain": "float", "lr": "float", "max_gate": "float"}),
    (PlaceCodeReward, {}, {"sigma_opt": "float", "d_act": "float"}),
    (GaborFilterBank, {}, {"n_orientations": "int", "stride": "int", "pool": "int", "sigma_factor": "float",
                           "gamma": "float"}),
    (BodySchema, {"n_taxels": 2, "height": 6, "width": 8, "n_motor_units": 10},
     {"n_taxels": "int", "height": "int", "width": "int", "n_motor_units": "int", "lr": "float",
      "touch_threshold": "float"}),
    (SpatialLearningModel, {"image_height": 48, "image_width": 64},
     {"image_height": "int", "image_width": "int", "capacity": "int", "code_threshold": "float", "place_sigma": "float"}),
]
CASES = [(c, base, name, kind) for c, base, args in CONSTRUCTORS for name, kind in args.items()]


@pytest.mark.parametrize("constructor, base, name, kind", CASES, ids=[f"{c.__name__}-{n}" for c, _, n, _ in CASES])
@pytest.mark.parametrize("bad", [None, "3", 1 + 2j, True, 2.5], ids=["None", "str", "complex", "bool", "2.5"])
def test_a_wrong_type_is_refused_naming_the_argument_and_the_value(constructor, base, name, kind, bad):
    if (kind != "int" and bad == 2.5) or (kind == "float?" and bad is None):
        return  # 2.5 is a fine float; None the default of an optional one
    with pytest.raises(TypeError) as info:
        constructor(**{**base, name: bad})
    message = str(info.value)
    assert name in message and repr(bad) in message, message
    assert ("an int" if kind == "int" else "a finite number") in message, message


@pytest.mark.parametrize("constructor, base, name, limit", [
    (PopulationCode, {}, "n_units", MAX_CODE_UNITS),
    (GaussianField2d, {"height": 4, "width": 5, "sigma": 1.0}, "width", MAX_IMAGE_SIDE),
    (HebbianSynapses, {"fan_in": 2}, "capacity", MAX_CAPACITY),
    (HebbianSynapses, {}, "fan_in", MAX_FAN_IN),
    (ViewCells, {"n_features": 4}, "capacity", MAX_CAPACITY),
    (IdiotheticPlaceCells, {}, "capacity", MAX_CAPACITY),
    (SuperiorColliculus, {}, "unimodal_fan_in", MAX_FAN_IN),
    (BodySchema, {"n_taxels": 2, "height": 6, "width": 8}, "height", MAX_IMAGE_SIDE),
    (SpatialLearningModel, {"image_height": 48, "image_width": 64}, "image_width", MAX_IMAGE_SIDE),
])
def test_sizes_have_a_stated_upper_limit(constructor, base, name, limit):
    with pytest.raises(ValueError, match=rf"{name} must be an int in \[\d+, {limit}\] .*the limit keeps memory bounded"):
        constructor(**{**base, name: limit + 1})


def test_a_dense_gain_field_too_large_for_memory_is_refused():
    with pytest.raises(ValueError, match=r"weights is over the limit of 1073741824"):
        GainField(1000, 100, 20000, mode="sparse")
    assert GainField(1000, 100, 20000, mode="factored", rank=2).factor_out.shape[0] == 20000


def test_gabor_kernels_too_large_for_memory_are_refused():
    with pytest.raises(ValueError, match=r"the kernel side .* = 6001 px is over the limit of 1025 px"):
        GaborFilterBank((2000.0,))
    with pytest.raises(TypeError, match=r"wavelengths\[1\] must be a finite number, got None"):
        GaborFilterBank((8.0, None))


# -- PopulationCode.decode of a code that stands for nothing (issue 25 item 6) ----------------------

@pytest.mark.parametrize("method", ["peak", "mean"])
def test_decode_of_a_silent_or_non_finite_code_is_nan(method):
    code = PopulationCode(10, low=0.0, high=9.0)
    good = code(torch.tensor([4.3, 7.0]))
    silent = torch.zeros(10)
    one_nan = good[0].clone()
    one_nan[2] = float("nan")
    one_inf = good[1].clone()
    one_inf[0] = float("inf")
    out = code.decode(torch.stack([good[0], silent, one_nan, one_inf, good[1]]), method=method)
    assert torch.isnan(out[1:4]).all(), out
    torch.testing.assert_close(out[[0, 4]], code.decode(good, method=method))
    if method == "peak":
        torch.testing.assert_close(out[[0, 4]], torch.tensor([4.3, 7.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert torch.isnan(code.decode(torch.zeros(2, 3, 10), method=method)).all()


@pytest.mark.parametrize("dtype", [torch.float16, torch.bfloat16, torch.float32, torch.float64])
@pytest.mark.parametrize("n", [1, 7, 64, 1000, 40_000])
def test_the_finite_checks_decide_as_isfinite_does(dtype, n):
    """check_finite and check_step_finite read a tensor's extremes: one NaN or inf anywhere (the
    reference: torch.isfinite) is refused, and the largest finite values pass."""
    from torchgf._checks import check_finite

    generator = torch.Generator().manual_seed(n)
    finite = torch.randn(n, generator=generator).to(dtype)
    finite[0], finite[-1] = torch.finfo(dtype).max, torch.finfo(dtype).min
    check_finite(finite, "x")
    check_step_finite(finite, "rule", 0.1)
    for position in sorted({0, n // 2, n - 1}):
        for bad in (float("nan"), float("inf"), -float("inf")):
            x = finite.clone()
            x[position] = bad
            assert not bool(torch.isfinite(x).all())
            with pytest.raises(ValueError, match="non-finite"):
                check_finite(x.view(-1, 1) if n % 2 else x, "x")
            with pytest.raises(FloatingPointError, match="would leave 1 of"):
                check_step_finite(x, "rule", 0.1)
    check_finite(torch.empty(0, dtype=dtype), "x")
    check_step_finite(torch.empty(0, dtype=dtype), "rule", 0.1)
