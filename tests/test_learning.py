"""Go-signal learning: a zero go-signal changes no weight; the closed-form delta rule equals
SGD through autograd on the go-weighted error."""

import copy

import pytest
import torch
from fuzz_strategies import ALLOWED, FUZZ, shaped, tensors
from hypothesis import given, settings
from hypothesis import strategies as st

from torchgf.nn import GainField, GoSignalSGD, PopulationCode, go_signal_sgd_step


def reference_sgd(layer, x, y, d, go, lr):
    """SGD on E = sum_b go_b * 0.5 * ||Z_b - D_b||^2 through autograd, on a copy."""
    ref = GainField(layer.in1_features, layer.in2_features, layer.out_features,
                    mode="full" if layer.mode == "sparse" else layer.mode, rank=layer.rank).to(layer.dense_weight().dtype)
    ref.load_state_dict(layer.state_dict())
    loss = 0.5 * (go * (ref(x, y) - d).pow(2).sum(1)).sum()
    grads = torch.autograd.grad(loss, list(ref.parameters()))
    with torch.no_grad():
        for p, g in zip(ref.parameters(), grads):
            p -= lr * g
    return ref


@pytest.mark.parametrize("mode", ["full", "sparse", "factored", "diagonal"])
def test_step_equals_autograd_sgd(mode):
    torch.manual_seed(0)
    n2 = 6 if mode == "diagonal" else 4
    layer = GainField(6, n2, 9, mode=mode, rank=3 if mode == "factored" else None).double()
    x = torch.rand(5, 6, dtype=torch.float64)
    x[x < 0.5] = 0
    y = torch.zeros(5, n2, dtype=torch.float64)
    y[torch.arange(5), torch.tensor([0, 1, 1, 3, 2])] = 1
    d = torch.rand(5, 9, dtype=torch.float64)
    go = torch.tensor([1.0, 0.0, 0.5, 1.0, 0.0], dtype=torch.float64)
    expected = reference_sgd(layer, x, y, d, go, lr=0.3)
    GoSignalSGD(lr=0.3).step(layer, x, y, d, go)
    for (name, p), q in zip(layer.named_parameters(), expected.parameters()):
        torch.testing.assert_close(p, q, msg=name)


def test_learning_reduces_the_error():
    torch.manual_seed(1)
    layer = GainField(8, 3, 5)
    x, y, d = torch.rand(16, 8), torch.rand(16, 3), torch.rand(16, 5)
    rule = GoSignalSGD(lr=0.005)
    first = rule.step(layer, x, y, d, torch.ones(16))
    for _ in range(50):
        last = rule.step(layer, x, y, d, torch.ones(16))
    assert last < 0.2 * first


@settings(max_examples=60, deadline=None)
@given(mode=st.sampled_from(["full", "sparse", "factored", "diagonal"]), b=st.integers(0, 6), seed=st.integers(0, 1000),
       huge=st.booleans())
def test_property_zero_go_signal_changes_no_weight(mode, b, seed, huge):
    gen = torch.Generator().manual_seed(seed)
    n2 = 5 if mode == "diagonal" else 3
    layer = GainField(5, n2, 4, mode=mode, rank=2 if mode == "factored" else None)
    before = {k: v.clone() for k, v in layer.state_dict().items()}
    x = torch.rand(b, 5, generator=gen) * (1e30 if huge else 1.0)  # would overflow the error if used
    y = torch.rand(b, n2, generator=gen)
    d = torch.rand(b, 4, generator=gen)
    loss = go_signal_sgd_step(layer, x, y, d, torch.zeros(b), lr=0.1)
    assert loss == 0
    for k, v in layer.state_dict().items():
        assert torch.equal(v, before[k]), k


def test_only_go_samples_learn():
    torch.manual_seed(2)
    layer = GainField(4, 2, 3, mode="sparse")
    before = layer.weight.detach().clone()
    x = torch.tensor([[1.0, 0, 0, 0], [0, 0, 1.0, 0]])
    y = torch.tensor([[1.0, 0], [0, 1.0]])
    go_signal_sgd_step(layer, x, y, torch.zeros(2, 3), torch.tensor([1.0, 0.0]), lr=0.5)
    changed = (layer.weight != before).any(0)  # (in1, in2)
    assert changed.nonzero().tolist() == [[0, 0]]


def test_errors():
    layer = GainField(4, 2, 3)
    x, y, d = torch.rand(2, 4), torch.rand(2, 2), torch.rand(2, 3)
    with pytest.raises(ValueError, match=r"go must have shape \(B=2,\)"):
        go_signal_sgd_step(layer, x, y, d, torch.ones(3), lr=0.1)
    with pytest.raises(ValueError, match="go must be >= 0"):
        go_signal_sgd_step(layer, x, y, d, torch.tensor([1.0, -1.0]), lr=0.1)
    with pytest.raises(ValueError, match=r"lr must (be a finite number|lie in \(0, inf\))"):
        GoSignalSGD(lr=0)
    with pytest.raises(ValueError, match="target holds non-finite"):
        go_signal_sgd_step(layer, x, y, torch.full((2, 3), float("nan")), torch.ones(2), lr=0.1)
    for mode in ("full", "sparse", "factored"):  # closed-form and autograd paths (found by the fuzz test)
        other = GainField(4, 2, 3, mode=mode, rank=2 if mode == "factored" else None)
        before = other.dense_weight().detach().clone()
        with pytest.raises(ValueError, match=r"target must have the layer's output shape \(2, 3\), got shape \(2, 5\)"):
            go_signal_sgd_step(other, x, y, torch.rand(2, 5), torch.ones(2), lr=0.1)
        assert torch.equal(other.dense_weight(), before)


def test_divergence_is_refused_before_the_update():
    layer = GainField(4, 2, 3)
    before = layer.weight.detach().clone()
    with pytest.raises(FloatingPointError, match="weights were left unchanged"):
        go_signal_sgd_step(layer, torch.full((1, 4), 1e30), torch.full((1, 2), 1e30), torch.zeros(1, 3), torch.ones(1), lr=0.1)
    assert torch.equal(layer.weight, before)


@pytest.mark.parametrize("lr", [float("inf"), float("nan"), -0.1, 0.0, True, "0.1"])
def test_learning_rate_must_be_finite_and_positive(lr):
    with pytest.raises(ValueError, match=r"lr must (be a finite number|lie in \(0, inf\)), got"):
        GoSignalSGD(lr=lr)
    layer = GainField(4, 2, 3)
    before = layer.weight.detach().clone()
    with pytest.raises(ValueError, match=r"lr must (be a finite number|lie in \(0, inf\)), got"):
        go_signal_sgd_step(layer, torch.rand(2, 4), torch.rand(2, 2), torch.rand(2, 3), torch.ones(2), lr=lr)
    assert torch.equal(layer.weight, before)


@pytest.mark.parametrize("mode", ["full", "sparse", "factored", "diagonal"])
@pytest.mark.parametrize("frozen", ["weights", "bias", "all"])
def test_frozen_parameters_stay_on_every_path(mode, frozen):
    """A parameter with requires_grad=False is not updated, on the closed-form paths (full,
    sparse) as on the autograd ones; the others learn as with nothing frozen."""
    torch.manual_seed(3)
    n2 = 6 if mode == "diagonal" else 3
    layer = GainField(6, n2, 4, mode=mode, rank=2 if mode == "factored" else None)
    free = copy.deepcopy(layer)
    for name, p in layer.named_parameters():
        if frozen == "all" or (frozen == "bias") == (name == "bias"):
            p.requires_grad_(False)
    before = {n: p.detach().clone() for n, p in layer.named_parameters()}
    x, y, d = torch.rand(5, 6), torch.rand(5, n2), torch.rand(5, 4)
    GoSignalSGD(lr=0.2).step(layer, x, y, d, torch.ones(5))
    GoSignalSGD(lr=0.2).step(free, x, y, d, torch.ones(5))
    learned = dict(free.named_parameters())
    for name, p in layer.named_parameters():
        if p.requires_grad:
            torch.testing.assert_close(p, learned[name], msg=name)
            assert not torch.equal(p, before[name]), name
        else:
            assert torch.equal(p, before[name]), name


def test_dtypes_are_checked_by_name():
    layer = GainField(4, 2, 3)
    x, y, d = torch.rand(2, 4), torch.rand(2, 2), torch.rand(2, 3)
    with pytest.raises(TypeError, match="target has dtype torch.float64 but the layer's parameters have dtype torch.float32"):
        go_signal_sgd_step(layer, x, y, d.double(), torch.ones(2), lr=0.1)
    with pytest.raises(TypeError, match="input1 has dtype torch.float64"):
        go_signal_sgd_step(layer, x.double(), y, d, torch.ones(2), lr=0.1)


def test_learns_on_device(device):
    """The same step on the device gives the CPU's error and weights."""
    torch.manual_seed(0)
    gen = torch.Generator().manual_seed(1)
    layer = GainField(10, 4, 6, mode="sparse")
    x = PopulationCode(10, 0.0, 1.0, truncate=3.0)(torch.rand(5, generator=gen))
    y = torch.eye(4)[torch.randint(4, (5,), generator=gen)]
    target = torch.rand(5, 6, generator=gen)
    go = torch.tensor([1.0, 0.0, 1.0, 1.0, 0.0])
    moved = copy.deepcopy(layer).to(device)
    error = GoSignalSGD(lr=0.1).step(layer, x, y, target, go)
    error_dev = GoSignalSGD(lr=0.1).step(moved, x.to(device), y.to(device), target.to(device), go.to(device))
    assert moved.weight_ijk.device.type == device.type
    torch.testing.assert_close(error_dev.cpu(), error, rtol=1e-4, atol=1e-5)
    torch.testing.assert_close(moved.weight.cpu(), layer.weight, rtol=1e-4, atol=1e-5)


@FUZZ
@given(data=st.data())
def test_fuzz_go_signal_sgd(data):
    """Any input: a documented error (and then no weight changed) or a finite update."""
    mode = data.draw(st.sampled_from(["full", "sparse", "factored"]))
    layer = GainField(3, 2, 4, mode=mode, rank=2 if mode == "factored" else None)
    weight = layer.dense_weight
    b = data.draw(st.integers(0, 3))
    before = weight().detach().clone()
    args = [data.draw(st.one_of(tensors(), shaped(s))) for s in ((b, 3), (b, 2), (b, 4), (b,))]
    try:
        GoSignalSGD(lr=0.1).step(layer, *args)
    except ALLOWED:
        assert torch.equal(weight(), before)  # a refused step changes nothing
    assert bool(torch.isfinite(weight()).all())


def test_functional_go_signal_delta_is_the_error_and_its_autograd_gradient(dtype):
    """torchgf.functional.go_signal_delta against a per-sample loop for E and autograd for dE/dZ."""
    from conftest import tolerance

    from torchgf.functional import go_signal_delta

    g0 = torch.Generator().manual_seed(1)
    z = torch.randn(4, 7, generator=g0, dtype=dtype, requires_grad=True)
    d = torch.randn(4, 7, generator=g0, dtype=dtype)
    go = torch.tensor([1.0, 0.0, 0.25, 2.0], dtype=dtype)
    loss, delta = go_signal_delta(z, d, go)
    expected = sum(float(go[b]) * 0.5 * float(((z[b] - d[b]) ** 2).sum()) for b in range(4))
    assert loss.item() == pytest.approx(expected, rel=tolerance(dtype)["rtol"])
    (grad,) = torch.autograd.grad(loss, z)
    torch.testing.assert_close(delta, grad, **tolerance(dtype))
