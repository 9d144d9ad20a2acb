"""PopulationCode: Gaussian tuning curves and their decoding, against closed forms."""

import math

import pytest
import torch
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
    with pytest.raises(ValueError, match="n_units must be >= 3"):
        PopulationCode(2)
    with pytest.raises(ValueError, match="values holds non-finite"):
        PopulationCode(10)(torch.tensor([float("nan")]))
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
