"""Recorded sensor streams: a replay gives the live run's observations, and a recording that does
not belong to this world (version, settings, truncation, corruption, another run) is refused."""

import json
import math

import numpy as np
import pytest
import torch

from torchgf.sim.khepera.world import WORLD_VERSION
from torchgf.sim.recording import (MAGIC, Recording, RecordingError, check_recording, read_recording, recording_header,
                                  write_recording)


def _drive(world, steps=40):
    from torchgf.sim.khepera.world import RandomExploration

    policy = RandomExploration(world.robot, seed=world.exploration_seed)
    obs = [world.reset()]
    world.light_switch_probability = 0.1
    for k in range(steps):
        obs.append(world.step(policy(obs[-1].ir)))
        if k % 10 == 0:
            obs.extend(world.observe(heading_offset=2 * math.pi * s / 4) for s in range(1, 4))
    world.light_switch_probability = 0.0
    return obs


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    from torchgf.sim.khepera.world import KheperaWorld

    path = tmp_path_factory.mktemp("recording") / "stream.tgfrec"
    with KheperaWorld(seed=4, record=True) as world:
        live = _drive(world)
        world.save_recording(path)
    return path, live


def test_replay_gives_the_live_observations(recorded):
    from torchgf.sim.khepera.world import KheperaWorld

    path, live = recorded
    world = KheperaWorld(seed=4, replay=str(path))
    replayed = _drive(world)
    assert len(replayed) == len(live)
    for a, b in zip(live, replayed):
        for name in ("image", "ir", "odometry", "pose"):
            assert torch.equal(getattr(a, name), getattr(b, name)), name
        assert (a.light_on, a.collided, a.brightness) == (b.light_on, b.collided, b.brightness)


def test_replay_applies_its_own_sensor_models(recorded):
    """One recording serves every sensor setting: a noise-free IR model gives the response curve of
    the recorded distances, and a camera of another gain scales the image."""
    from torchgf.sim.camera import ImageSensor
    from torchgf.sim.khepera.world import KheperaWorld

    path, live = recorded
    world = KheperaWorld(seed=4, replay=str(path), ir_noise_scale=0.0,
                         camera_sensor=ImageSensor(gain=0.5, read_noise_electrons=0.0))
    obs = world.reset()
    rec = read_recording(path, world_version=WORLD_VERSION)
    torch.testing.assert_close(obs.ir, world.robot.ir_response(torch.from_numpy(rec.arrays["ir_distance"][0].copy())))
    assert obs.brightness == pytest.approx(0.5 * live[0].brightness, abs=1 / 255)


def test_other_settings_are_refused(recorded):
    from torchgf.sim.khepera.world import KheperaWorld

    path, _ = recorded
    with pytest.raises(RecordingError, match=r"seed=4 \(here 5\)"):
        KheperaWorld(seed=5, replay=str(path))
    with pytest.raises(RecordingError, match="scene"):
        KheperaWorld(seed=4, scene="textured", replay=str(path))


def test_a_diverging_run_is_refused(recorded):
    from torchgf.sim.khepera.world import KheperaWorld

    path, _ = recorded
    world = KheperaWorld(seed=4, replay=str(path))
    world.reset()
    with pytest.raises(RecordingError, match="diverged .* event 1"):
        world.observe(heading_offset=0.3)  # the recording has a step here


def test_a_run_longer_than_the_recording_is_refused(recorded):
    from torchgf.sim.khepera.world import KheperaWorld

    path, live = recorded
    world = KheperaWorld(seed=4, replay=str(path))
    _drive(world)
    with pytest.raises(RecordingError, match=f"ends after {len(live)} events"):
        world.step(torch.zeros(2))


def test_truncated_and_corrupted_files_are_refused(recorded, tmp_path):
    path, _ = recorded
    data = path.read_bytes()
    for cut in (10, 40, len(data) // 2, len(data) - 1):
        short = tmp_path / f"cut{cut}.tgfrec"
        short.write_bytes(data[:cut])
        with pytest.raises(RecordingError, match="truncated"):
            read_recording(short, world_version=WORLD_VERSION)
        with pytest.raises(RecordingError, match="truncated"):  # without reading the payload
            check_recording(short, world_version=WORLD_VERSION)
        if cut < 40:  # within the header: the header alone is refused too
            with pytest.raises(RecordingError, match="truncated"):
                recording_header(short)
    assert recording_header(path) == json.loads(data[len(MAGIC) + 8:len(MAGIC) + 8 + int.from_bytes(
        data[len(MAGIC):len(MAGIC) + 8], "little")])
    flipped = bytearray(data)
    flipped[-5] ^= 0xFF
    bad = tmp_path / "flipped.tgfrec"
    bad.write_bytes(bytes(flipped))
    with pytest.raises(RecordingError, match="SHA-256"):
        read_recording(bad, world_version=WORLD_VERSION)
    other = tmp_path / "other.bin"
    other.write_bytes(b"PK\x03\x04" + data[4:])
    with pytest.raises(RecordingError, match="not a torchgf recording"):
        read_recording(other, world_version=WORLD_VERSION)
    with pytest.raises(RecordingError, match="no recording"):
        read_recording(tmp_path / "missing.tgfrec", world_version=WORLD_VERSION)


def test_another_world_version_is_refused(recorded, tmp_path):
    from torchgf.sim.khepera.world import KheperaWorld

    path, _ = recorded
    rec = read_recording(path, world_version=WORLD_VERSION)
    old = tmp_path / "old.tgfrec"
    write_recording(old, Recording(arrays=rec.arrays, settings=rec.settings, world_version=WORLD_VERSION - 1))
    with pytest.raises(RecordingError, match=f"world version {WORLD_VERSION - 1}"):
        KheperaWorld(seed=4, replay=str(old))
    with pytest.raises(RecordingError, match=f"world version {WORLD_VERSION - 1}"):
        check_recording(old, world_version=WORLD_VERSION)
    assert check_recording(path, world_version=WORLD_VERSION) == recording_header(path)


def test_a_recording_with_the_earlier_camera_setting_names_replays(recorded, tmp_path):
    """camera_width / camera_height / camera_fov were renamed image_width / image_height /
    horizontal_fov_deg: a recording that holds the old names replays the same observations, and
    one whose old-named value differs is refused under the new name."""
    from torchgf.sim.khepera.world import RENAMED_SETTINGS, KheperaWorld

    path, live = recorded
    rec = read_recording(path, world_version=WORLD_VERSION)
    settings = {next((o for o, n in RENAMED_SETTINGS.items() if n == k), k): v for k, v in rec.settings.items()}
    assert set(RENAMED_SETTINGS) <= set(settings)
    old = tmp_path / "old_names.tgfrec"
    write_recording(old, Recording(arrays=rec.arrays, settings=settings, world_version=WORLD_VERSION))
    replayed = _drive(KheperaWorld(seed=4, replay=str(old)))
    for a, b in zip(live, replayed):
        np.testing.assert_array_equal(a.image.numpy(), b.image.numpy())
    settings["camera_fov"] = 45.0
    write_recording(old, Recording(arrays=rec.arrays, settings=settings, world_version=WORLD_VERSION))
    with pytest.raises(RecordingError, match="horizontal_fov_deg=45.0"):
        KheperaWorld(seed=4, replay=str(old))


def test_write_read_round_trip(tmp_path):
    """Every array and the settings come back bit for bit (independent of any world)."""
    from torchgf.sim.recording import FIELDS, recording_from_events

    rng = np.random.default_rng(0)
    events = [(int(rng.integers(3)), float(rng.normal()), bool(rng.random() < 0.5),
               rng.integers(0, 65280, (6, 8)).astype(np.uint16), rng.random(8).astype(np.float32),
               rng.normal(size=3), rng.normal(size=3), bool(rng.random() < 0.5)) for _ in range(7)]
    rec = recording_from_events(events, {"seed": 3, "scene": "office"}, 9, (6, 8))
    write_recording(tmp_path / "r.tgfrec", rec)
    back = read_recording(tmp_path / "r.tgfrec", world_version=9)
    assert back.settings == rec.settings and len(back) == 7
    for name in FIELDS:
        np.testing.assert_array_equal(back.arrays[name], rec.arrays[name])
    np.testing.assert_array_equal(back.arrays["irradiance"][3], events[3][3])
