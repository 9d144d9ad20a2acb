"""Fuzzing every public module with hypothesis: arbitrary shapes, dtypes, devices and values
(NaN, inf, huge, empty). The only failures allowed are the documented ones: ValueError and
TypeError naming the problem (and FloatingPointError from a learning step that would diverge).
Whatever passes the checks must give an output of the documented shape."""

import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from torchgf.models.body_schema import BodySchema
from torchgf.nn import GainField, GaussianField2d, GaussianMask2d, GoSignalSGD, MeanFieldFilter, PopulationCode, WinnerTakeAll

ALLOWED = (ValueError, TypeError, FloatingPointError)
FUZZ = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

special = st.sampled_from([0.0, 1.0, -1.0, 0.5, 1e30, -1e30, float("nan"), float("inf"), float("-inf"), 1e-30])


@st.composite
def tensors(draw, max_dims=4, max_side=6):
    ndim = draw(st.integers(0, max_dims))
    shape = tuple(draw(st.integers(0, max_side)) for _ in range(ndim))
    dtype = draw(st.sampled_from([torch.float32, torch.float64, torch.int64, torch.bool, torch.float16]))
    n = 1
    for s in shape:
        n *= s
    values = draw(st.lists(st.one_of(st.floats(-5, 5), special), min_size=n, max_size=n))
    t = torch.tensor(values, dtype=torch.float64).reshape(shape)
    if dtype == torch.bool:
        t = t > 0
    elif dtype == torch.int64:
        t = torch.nan_to_num(t, nan=0.0, posinf=5.0, neginf=-5.0).clamp(-5, 5).to(torch.int64)
    else:
        t = t.to(dtype)
    if draw(st.integers(0, 9)) == 0:
        t = t.to("meta")  # a tensor on another device than the module
    return t


@st.composite
def shaped(draw, shape, dtype=torch.float32):
    """Mostly well-shaped float tensors (to reach past the shape checks) with special values."""
    shape = tuple(draw(st.integers(0, 5)) if s is None else s for s in shape)
    n = 1
    for s in shape:
        n *= s
    values = draw(st.lists(st.one_of(st.floats(-3, 3), special), min_size=n, max_size=n))
    return torch.tensor(values, dtype=torch.float64).reshape(shape).to(dtype)


def call(fn, *args):
    try:
        return fn(*args)
    except ALLOWED:
        return None


@pytest.mark.parametrize("mode", ["full", "sparse", "factored", "diagonal"])
@FUZZ
@given(data=st.data())
def test_fuzz_gain_field(mode, data):
    layer = GainField(4, 4 if mode == "diagonal" else 3, 5, mode=mode, rank=2 if mode == "factored" else None)
    b = data.draw(st.integers(0, 4))
    x = data.draw(st.one_of(tensors(), shaped((b, 4))))
    y = data.draw(st.one_of(tensors(), shaped((b, layer.in2_features))))
    out = call(layer, x, y)
    if out is not None:
        assert out.shape == (x.shape[0], 5)
        assert bool(torch.isfinite(x).all() and torch.isfinite(y).all())  # NaN/inf never pass


@FUZZ
@given(data=st.data())
def test_fuzz_population_code(data):
    code = PopulationCode(8, low=0.0, high=1.0, out_of_range=data.draw(st.sampled_from(["clamp", "error"])))
    v = data.draw(st.one_of(tensors(), shaped((None,)), shaped((None, 2))))
    out = call(code, v)
    if out is not None:
        assert out.shape == (*v.shape, 8) and bool(torch.isfinite(out).all())
        decoded = call(code.decode, out)
        assert decoded is None or decoded.shape == v.shape


@FUZZ
@given(data=st.data())
def test_fuzz_fields(data):
    field = data.draw(st.one_of(tensors(), shaped((None, 5, 6))))
    for module in (WinnerTakeAll(), WinnerTakeAll("soft", 0.5), MeanFieldFilter(3), GaussianMask2d(1.0)):
        out = call(module, field)
        if out is not None:
            assert (out.winners if isinstance(out, tuple) else out).shape == field.shape
    coords = data.draw(st.one_of(tensors(), shaped((None, 2))))
    out = call(GaussianField2d(5, 6, 1.5), coords)
    if out is not None:
        assert out.shape == (coords.shape[0], 5, 6)


@FUZZ
@given(data=st.data())
def test_fuzz_go_signal_sgd(data):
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


@pytest.fixture(scope="module")
def body_schema():
    return BodySchema(4, 6, 8, n_motor_units=10)


@FUZZ
@given(data=st.data())
def test_fuzz_body_schema(body_schema, data):
    b = data.draw(st.integers(0, 3))
    angle = data.draw(st.one_of(tensors(max_dims=1), shaped((b,)), st.floats(-50, 150)))
    touch = data.draw(st.one_of(tensors(), shaped((b, 4))))
    out = call(body_schema.arm_field, angle, touch)
    if out is not None:
        assert out.shape[1:] == (6, 8)
    field = data.draw(st.one_of(tensors(), shaped((b, 6, 8))))
    px = data.draw(st.one_of(tensors(), shaped((b, 2))))
    reading = call(body_schema.relate, field, px)
    if reading is not None:
        assert reading.proximity.shape == (field.shape[0],)
        assert bool(((reading.proximity >= 0) & (reading.proximity <= 1)).all())
