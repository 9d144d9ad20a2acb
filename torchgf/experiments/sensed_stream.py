"""The sensed stream of ``gating_light_dark``: what the model's senses make of a world's run, phase
by phase, and its cache beside a recording.

:func:`collect` drives a :class:`~torchgf.sim.khepera.world.KheperaWorld` (live, or replaying a
recording) through the experiment's three phases and passes every observation through the model's
senses (:meth:`~torchgf.models.SpatialLearningModel.sense`: Gabor features, scaled proximity,
brightness) in batches. The world's stream does not depend on the model's learning: the
exploration policy reads only the IR sensors, and where snapshots are taken depends only on the
idiothetic place cells, which :func:`collect` grows on a copy of the model's. So the whole stream
can be sensed first and the model run on it afterwards, each phase batched where nothing learns.

A replay's sensed stream is the same for every setting of the gating network or the place code:
the sensor models (camera noise and gain, IR noise, from the seed's own random streams) and the
Gabor bank are its first stage. :func:`cache_path` names a cache file beside the recording, keyed
by everything that first stage depends on: the recording's payload hash, the seed, the world's and
the exploration's settings, the phase lengths, the Gabor bank, the idiothetic place cells'
settings, the dtype, and the source code of the modules that compute it (the world, its sensor
models, the Gabor bank and this module), so that a code change there cannot reuse a stale cache.
A sweep over gate settings therefore senses a recording once and then runs the model only.

The stream is a dict of phases (``"explore"``, ``"learn"``, ``"light"``, ``"dark"``), each a dict of
CPU tensors with time first: ``features (T, D)``, ``proximity (T, 8)``, ``brightness (T,)``,
``ir (T, 8)`` (the IR readings), ``odometry (T, 3)`` and ``pose (T, 3)`` (m, m, rad), ``light_on
(T,)``; ``"explore"`` adds ``new_location (T,)`` and the snapshots' ``snapshot_features (L * S, D)``,
``snapshot_proximity (L * S, 8)`` and ``snapshot_odometry (L * S, 3)`` (``S`` per new location, in
order; the odometry turns along with each snapshot's heading); ``"pixel_snr"`` holds the
camera's measured pixel SNR (lit, dark).
"""

from __future__ import annotations

import copy
import hashlib
import math
import sys
from pathlib import Path

import torch
from tqdm import tqdm

from torchgf.atomic_files import atomic_torch_save
from torchgf.artifacts import cache_key, load_cached, save_cached
from torchgf.sim.recording import recording_header

__all__ = ["CHUNK", "cache_path", "collect", "load_cache", "save_cache"]

#: Observations sensed (and model steps run) per batch: large enough that per-call overhead
#: vanishes, small enough that a chunk's place-cell terms stay a few MiB.
CHUNK = 256
#: Bumped when the layout of a cached stream changes.
CACHE_VERSION = 2
KIND = "sensed_stream"
#: The modules whose code computes a sensed stream (their source is part of the cache key).
_SOURCES = ("torchgf.sim.khepera.world", "torchgf.sim.khepera.observation", "torchgf.sim.image_sensor",
            "torchgf.robots.khepera", "torchgf.vision.gabor", "torchgf.functional.sensory_cells", __name__)


class _Sensed:
    """Observations of one phase, sensed by the model in batches of :data:`CHUNK` as they arrive."""

    def __init__(self, model) -> None:
        self.model = model
        self.pending: list = []
        self.parts: dict[str, list] = {k: [] for k in ("features", "proximity", "brightness", "ir", "odometry",
                                                         "pose", "light_on")}

    def add(self, obs) -> None:
        self.pending.append(obs)
        if len(self.pending) == CHUNK:
            self._flush()

    def _flush(self) -> None:
        if not self.pending:
            return
        obs, self.pending = self.pending, []
        ir = torch.stack([o.ir for o in obs])
        features, proximity, brightness = self.model.sense(torch.stack([o.image for o in obs]), ir)
        for name, value in (("features", features), ("proximity", proximity), ("brightness", brightness),
                            ("ir", ir), ("odometry", torch.stack([o.odometry for o in obs])),
                            ("pose", torch.stack([o.pose for o in obs])),
                            ("light_on", torch.tensor([o.light_on for o in obs]))):
            self.parts[name].append(value.cpu())

    def result(self) -> dict:
        self._flush()
        return {k: torch.cat(v) for k, v in self.parts.items()}


def explore_walk(cfg, world, model, policy, on_step, on_snapshot, progress: bool = False) -> tuple[list[bool], object]:
    """The exploration phase's walk: ``cfg.explore_steps`` steps of ``policy`` on ``world`` from its
    reset, and at each new location (as a copy of the model's path integration decides it, so as
    the model's will) a snapshot of ``cfg.views_per_place`` headings. Calls ``on_step(obs)`` for
    every step and ``on_snapshot(obs, position)`` for every snapshot (``position``: the odometry
    ``(2,)`` of its location); returns whether each step was at a new location, and the last
    observation (the next phase steps on from it)."""
    locations = copy.deepcopy(model.path_integration)
    locations.reset_state()
    dev = locations.centres.device
    obs = world.reset()
    new = []
    for _ in tqdm(range(cfg.explore_steps), desc="exploration", leave=False, disable=not progress):
        obs = world.step(policy(obs.ir))
        position = obs.odometry[:2].to(dev)
        new.append(locations.is_new(position))
        if new[-1]:
            locations.create(position)
            for s in range(cfg.views_per_place):
                on_snapshot(world.observe(heading_offset=2 * math.pi * s / cfg.views_per_place), position)
        on_step(obs)
    return new, obs


@torch.no_grad()
def collect(cfg, world, model, policy, seed: int, progress: bool = False) -> dict:
    """Drive ``world`` through the three phases of ``cfg`` and sense every observation with
    ``model`` (nothing learns here; ``seed`` seeds the pixel-SNR measurement); returns the sensed
    stream (the module's docstring)."""
    steps, snapshots = _Sensed(model), _Sensed(model)
    new, obs = explore_walk(cfg, world, model, policy, steps.add, lambda obs, position: snapshots.add(obs), progress)
    stream = {"explore": steps.result()}
    snaps = snapshots.result()
    stream["explore"].update(new_location=torch.tensor(new), snapshot_features=snaps["features"],
                             snapshot_proximity=snaps["proximity"], snapshot_odometry=snaps["odometry"])
    world.light_switch_probability = cfg.light_switch_probability
    steps = _Sensed(model)
    for _ in tqdm(range(cfg.learn_steps), desc="gate learning (sensing)", leave=False, disable=not progress):
        obs = world.step(policy(obs.ir))
        steps.add(obs)
    world.light_switch_probability = 0.0
    stream["learn"] = steps.result()
    for cond, light_on in (("light", True), ("dark", False)):
        world.set_light(light_on)
        steps = _Sensed(model)
        for _ in tqdm(range(cfg.eval_steps), desc=f"evaluation, light {'on' if light_on else 'off'}", leave=False,
                      disable=not progress):
            obs = world.step(policy(obs.ir))
            steps.add(obs)
        stream[cond] = steps.result()
    snr_gen = torch.Generator().manual_seed(seed)  # its own stream: the run's streams stay untouched
    stream["pixel_snr"] = {cond: world.camera_sensor.pixel_snr(world.last_irradiance, illumination, snr_gen)
                           for cond, illumination in (("light", 1.0), ("dark", world.dark_illumination))}
    return stream


def _source_digest() -> str:
    digest = hashlib.sha256()
    for name in _SOURCES:
        __import__(name)
        digest.update(Path(sys.modules[name].__file__).read_bytes())
    return digest.hexdigest()


def cache_path(recording: str | Path, *, seed: int, settings: dict, model) -> Path:
    """The cache file of the sensed stream of ``recording`` replayed with ``seed``, the experiment
    ``settings`` that shape the stream (JSON-able: world, exploration, phase lengths) and
    ``model``'s first stage: ``<recording>.sensed/<key>.pt``."""
    header = recording_header(recording)
    key = {"version": CACHE_VERSION, "recording_sha256": header["sha256"], "world_version": header["world_version"],
           "seed": int(seed), "settings": settings, "gabor": model.gabor.extra_repr(),
           "image_features": model.view_cells.n_inputs, "dtype": str(model.gabor.kernels.dtype),
           "place_sigma": model.path_integration.sigma,
           "place_creation_threshold": model.path_integration.creation_threshold, "sources": _source_digest()}
    return Path(f"{recording}.sensed") / f"{cache_key(KIND, key)}.pt"


def save_cache(path: Path, stream: dict) -> bool:
    """Write ``stream`` to ``path`` atomically, keyed by the file's name (:func:`cache_path`); a
    cache that cannot be written is left out with a warning (returns False)."""
    return save_cached(path, {"version": CACHE_VERSION, "stream": stream}, kind=KIND, key=Path(path).stem)


def load_cache(path: Path) -> dict | None:
    """The cached stream at ``path``, or None when there is none (or it fails a check of
    :func:`torchgf.artifacts.load_artifact`: it is then sensed again and rewritten)."""
    data = load_cached(path, kind=KIND, key=Path(path).stem)
    if data is None:
        return None
    if data.get("version") != CACHE_VERSION or not isinstance(data.get("stream"), dict):
        return None
    return data["stream"]
