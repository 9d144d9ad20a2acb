"""PopulationCode: Gaussian tuning curves and their decoding, against closed forms."""

import copy
import io
import math

import pytest
import torch
from fuzz_strategies import FUZZ, call, finite, shaped, tensors
from hypothesis import given, settings
from hypothesis import strategies as st

from torchgf.nn import PopulationCode


def test_tuning_curves_closed_form():
    code = PopulationCode(11, low=0.0, high=10.0, sigma=2.0)
    a = code(torch.tensor([3.0]))
    expected = torch.tensor([math.exp(-((3.0 - c) ** 2) / 8.0) for c in range(11)])
    torch.testing.assert_close(a[0], expected)
    assert a.shape == (1, 11) and code.centers[1] - code.centers[0] == 1.0


def test_shapes_two_dims():
    code = PopulationCode(100, low=0.0, high=100.0)
    assert code(torch.rand(4, 3) * 100).shape == (4, 3, 100)
    assert code.decode(code(torch.rand(4, 3) * 100)).shape == (4, 3)


@settings(max_examples=200, deadline=None)
@given(value=st.floats(0.0, 100.0), n=st.integers(5, 120), width=st.floats(0.5, 3.0))
def test_property_round_trip_below_one_spacing(value, n, width):
    code = PopulationCode(n, low=0.0, high=100.0, sigma=width * 100.0 / (n - 1), dtype=torch.float64)
    decoded = code.decode(code(torch.tensor([value], dtype=torch.float64)))
    assert abs(decoded.item() - value) < code.spacing


def test_mean_decoding_inside_range():
    code = PopulationCode(100, low=0.0, high=100.0)
    v = torch.tensor([20.0, 50.5, 70.25])
    assert (code.decode(code(v), method="mean") - v).abs().max() < code.spacing


def test_out_of_range_clamp_and_error():
    clamp = PopulationCode(10, low=0.0, high=1.0)
    torch.testing.assert_close(clamp(torch.tensor([1.7])), clamp(torch.tensor([1.0])))
    strict = PopulationCode(10, low=0.0, high=1.0, out_of_range="error")
    with pytest.raises(ValueError, match=r"must lie in \[0.0, 1.0\].*1.7"):
        strict(torch.tensor([0.5, 1.7]))


def test_bad_arguments():
    with pytest.raises(ValueError, match="high must be > low"):
        PopulationCode(10, low=1.0, high=1.0)
    for n in (1, 2):
        with pytest.raises(ValueError, match=r"n_units must be an int >= 3 \(the peak decoding reads three units\)"):
            PopulationCode(n)
    for n in (3.0, True):
        with pytest.raises(TypeError, match=r"n_units must be an int, got"):
            PopulationCode(n)
    for name, kwargs in (("low", {"low": float("-inf")}), ("high", {"high": float("nan")}), ("sigma", {"sigma": float("inf")}),
                         ("truncate", {"truncate": float("nan")})):
        with pytest.raises(ValueError, match=f"{name} must be a finite number"):
            PopulationCode(10, **kwargs)
    with pytest.raises(ValueError, match="values must have shape"):
        PopulationCode(10)(torch.rand(2, 2, 2))
    with pytest.raises(ValueError, match="10 units"):
        PopulationCode(10).decode(torch.rand(2, 9))


def test_state_dict_and_device_dtype():
    code = PopulationCode(7, low=-1.0, high=1.0)
    assert "centers" in code.state_dict()
    assert code.to(torch.float64).centers.dtype == torch.float64


def test_truncated_code_is_exactly_sparse():
    code = PopulationCode(100, low=0.0, high=99.0, truncate=3.0)
    a = code(torch.tensor([50.0, 0.0]))
    assert (a[0] > 0).sum() == 7 and (a[1] > 0).sum() == 4
    full = PopulationCode(100, low=0.0, high=99.0)(torch.tensor([50.0, 0.0]))
    torch.testing.assert_close(a[a > 0], full[a > 0])
    assert abs(code.decode(a)[0] - 50.0) < 1e-4


def test_nan_in_nan_out_and_refused_where_asked():
    """No value check in the default (clamp) forward: NaN gives a NaN code; out_of_range="error",
    the boundary check of an angle, refuses NaN as out of range."""
    out = PopulationCode(10)(torch.tensor([0.5, float("nan")]))
    assert bool(out[0].isfinite().all()) and bool(out[1].isnan().all())
    with pytest.raises(ValueError, match=r"must lie in \[0.0, 1.0\].*nan"):
        PopulationCode(10, out_of_range="error")(torch.tensor([0.5, float("nan")]))


def test_numbers_and_zero_dim_tensors():
    code = PopulationCode(21, low=0.0, high=10.0)
    for value in (4.2, 4, torch.tensor(4.2)):
        activity = code(value)
        assert activity.shape == (21,)
        torch.testing.assert_close(activity, code(torch.tensor([float(value)]))[0])
        decoded = code.decode(activity)
        assert decoded.shape == () and abs(float(decoded) - float(value)) < 1e-4
    with pytest.raises(TypeError, match="values must be a number or a torch.Tensor"):
        code("4.2")


def test_state_dict_carries_the_range_and_refuses_another():
    """A code saved for 0-10 loaded into one built for 0-100 is refused by name (it would
    decode 50 as 10.6); the same settings load, also through weights_only."""
    saved = PopulationCode(100, low=0.0, high=10.0)
    buffer = io.BytesIO()
    torch.save(saved.state_dict(), buffer)
    buffer.seek(0)
    state = torch.load(buffer, weights_only=True)
    with pytest.raises(ValueError, match=r"saved for high=10.0.*this code has high=100.0"):
        PopulationCode(100, low=0.0, high=100.0).load_state_dict(state)
    with pytest.raises(ValueError, match="sigma"):
        PopulationCode(100, low=0.0, high=10.0, sigma=0.5).load_state_dict(state)
    with pytest.raises(ValueError, match="truncate"):
        PopulationCode(100, low=0.0, high=10.0, truncate=3.0).load_state_dict(state)
    same = PopulationCode(100, low=0.0, high=10.0)
    same.load_state_dict(state)
    v = torch.tensor([5.0])
    torch.testing.assert_close(same.decode(saved(v)), v)


def test_compile_fullgraph_matches_eager():
    code = PopulationCode(30, low=-1.0, high=1.0, truncate=3.0)
    v = torch.rand(6) * 2 - 1
    torch._dynamo.reset()
    encode = torch.compile(code, backend="aot_eager", fullgraph=True)
    torch.testing.assert_close(encode(v), code(v))
    decode = torch.compile(code.decode, backend="aot_eager", fullgraph=True)
    torch.testing.assert_close(decode(code(v)), code.decode(code(v)))


def test_on_device_gives_the_cpu_numbers(device):
    code = PopulationCode(20, low=-1.0, high=1.0)
    v = torch.rand(7, generator=torch.Generator().manual_seed(1)) * 2 - 1
    moved = copy.deepcopy(code).to(device)
    assert moved.centers.device.type == device.type
    a = moved(v.to(device))
    torch.testing.assert_close(a.cpu(), code(v), rtol=1e-4, atol=1e-5)
    torch.testing.assert_close(moved.decode(a).cpu(), code.decode(code(v)), rtol=1e-4, atol=1e-5)
    back = PopulationCode(20, low=-1.0, high=1.0)
    back.load_state_dict({k: v.cpu() if isinstance(v, torch.Tensor) else v for k, v in moved.state_dict().items()})
    torch.testing.assert_close(back.centers, code.centers)


@FUZZ
@given(data=st.data())
def test_fuzz_population_code(data):
    """Documented errors only; a finite input in range gives a finite code that decodes."""
    code = PopulationCode(8, low=0.0, high=1.0, out_of_range=data.draw(st.sampled_from(["clamp", "error"])))
    v = data.draw(st.one_of(tensors(), shaped(()), shaped((None,)), shaped((None, 2))))
    out = call(code, v)
    if out is not None:
        assert out.shape == (*v.shape, 8)
        if finite(v):
            assert bool(torch.isfinite(out).all())
        decoded = call(code.decode, out)
        assert decoded is None or decoded.shape == v.shape
