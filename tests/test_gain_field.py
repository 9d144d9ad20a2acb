"""GainField and its functional forms against independent references: a naive loop over eq. (1),
einsum, and torch.nn.Bilinear with copied weights."""

import copy

import pytest
import torch
from conftest import tolerance
from fuzz_strategies import FUZZ, call, finite, shaped, tensors
from hypothesis import given, settings
from hypothesis import strategies as st

import torchgf.functional as TF
from torchgf.functional import gain_field_diagonal, gain_field_factored
from torchgf.nn import GainField

MODES = ["full", "sparse", "factored", "diagonal"]


def make(mode, in1=5, in2=4, out=7, **kw):
    if mode == "diagonal":
        in2 = in1
    return GainField(in1, in2, out, mode=mode, rank=3 if mode == "factored" else None, **kw)


def naive_eq1(x, y, W, b):
    """Eq. (1) term by term: Z_k = sum_i sum_j W_ijk X_i Y_j + b_k, W in (out, in1, in2)."""
    B, (out, in1, in2) = x.shape[0], W.shape
    z = torch.zeros(B, out, dtype=x.dtype)
    for n in range(B):
        for k in range(out):
            s = b[k].clone() if b is not None else torch.zeros((), dtype=x.dtype)
            for i in range(in1):
                for j in range(in2):
                    s = s + W[k, i, j] * x[n, i] * y[n, j]
            z[n, k] = s
    return z


def sparse_inputs(B, in1, in2, gen):
    x = torch.rand(B, in1, generator=gen, dtype=torch.float64)
    x[x < 0.6] = 0.0  # a truncated code: most units exactly zero
    y = torch.zeros(B, in2, dtype=torch.float64)
    y[torch.arange(B), torch.randint(in2, (B,), generator=gen)] = 1.0
    return x, y


class TestGainFieldValues:
    @pytest.mark.parametrize("mode", MODES)
    def test_matches_naive_eq1(self, mode, device, dtype):
        torch.manual_seed(0)
        layer = make(mode).to(device, dtype)
        x = torch.rand(3, layer.in1_features, dtype=dtype, device=device)
        y = torch.rand(3, layer.in2_features, dtype=dtype, device=device)
        expected = naive_eq1(x.cpu(), y.cpu(), layer.dense_weight().detach().cpu(), layer.bias.detach().cpu())
        torch.testing.assert_close(layer(x, y).cpu(), expected, **tolerance(dtype))

    @pytest.mark.parametrize("mode", MODES)
    def test_unbatched_inputs_as_nn_bilinear(self, mode):
        torch.manual_seed(11)
        layer = make(mode)
        x, y = torch.rand(layer.in1_features), torch.rand(layer.in2_features)
        out = layer(x, y)
        assert out.shape == (7,)
        torch.testing.assert_close(out, layer(x[None], y[None])[0], rtol=0, atol=0)
        if mode == "full":
            ref = torch.nn.Bilinear(5, 4, 7)
            ref.load_state_dict(layer.state_dict())
            torch.testing.assert_close(out, ref(x, y), rtol=1e-5, atol=1e-5)

    @pytest.mark.parametrize("mode", ["full", "sparse"])
    @pytest.mark.parametrize("bias", [True, False])
    def test_weights_copy_both_ways_with_nn_bilinear(self, mode, bias):
        torch.manual_seed(1)
        ref = torch.nn.Bilinear(6, 5, 40, bias=bias)
        layer = GainField(6, 5, 40, bias=bias, mode=mode)
        layer.load_state_dict(ref.state_dict())  # Bilinear -> GainField
        x, y = torch.rand(9, 6), torch.rand(9, 5)
        y[y < 0.5] = 0
        torch.testing.assert_close(layer(x, y), ref(x, y), rtol=1e-5, atol=1e-5)
        layer.reset_parameters()
        ref.load_state_dict(layer.state_dict())  # GainField -> Bilinear
        torch.testing.assert_close(layer(x, y), ref(x, y), rtol=1e-5, atol=1e-5)
        # the slices W[:, i, j] stay contiguous rows after loading
        assert layer.weight.stride() == (1, 5 * 40, 40)

    def test_sparse_equals_dense_on_one_hot_touch(self):
        gen = torch.Generator().manual_seed(2)
        layer = GainField(30, 8, 50, mode="sparse").double()
        x, y = sparse_inputs(17, 30, 8, gen)
        torch.testing.assert_close(layer(x, y), TF.gain_field(x, y, layer.weight, layer.bias), rtol=1e-10, atol=1e-10)

    def test_sparse_gradient_reaches_exactly_the_touched_slices(self):
        gen = torch.Generator().manual_seed(3)
        layer = GainField(20, 6, 11, mode="sparse").double()
        x, y = sparse_inputs(5, 20, 6, gen)
        layer(x, y).pow(2).sum().backward()
        touched = (x[:, :, None] * y[:, None, :] != 0).any(0)  # (in1, in2)
        grad_rows = layer.weight_ijk.grad.abs().sum(2)  # (in1, in2)
        assert bool((grad_rows[~touched] == 0).all())
        assert bool((grad_rows[touched] > 0).all())
        # and equal to the dense layer's gradient
        dense = GainField(20, 6, 11).double()
        dense.load_state_dict(layer.state_dict())
        dense(x, y).pow(2).sum().backward()
        torch.testing.assert_close(layer.weight_ijk.grad, dense.weight_ijk.grad)
        torch.testing.assert_close(layer.bias.grad, dense.bias.grad)

    def test_sparse_input_gradients_are_exact_at_zero_inputs(self):
        gen = torch.Generator().manual_seed(4)
        w = torch.randn(9, 7, 4, dtype=torch.float64)
        x, y = sparse_inputs(3, 7, 4, gen)
        x1, y1 = x.clone().requires_grad_(), y.clone().requires_grad_()
        x2, y2 = x.clone().requires_grad_(), y.clone().requires_grad_()
        TF.gain_field_sparse(x1, y1, w).sum().backward()
        torch.einsum("kij,bi,bj->bk", w, x2, y2).sum().backward()
        torch.testing.assert_close(x1.grad, x2.grad)
        torch.testing.assert_close(y1.grad, y2.grad)

    def test_factored_is_its_rank_decomposition(self):
        torch.manual_seed(5)
        layer = make("factored").double()
        u, v, o = layer.factor_in1, layer.factor_in2, layer.factor_out
        w = torch.einsum("if,jf,kf->kij", u, v, o)
        x, y = torch.rand(4, 5, dtype=torch.float64), torch.rand(4, 4, dtype=torch.float64)
        torch.testing.assert_close(layer(x, y), torch.einsum("kij,bi,bj->bk", w, x, y) + layer.bias)

    def test_diagonal_is_term_by_term(self):
        torch.manual_seed(6)
        w = torch.randn(3, 5, dtype=torch.float64)
        x, y = torch.rand(2, 5, dtype=torch.float64), torch.rand(2, 5, dtype=torch.float64)
        expected = torch.stack([torch.stack([(w[k] * x[n] * y[n]).sum() for k in range(3)]) for n in range(2)])
        torch.testing.assert_close(gain_field_diagonal(x, y, w), expected)

    @pytest.mark.parametrize("mode", MODES)
    def test_module_equals_function(self, mode):
        torch.manual_seed(7)
        layer = make(mode)
        x, y = torch.rand(4, layer.in1_features), torch.rand(4, layer.in2_features)
        if mode == "full":
            ref = TF.gain_field(x, y, layer.weight, layer.bias)
        elif mode == "sparse":
            ref = TF.gain_field_sparse(x, y, layer.weight, layer.bias)
        elif mode == "factored":
            ref = gain_field_factored(x, y, layer.factor_in1, layer.factor_in2, layer.factor_out, layer.bias)
        else:
            ref = gain_field_diagonal(x, y, layer.weight, layer.bias)
        torch.testing.assert_close(layer(x, y), ref)

    def test_functional_accepts_bilinear_layout_weight(self):
        torch.manual_seed(8)
        w = torch.randn(6, 4, 3)  # (out, in1, in2) contiguous, nn.Bilinear's own storage
        x, y = torch.rand(2, 4), torch.rand(2, 3)
        torch.testing.assert_close(TF.gain_field(x, y, w), torch.nn.functional.bilinear(x, y, w), rtol=1e-5, atol=1e-5)


class TestGainFieldGradcheck:
    @pytest.mark.parametrize("mode", MODES)
    def test_gradcheck_float64(self, mode):
        torch.manual_seed(9)
        layer = make(mode, in1=4, in2=3, out=3).double()
        x = torch.rand(2, layer.in1_features, dtype=torch.float64, requires_grad=True)
        y = torch.rand(2, layer.in2_features, dtype=torch.float64, requires_grad=True)
        if mode == "sparse":
            with torch.no_grad():
                x[0, :2] = 0.0
                y[1, 0] = 0.0
        params = tuple(layer.parameters())
        names = [n for n, _ in layer.named_parameters()]

        def f(x, y, *ps):
            return torch.func.functional_call(layer, dict(zip(names, ps)), (x, y))

        assert torch.autograd.gradcheck(f, (x, y, *params))

    @pytest.mark.parametrize("bias", [True, False])
    def test_in_place_grad_gradcheck_float64(self, bias):
        torch.manual_seed(12)
        w = torch.randn(4, 3, 5, dtype=torch.float64, requires_grad=True)
        b = torch.randn(5, dtype=torch.float64, requires_grad=True) if bias else None
        x = torch.rand(2, 4, dtype=torch.float64, requires_grad=True)
        y = torch.rand(2, 3, dtype=torch.float64, requires_grad=True)
        inputs = (x, y, w) + ((b,) if bias else ())
        assert torch.autograd.gradcheck(lambda x, y, w, *b: TF.gain_field_in_place_grad(x, y, w, *b), inputs)
        assert torch.autograd.gradgradcheck(lambda x, y, w, *b: TF.gain_field_in_place_grad(x, y, w, *b), inputs)

    def test_in_place_grad_equals_autograd_of_the_plain_formula(self):
        """Two backward passes into a kept .grad: the weight's gradient is summed in place (same
        storage) and equals autograd of einsum; the inputs' and the bias's gradients too."""
        torch.manual_seed(13)
        layer = GainField(6, 4, 9, accumulate_grad_in_place=True).double()
        ref = GainField(6, 4, 9).double()
        ref.load_state_dict(layer.state_dict())
        xs = [torch.rand(3, 6, dtype=torch.float64, requires_grad=True) for _ in range(2)]
        ys = [torch.rand(3, 4, dtype=torch.float64, requires_grad=True) for _ in range(2)]
        w = ref.weight.detach().clone().requires_grad_()
        b = ref.bias.detach().clone().requires_grad_()
        storage = None
        for step, (x, y) in enumerate(zip(xs, ys)):
            layer(x, y).pow(2).sum().backward()
            (torch.einsum("kij,bi,bj->bk", w, x.detach(), y.detach()) + b).pow(2).sum().backward()
            if step == 0:
                storage = layer.weight_ijk.grad.data_ptr()
        assert layer.weight_ijk.grad.data_ptr() == storage  # accumulated in place, not replaced
        torch.testing.assert_close(layer.weight_ijk.grad.permute(2, 0, 1), w.grad)
        torch.testing.assert_close(layer.bias.grad, b.grad)
        x, y = xs[0].detach().requires_grad_(), ys[0].detach().requires_grad_()
        x2, y2 = x.detach().clone().requires_grad_(), y.detach().clone().requires_grad_()
        layer(x, y).sum().backward()
        torch.einsum("kij,bi,bj->bk", w, x2, y2).sum().backward()
        torch.testing.assert_close(x.grad, x2.grad)
        torch.testing.assert_close(y.grad, y2.grad)

    def test_in_place_grad_leaves_autograd_grad_alone_without_a_kept_grad(self):
        layer = GainField(3, 2, 4, accumulate_grad_in_place=True).double()
        x, y = torch.rand(2, 3, dtype=torch.float64), torch.rand(2, 2, dtype=torch.float64)
        (g,) = torch.autograd.grad(layer(x, y).sum(), [layer.weight_ijk])
        torch.testing.assert_close(g, torch.einsum("bi,bj->ij", x, y)[:, :, None].expand(3, 2, 4))  # dZ_k/dW_ijk
        assert layer.weight_ijk.grad is None

    def test_sparse_refuses_double_backward_by_name(self):
        layer = GainField(4, 3, 5, mode="sparse").double()
        x = torch.rand(2, 4, dtype=torch.float64, requires_grad=True)
        y = torch.rand(2, 3, dtype=torch.float64)
        with pytest.raises(RuntimeError, match="mode='sparse' has no double backward.*mode='full'"):
            torch.autograd.grad(layer(x, y).sum(), x, create_graph=True)
        (g,) = torch.autograd.grad(layer(x, y).sum(), x)  # a single backward works
        dense = GainField(4, 3, 5).double()
        dense.load_state_dict(layer.state_dict())
        torch.testing.assert_close(g, torch.autograd.grad(dense(x, y).sum(), x)[0])


class TestGainFieldModule:
    @pytest.mark.parametrize("mode", MODES)
    def test_shapes_and_empty_batch(self, mode):
        layer = make(mode)
        for b in (0, 1, 6):
            assert layer(torch.rand(b, layer.in1_features), torch.rand(b, layer.in2_features)).shape == (b, 7)

    @pytest.mark.parametrize("mode", MODES)
    def test_state_dict_round_trip(self, mode):
        a, b = make(mode), make(mode)
        b.load_state_dict(a.state_dict())
        x, y = torch.rand(3, a.in1_features), torch.rand(3, a.in2_features)
        torch.testing.assert_close(a(x, y), b(x, y), rtol=0, atol=0)

    @pytest.mark.parametrize("dtype", [torch.float32, torch.float64, torch.bfloat16])
    def test_dtype(self, dtype):
        layer = GainField(5, 4, 3, dtype=dtype)
        assert layer.weight.dtype == dtype
        assert layer(torch.rand(2, 5, dtype=dtype), torch.rand(2, 4, dtype=dtype)).dtype == dtype

    def test_to_keeps_values_and_extra_repr(self):
        layer = GainField(5, 4, 3, mode="factored", rank=2)
        assert "rank=2" in repr(layer) and "mode='factored'" in repr(layer)
        doubled = layer.to(torch.float64)
        assert doubled.factor_in1.dtype == torch.float64

    def test_no_bias(self):
        layer = GainField(5, 4, 3, bias=False)
        assert layer.bias is None and "bias" not in layer.state_dict()
        torch.testing.assert_close(layer(torch.zeros(1, 5), torch.rand(1, 4)), torch.zeros(1, 3))

    def test_reset_parameters_bound(self):
        layer = GainField(16, 4, 100)
        assert layer.weight.abs().max() <= 1 / 4 + 1e-7
        assert layer.weight.std() > 0.1

    @pytest.mark.parametrize("mode", MODES)
    def test_compile_fullgraph(self, mode):
        """No graph break (no host synchronisation) in any mode's forward; the sparse mode
        runs the dense product under compile, with the same values."""
        torch.manual_seed(10)
        layer = make(mode)
        x, y = torch.rand(3, layer.in1_features), torch.rand(3, layer.in2_features)
        x[x < 0.5] = 0
        torch._dynamo.reset()
        compiled = torch.compile(layer, backend="aot_eager" if mode != "full" else "inductor", fullgraph=True)
        torch.testing.assert_close(compiled(x, y), layer(x, y))

    @pytest.mark.parametrize("mode", MODES)
    def test_parameters_to_vector_functional_call_deepcopy(self, mode):
        torch.manual_seed(14)
        layer = make(mode)
        x, y = torch.rand(3, layer.in1_features), torch.rand(3, layer.in2_features)
        vector = torch.nn.utils.parameters_to_vector(layer.parameters())
        assert vector.numel() == sum(p.numel() for p in layer.parameters())
        other = make(mode)
        torch.nn.utils.vector_to_parameters(vector, other.parameters())
        torch.testing.assert_close(other(x, y), layer(x, y), rtol=0, atol=0)
        doubled = {n: 2 * p.detach() for n, p in layer.named_parameters()}
        out = torch.func.functional_call(layer, doubled, (x, y))
        expected = layer(x, y).detach()
        bias = layer.bias.detach()
        factor = 8 if mode == "factored" else 2  # three factors doubled: W x 8
        torch.testing.assert_close(out, factor * (expected - bias) + 2 * bias)
        clone = copy.deepcopy(layer)
        torch.testing.assert_close(clone(x, y), layer(x, y), rtol=0, atol=0)
        assert all(p.data_ptr() != q.data_ptr() for p, q in zip(clone.parameters(), layer.parameters()))
        assert list(clone.state_dict()) == list(layer.state_dict())

    @pytest.mark.parametrize("mode", MODES)
    def test_on_device_gives_the_cpu_numbers(self, mode, device):
        torch.manual_seed(15)
        cpu = make(mode)
        x, y = torch.rand(4, cpu.in1_features), torch.rand(4, cpu.in2_features)
        moved = copy.deepcopy(cpu).to(device)
        assert all(p.device.type == device.type for p in moved.parameters())
        torch.testing.assert_close(moved(x.to(device), y.to(device)).cpu(), cpu(x, y), rtol=1e-4, atol=1e-5)
        back = make(mode)
        back.load_state_dict({k: v.cpu() for k, v in moved.state_dict().items()})
        torch.testing.assert_close(back(x, y), cpu(x, y), rtol=0, atol=0)
        built = make(mode, device=device)
        assert all(p.device.type == device.type for p in built.parameters())

    def test_factored_memory_is_smaller(self):
        full, fac = GainField(100, 16, 19200), GainField(100, 16, 19200, mode="factored", rank=64)
        n_full = sum(p.numel() for p in full.parameters())
        n_fac = sum(p.numel() for p in fac.parameters())
        assert n_full / n_fac > 20


class TestGainFieldErrors:
    def test_shape_mismatch_names_shapes(self):
        layer = GainField(5, 4, 3)
        with pytest.raises(ValueError, match=r"x must have shape \(B, in1=5\), got shape \(2, 6\)"):
            layer(torch.rand(2, 6), torch.rand(2, 4))
        with pytest.raises(ValueError, match=r"y must have shape \(B, in2=4\)"):
            layer(torch.rand(2, 5), torch.rand(2, 3))
        with pytest.raises(ValueError, match="same batch size"):
            layer(torch.rand(2, 5), torch.rand(3, 4))
        with pytest.raises(ValueError, match="both be batched"):
            layer(torch.rand(5), torch.rand(1, 4))
        with pytest.raises(ValueError, match="x must have shape"):
            layer(torch.rand(1, 1, 5), torch.rand(1, 1, 4))

    @pytest.mark.parametrize("mode", MODES)
    def test_nan_in_nan_out(self, mode):
        """Values are not checked in a forward (no host synchronisation): a NaN input gives NaN
        in that sample's output, the other samples are untouched."""
        layer = make(mode)
        x, y = torch.rand(2, layer.in1_features), torch.rand(2, layer.in2_features)
        x[1, 2] = float("nan")
        out = layer(x, y)
        assert bool(out[1].isnan().any()) and bool(out[0].isfinite().all())
        torch.testing.assert_close(out[0], layer(x[:1], y[:1])[0])

    def test_float32_range_and_float64_beyond_it(self):
        """Finite inputs of 1e20 overflow the float32 products x_i y_j (3e38 is float32's max):
        the documented range; float64 computes the same layer exactly (against the naive loop)."""
        torch.manual_seed(16)
        layer = GainField(3, 2, 4)
        x, y = torch.full((1, 3), 1e20), torch.full((1, 2), 1e20)
        assert not bool(layer(x, y).isfinite().all())
        wide = copy.deepcopy(layer).double()
        out = wide(x.double(), y.double())
        assert bool(out.isfinite().all())
        torch.testing.assert_close(out, naive_eq1(x.double(), y.double(), wide.weight.detach(), wide.bias.detach()), rtol=1e-10, atol=0)

    def test_dtype_mismatch(self):
        with pytest.raises(TypeError, match="dtype"):
            GainField(5, 4, 3)(torch.rand(2, 5, dtype=torch.float64), torch.rand(2, 4, dtype=torch.float64))
        with pytest.raises(TypeError, match="floating-point"):
            GainField(5, 4, 3)(torch.ones(2, 5, dtype=torch.long), torch.rand(2, 4))

    @pytest.mark.parametrize("kwargs,match", [
        ({"mode": "dense"}, "mode must be one of"),
        ({"mode": "factored"}, "needs rank"),
        ({"rank": 3}, "only used by mode='factored'"),
        ({"mode": "diagonal"}, "in1_features == in2_features"),
        ({"mode": "sparse", "accumulate_grad_in_place": True}, "only used by mode='full'"),
    ])
    def test_bad_constructor_arguments(self, kwargs, match):
        with pytest.raises(ValueError, match=match):
            GainField(5, 4, 3, **kwargs)

    def test_bad_sizes(self):
        with pytest.raises(ValueError, match="out_features must be an int"):
            GainField(5, 4, 0)


@settings(max_examples=40, deadline=None)
@given(b=st.integers(0, 5), in1=st.integers(1, 6), in2=st.integers(1, 5), out=st.integers(1, 6),
       density=st.floats(0.0, 1.0), seed=st.integers(0, 2**16))
def test_property_sparse_equals_einsum(b, in1, in2, out, density, seed):
    gen = torch.Generator().manual_seed(seed)
    w = torch.randn(out, in1, in2, generator=gen, dtype=torch.float64)
    x = torch.rand(b, in1, generator=gen, dtype=torch.float64)
    y = torch.rand(b, in2, generator=gen, dtype=torch.float64)
    x[torch.rand(b, in1, generator=gen, dtype=torch.float64) > density] = 0
    y[torch.rand(b, in2, generator=gen, dtype=torch.float64) > density] = 0
    ref = torch.einsum("kij,bi,bj->bk", w, x, y)
    torch.testing.assert_close(TF.gain_field_sparse(x, y, w), ref)
    torch.testing.assert_close(TF.gain_field(x, y, w), ref)


# -- fuzzing (moved from tests/test_fuzz.py) ---------------------------------------------------

@pytest.mark.parametrize("mode", MODES)
@FUZZ
@given(data=st.data())
def test_fuzz_gain_field(mode, data):
    """Only ValueError/TypeError naming the problem; whatever passes has the documented shape,
    and finite inputs of moderate size give a finite output (NaN in, NaN out otherwise)."""
    layer = make(mode, in1=4, in2=3, out=5)
    b = data.draw(st.integers(0, 4))
    x = data.draw(st.one_of(tensors(), shaped((b, 4)), shaped((4,))))
    y = data.draw(st.one_of(tensors(), shaped((b, layer.in2_features)), shaped((layer.in2_features,))))
    out = call(layer, x, y)
    if out is not None:
        assert out.shape == (*x.shape[:-1], 5)
        if finite(x, y, bound=1e15):
            assert bool(out.isfinite().all())
