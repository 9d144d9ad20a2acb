"""torchgf.experiments.sparse_weights: a learned tensor stored as its entries above a fraction of
its largest magnitude. Reference: the dense tensor with the same entries zeroed by ``torch.where``
(an independent one-liner), bit for bit; and the files load with ``weights_only=True``."""

from __future__ import annotations

import io

import pytest
import torch

from torchgf.experiments.sparse_weights import (FORMAT, decode_state_dict, decode_tensor, encode_state_dict,
                                                encode_tensor, is_encoded)


def learned_like(seed: int = 0, shape=(40, 6, 5)) -> torch.Tensor:
    """A weight laid out as the body schema's (the first dim fastest in memory), mostly exact
    zeros, the rest spread over nine decades."""
    gen = torch.Generator().manual_seed(seed)
    storage = torch.empty(shape[1], shape[2], shape[0])
    w = storage.permute(2, 0, 1)
    magnitude = 10.0 ** (-9 * torch.rand(shape, generator=gen))
    sign = torch.where(torch.rand(shape, generator=gen) < 0.5, -1.0, 1.0)
    w.copy_(torch.where(torch.rand(shape, generator=gen) < 0.7, 0.0, sign * magnitude))
    return w


def reference(w: torch.Tensor, threshold: float) -> torch.Tensor:
    return torch.where(w.abs() > threshold * w.abs().max(), w, torch.zeros_like(w))


@pytest.mark.parametrize("threshold", [0.0, 1e-7, 1e-6, 1e-3, 0.5])
def test_decode_gives_the_tensor_with_the_entries_under_the_threshold_zeroed(threshold):
    w = learned_like()
    record = encode_tensor(w, threshold)
    out = decode_tensor(record)
    assert out.shape == w.shape and out.stride() == w.stride() and out.dtype == w.dtype
    assert torch.equal(out, reference(w, threshold))
    assert record["index"].numel() == int((reference(w, threshold) != 0).sum())
    if threshold == 0.0:
        assert torch.equal(out, w)  # lossless


def test_a_contiguous_float64_tensor_and_an_all_zero_one_round_trip():
    w = torch.randn(7, 9, dtype=torch.float64).where(torch.rand(7, 9) < 0.5, torch.tensor(0.0, dtype=torch.float64))
    assert torch.equal(decode_tensor(encode_tensor(w, 0.0)), w)
    zero = torch.zeros(3, 4)
    assert torch.equal(decode_tensor(encode_tensor(zero)), zero)


def test_the_record_saves_and_loads_with_weights_only_and_is_smaller():
    w = learned_like(shape=(400, 6, 5))
    buffer = io.BytesIO()
    torch.save(encode_tensor(w, 1e-3), buffer)
    buffer.seek(0)
    record = torch.load(buffer, weights_only=True)
    assert is_encoded(record) and record["format"] == FORMAT
    assert torch.equal(decode_tensor(record), reference(w, 1e-3))
    assert buffer.getbuffer().nbytes < w.numel() * 4 / 2


def test_a_state_dict_keeps_small_and_non_float_entries_dense():
    big, small = learned_like(shape=(400, 20, 10)), torch.arange(5.0)
    state = {"arm_in_eye.weight": big, "motor.centers": small, "count": torch.tensor(3),
             "motor._extra_state": {"low": 0.0, "high": 100.0}}
    encoded = encode_state_dict(state, 1e-6, min_numel=1000)
    assert is_encoded(encoded["arm_in_eye.weight"]) and encoded["motor.centers"] is small
    assert encoded["motor._extra_state"] == {"low": 0.0, "high": 100.0}
    decoded = decode_state_dict(encoded)
    assert torch.equal(decoded["arm_in_eye.weight"], reference(big, 1e-6)) and decoded["count"] is state["count"]
    assert decode_state_dict(state)["arm_in_eye.weight"] is big  # a dense state_dict passes through


def test_a_body_schema_loads_the_decoded_state_and_keeps_its_layer():
    from torchgf.models import BodySchema

    model = BodySchema(n_taxels=4, height=6, width=8, n_motor_units=10)
    with torch.no_grad():
        model.arm_in_eye.weight.copy_(learned_like(shape=(48, 10, 4)))
    other = BodySchema(n_taxels=4, height=6, width=8, n_motor_units=10)
    other.load_state_dict(decode_state_dict(encode_state_dict(model.state_dict(), 1e-6, min_numel=100)))
    assert type(other.arm_in_eye) is type(model.arm_in_eye)
    assert other.arm_in_eye.weight.stride() == model.arm_in_eye.weight.stride()
    assert torch.equal(other.arm_in_eye.weight, reference(model.arm_in_eye.weight.detach(), 1e-6))


@pytest.mark.parametrize("tamper, words", [
    (lambda r: r.update(index=r["index"].flip(0)), "ascending"),
    (lambda r: r.update(index=r["index"] + 10**6), "within"),
    (lambda r: r["value"].__setitem__(0, float("nan")), "not finite"),
    (lambda r: r.update(value=r["value"].double()), "float32"),
    (lambda r: r.update(dtype="int8"), "dtype"),
    (lambda r: r.update(order=[0, 0, 1]), "permutation"),
    (lambda r: r.pop("scale"), "not a"),
])
def test_an_inconsistent_record_is_refused(tamper, words):
    record = encode_tensor(learned_like(), 1e-6)
    tamper(record)
    with pytest.raises(ValueError, match=words):
        decode_tensor(record)


def test_bad_input_to_encode_is_refused():
    with pytest.raises(ValueError, match="finite"):
        encode_tensor(torch.tensor([1.0, float("inf")]))
    with pytest.raises(ValueError, match="threshold"):
        encode_tensor(torch.ones(3), 1.0)
    with pytest.raises(TypeError, match="floating"):
        encode_tensor(torch.ones(3, dtype=torch.int64))
