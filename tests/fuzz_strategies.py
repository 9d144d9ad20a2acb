"""Hypothesis strategies for the boundary fuzz tests: arbitrary shapes, dtypes, devices and values
(NaN, inf, huge, empty). The only failures allowed are the documented ones: ValueError and
TypeError naming the problem (and FloatingPointError from a learning step that would diverge)."""

import torch
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

ALLOWED = (ValueError, TypeError, FloatingPointError)
FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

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
