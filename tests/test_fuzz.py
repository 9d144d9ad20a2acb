"""Fuzzing the public modules that have no test file of their own here: arbitrary shapes, dtypes,
devices and values (the strategies are in tests/fuzz_strategies.py). The Pugach layers' fuzz
cases live in their module tests (test_gain_field, test_learning, test_population_code,
test_fields)."""

import pytest
import torch
from fuzz_strategies import ALLOWED, FUZZ, call, finite, shaped, special, tensors  # noqa: F401
from hypothesis import HealthCheck, given, settings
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


# -- Strösslin et al. 2002: sensory cells, superior colliculus, place cells, gating network ----------

from torchgf.nn import (  # noqa: E402
    AllotheticPlaceCells,
    GatingNetwork,
    IdiotheticPlaceCells,
    PlaceCodeReward,
    SuperiorColliculus,
    TactileCells,
    ViewCells,
)
from torchgf.vision.gabor import GaborFilterBank  # noqa: E402


def _finite_inputs(*ts):
    return all(not isinstance(t, torch.Tensor) or not t.is_floating_point() or t.device.type == "meta"
               or bool(torch.isfinite(t).all()) for t in ts)


@FUZZ
@given(data=st.data())
def test_fuzz_sensory_cells(data):
    view, touch = ViewCells(6, capacity=2), TactileCells()
    view.create(torch.rand(3, 6))
    touch.create(torch.rand(8))
    for cells, d in ((view, 6), (touch, 8)):
        x = data.draw(st.one_of(tensors(), shaped((None, d))))
        out = call(cells, x)
        if out is not None:
            assert out.shape == (x.shape[0], cells.n_cells)
            assert _finite_inputs(x), "a non-finite input passed the checks"
        created = call(cells.create, x)
        if created is not None:
            assert _finite_inputs(x)


@FUZZ
@given(data=st.data())
def test_fuzz_superior_colliculus_and_place_cells(data):
    sc = SuperiorColliculus()
    vc = data.draw(st.one_of(tensors(), shaped((None, 5))))
    tc = data.draw(st.one_of(tensors(), shaped((None, 4))))
    out = call(sc, vc, tc)
    if out is not None:
        assert _finite_inputs(vc, tc), "a non-finite input passed the checks"
    place = IdiotheticPlaceCells()
    place.create(torch.tensor([0.1, 0.2]))
    pos = data.draw(st.one_of(tensors(), shaped((None, 2))))
    rates = call(place, pos)
    if rates is not None:
        assert rates.shape == (pos.shape[0], 1) and _finite_inputs(pos)
    allo = AllotheticPlaceCells(visual_fan_in=2, tactile_fan_in=2)
    allo.create(torch.rand(5), torch.rand(4), torch.tensor([0.0, 0.0]))
    gates = data.draw(st.one_of(tensors(), shaped((None, 2))))
    rates = call(allo, vc, tc, gates)
    if rates is not None:
        assert _finite_inputs(vc, tc, gates), "a non-finite input passed the checks"


@FUZZ
@given(data=st.data())
def test_fuzz_gating_network(data):
    net = GatingNetwork()
    before = net.weight.detach().clone()
    inputs = data.draw(st.one_of(tensors(), shaped((None, 5))))
    gates = call(net, inputs)
    if gates is not None:
        assert gates.shape == (inputs.shape[0], 2) and _finite_inputs(inputs)
    emitted = data.draw(st.one_of(tensors(), shaped((inputs.shape[0] if inputs.ndim else 1, 2))))
    reward = data.draw(st.one_of(st.floats(-2, 2), special, tensors(max_dims=1)))
    if call(net.learn_, inputs, emitted, reward) is None:
        assert torch.equal(net.weight, before)  # a refused update changes nothing
    assert bool(torch.isfinite(net.weight).all())
    spread, activity = data.draw(tensors(max_dims=1)), data.draw(tensors(max_dims=1))
    q = call(PlaceCodeReward(), spread, activity)
    if q is not None:
        assert _finite_inputs(spread, activity)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_fuzz_gabor_bank(data):
    bank = GaborFilterBank()
    image = data.draw(st.one_of(tensors(), shaped((None, 1, 16, 16)), shaped((None, 12, 20))))
    out = call(bank, image)
    if out is not None:
        assert out.shape[0] == image.shape[0] and _finite_inputs(image)
