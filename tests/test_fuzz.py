"""Fuzzing the public modules that have no test file of their own here: arbitrary shapes, dtypes,
devices and values (the strategies are in tests/fuzz_strategies.py). The Pugach layers' fuzz
cases live in their module tests (test_gain_field, test_learning, test_population_code,
test_fields)."""

import pytest
import torch
from fuzz_strategies import ALLOWED, FUZZ, call, finite, shaped, special, tensors  # noqa: F401
from hypothesis import given
from hypothesis import strategies as st

from torchgf.models.body_schema import BodySchema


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
        if finite(field, px):  # no value check on the forward path: NaN in, NaN out
            assert bool(((reading.proximity >= 0) & (reading.proximity <= 1)).all())
