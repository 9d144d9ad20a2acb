"""Hypothesis strategies for fuzzing a module's public entry points (shared by the module tests):
arbitrary shapes, dtypes, devices and values (NaN, inf, huge, empty). The only failures allowed
are the documented ones: ValueError and TypeError naming the problem (and FloatingPointError
from a learning step that would diverge)."""

import torch
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

ALLOWED = (ValueError, TypeError, FloatingPointError)
FUZZ = settings(max_examples=60, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture])

special = st.sampled_from([0.0, 1.0, -1.0, 0.5, 1e30, -1e30, float("nan"), float("inf"), float("-inf"), 1e-30])


@st.composite
def tensors(draw, max_dims=4, max_side=6):
    """Any tensor: 0-4 dims, float32/64/16, int64 or bool, special values, sometimes on ``meta``."""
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
    """Mostly well-shaped float tensors (to reach past the shape checks) with special values;
    a None side is drawn in 0..5."""
    shape = tuple(draw(st.integers(0, 5)) if s is None else s for s in shape)
    n = 1
    for s in shape:
        n *= s
    values = draw(st.lists(st.one_of(st.floats(-3, 3), special), min_size=n, max_size=n))
    return torch.tensor(values, dtype=torch.float64).reshape(shape).to(dtype)


def call(fn, *args):
    """``fn(*args)``, or None where it raised one of the documented errors."""
    try:
        return fn(*args)
    except ALLOWED:
        return None


def finite(*ts, bound: float = float("inf")) -> bool:
    """True when every floating tensor among ``ts`` holds data, all finite and below ``bound``."""
    for t in ts:
        if isinstance(t, torch.Tensor) and t.is_floating_point():
            if t.device.type == "meta":
                return False
            if t.numel() and not bool((t.isfinite() & (t.abs() < bound)).all()):
                return False
    return True


def no_non_finite(*ts) -> bool:
    """True when no floating tensor among ``ts`` that holds data has a NaN or inf (``meta``
    tensors hold no data and count as clean)."""
    return all(not isinstance(t, torch.Tensor) or not t.is_floating_point() or t.device.type == "meta"
               or bool(torch.isfinite(t).all()) for t in ts)
