"""The artifact store: what torchgf writes and reads back proves what it is (issue 25, item 2).

Each damage the probe tried is checked against an independent view of the file (its bytes, a
torch.save of an edited copy): a cache copied from another config, one NaN weight, a flipped
exponent byte, scaled values. A cache is ignored with one warning and rebuilt; a given file is
refused in one line.
"""

from __future__ import annotations

import logging
import shutil

import pytest
import torch

from torchgf.artifacts import (ARTIFACT, ArtifactError, cache_key, content_hash, load_artifact, load_cached,
                               save_artifact, save_cached)


def _payload() -> dict:
    g = torch.Generator().manual_seed(0)
    weight = torch.randn(3, 4, 5, generator=g).permute(2, 0, 1)  # a permuted layout, as the gain field stores W
    return {"state_dict": {"weight": weight, "bias": torch.randn(5, generator=g, dtype=torch.float64),
                           "count": torch.tensor(3)},
            "sizes": [3, 4, 5], "touch_events": 12, "note": "x", "rate": 0.01}


def _flip_exponent_byte(path, tensor):
    data = bytearray(path.read_bytes())
    first = bytes(tensor.untyped_storage())[:32]
    at = data.find(first)
    assert at > 0 and data.find(first, at + 1) < 0
    data[at + 3] ^= 0x40  # float32, little-endian: the top bit of the exponent of the first stored value
    path.write_bytes(bytes(data))


def test_the_cache_key_is_one_function_of_the_record():
    a = cache_key("body_schema", {"seed": 0, "world": {"w": 1}})
    assert a == cache_key("body_schema", {"world": {"w": 1}, "seed": 0})  # canonical order
    assert a != cache_key("body_schema", {"seed": 1, "world": {"w": 1}})
    assert a != cache_key("sensed_stream", {"seed": 0, "world": {"w": 1}})
    assert len(a) == 32 and int(a, 16) >= 0


def test_the_content_hash_sees_every_byte_and_dtype():
    p = _payload()
    h = content_hash(p)
    assert h == content_hash(_payload())
    q = _payload()
    q["state_dict"]["weight"][0, 0, 0] += 1e-7 * q["state_dict"]["weight"][0, 0, 0].abs().clamp_min(1)
    assert content_hash(q) != h
    q = _payload()
    q["state_dict"]["bias"] = q["state_dict"]["bias"].float()
    assert content_hash(q) != h
    q = _payload()
    q["touch_events"] = 13
    assert content_hash(q) != h


def test_round_trip(tmp_path):
    path = save_artifact(tmp_path / "a.pt", _payload(), kind="body_schema", key="k1")
    payload, header = load_artifact(path, kind="body_schema", key="k1")
    assert header["key"] == "k1" and header["kind"] == "body_schema"
    assert torch.equal(payload["state_dict"]["weight"], _payload()["state_dict"]["weight"])
    assert torch.load(path, weights_only=True)["touch_events"] == 12  # still a plain torch.save'd dict
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def _damage(path, damage):
    state = torch.load(path, weights_only=True)
    if damage == "exponent_byte":
        _flip_exponent_byte(path, state["state_dict"]["weight"])
    elif damage == "scaled":
        state["state_dict"]["weight"].mul_(2.0)
        torch.save(state, path)
    elif damage == "nan":  # written again with its hash recomputed: only the value check sees it
        header = state.pop(ARTIFACT)
        state["state_dict"]["weight"][1, 2, 0] = float("nan")
        torch.save({**state, ARTIFACT: {**header, "sha256": content_hash(state)}}, path)
    elif damage == "no_header":
        state.pop(ARTIFACT)
        torch.save(state, path)
    elif damage == "truncated":
        path.write_bytes(path.read_bytes()[:300])


DAMAGES = {"exponent_byte": "does not match its SHA-256", "scaled": "does not match its SHA-256",
           "nan": "state_dict.weight (1 NaN, 0 inf of 60) is not finite", "no_header": "is not a torchgf artifact",
           "truncated": "cannot be read"}


@pytest.mark.parametrize("damage", DAMAGES)
def test_a_damaged_artifact_is_refused_in_one_line(tmp_path, damage):
    path = save_artifact(tmp_path / "a.pt", _payload(), kind="body_schema", key="k1")
    _damage(path, damage)
    with pytest.raises(ArtifactError) as info:
        load_artifact(path, kind="body_schema", name="experiment.body_schema")
    assert DAMAGES[damage] in str(info.value) and "\n" not in str(info.value)
    assert "experiment.body_schema=" in str(info.value)


@pytest.mark.parametrize("damage", [*DAMAGES, "other_config"])
def test_a_damaged_cache_is_ignored_with_one_warning(tmp_path, damage, caplog):
    path = save_artifact(tmp_path / "mine.pt", _payload(), kind="body_schema", key="mine")
    if damage == "other_config":  # a cache file of another config copied over this config's name
        other = save_artifact(tmp_path / "other.pt", _payload(), kind="body_schema", key="other")
        shutil.copyfile(other, path)
    else:
        _damage(path, damage)
    with caplog.at_level(logging.WARNING, logger="torchgf"):
        assert load_cached(path, kind="body_schema", key="mine") is None
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 1 and "\n" not in lines[0] and str(path) in lines[0] and "rebuilding" in lines[0]
    if damage == "other_config":
        assert "another config" in lines[0]


def test_a_cache_of_another_kind_and_a_fifo_are_ignored(tmp_path, caplog):
    import os

    path = save_artifact(tmp_path / "a.pt", _payload(), kind="checkpoint", key="k")
    fifo = tmp_path / "fifo.pt"
    os.mkfifo(fifo)
    with caplog.at_level(logging.WARNING, logger="torchgf"):
        assert load_cached(path, kind="body_schema", key="k") is None
        assert load_cached(fifo, kind="body_schema", key="k") is None  # never opened: it would block
        assert load_cached(tmp_path / "absent.pt", kind="body_schema", key="k") is None  # silently: no cache yet
    assert len(caplog.records) == 2 and "not a regular file" in caplog.records[1].getMessage()


def test_a_non_finite_payload_is_not_written(tmp_path):
    bad = _payload()
    bad["state_dict"]["bias"][0] = float("inf")
    with pytest.raises(ArtifactError, match=r"state_dict.bias \(0 NaN, 1 inf of 5\) is not finite"):
        save_artifact(tmp_path / "a.pt", bad, kind="body_schema", key="k")
    assert not (tmp_path / "a.pt").exists()


def test_a_cache_that_cannot_be_written_warns_and_returns(tmp_path, caplog):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    with caplog.at_level(logging.WARNING, logger="torchgf"):
        assert save_cached(blocker / "cache" / "k.pt", _payload(), kind="body_schema", key="k") is False
    assert len(caplog.records) == 1 and "could not write" in caplog.records[0].getMessage()


def test_the_sensed_stream_cache_of_another_config_is_not_used(tmp_path, caplog):
    from torchgf.experiments import sensed_stream as sensed

    stream = {"explore": {"features": torch.rand(4, 3)}, "pixel_snr": {"light": 20.0, "dark": 5.0}}
    mine, other = tmp_path / f"{'a' * 32}.pt", tmp_path / f"{'b' * 32}.pt"
    assert sensed.save_cache(other, stream)
    assert torch.equal(sensed.load_cache(other)["explore"]["features"], stream["explore"]["features"])
    shutil.copyfile(other, mine)
    with caplog.at_level(logging.WARNING, logger="torchgf"):
        assert sensed.load_cache(mine) is None
    assert "another config" in caplog.records[0].getMessage()


def test_a_given_body_schema_that_fails_a_check_is_refused_by_name(tmp_path):
    from torchgf.experiments import body_schema_store as store
    from torchgf.models.body_schema import BodySchema

    model = BodySchema(6, 12, 16, n_motor_units=10, mode="full")
    path = store.save_body_schema(tmp_path / "body_schema.pt", {"model": model, "touch_events": 3}, key="k")
    assert store.load_body_schema(path, BodySchema(6, 12, 16, n_motor_units=10, mode="full"))["touch_events"] == 3
    state = torch.load(path, weights_only=True)
    name = next(k for k, v in state["state_dict"].items() if v.is_floating_point() and v.numel() > 1)
    state["state_dict"][name].mul_(3.0)
    torch.save(state, path)
    with pytest.raises(ArtifactError, match="body_schema=.*does not match its SHA-256"):
        store.load_body_schema(path, model)
    with pytest.raises(FileNotFoundError, match="body_schema=.*no such file"):
        store.load_body_schema(tmp_path / "absent.pt", model)


def test_read_body_schema_gives_the_saved_model_back(tmp_path):
    from torchgf.experiments import body_schema_store as store
    from torchgf.models.body_schema import BodySchema

    torch.manual_seed(0)
    model = BodySchema(6, 12, 16, n_motor_units=10, mode="full")
    with torch.no_grad():
        for p in model.parameters():
            p.uniform_(0.5, 1.0)  # above the stored form's 1e-6 threshold: every weight kept
    path = store.save_body_schema(tmp_path / "body_schema.pt", {"model": model, "touch_events": 3}, key="k")
    read = store.read_body_schema(path, n_motor_units=10, mode="full")
    assert isinstance(read, BodySchema) and (read.n_taxels, read.height, read.width) == (6, 12, 16)
    for name, value in model.state_dict().items():
        got = read.state_dict()[name]
        assert torch.equal(got, value) if torch.is_tensor(value) else got == value, name
    with pytest.raises(ArtifactError, match="does not fit this model"):
        store.read_body_schema(path)  # the default 100 motor units: not the file's 10
    other = save_artifact(tmp_path / "other.pt", _payload(), kind="sensed_stream", key="k")
    with pytest.raises(ArtifactError):
        store.read_body_schema(other)
