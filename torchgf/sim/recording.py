"""Recorded sensor streams: what a world produced, once, written to a file and read back for replay.

A recording holds the world's *noise-free* stream, event by event (reset, step, or an extra
observation such as a snapshot): the kind of event, the heading offset of an extra observation,
whether a move collided, the irradiance image (the rendered image before the camera's sensor),
the IR sensors' distances, the odometry and true pose, and the light state. The sensor models
(camera noise and gain, IR noise) are applied at replay, each from its own random stream, so one
recording serves every sensor setting.

File layout: the magic line ``TORCHGF-RECORDING\\n``, 8 bytes (little-endian) of header length,
the header (JSON: format version, world version, the world's settings, the arrays' names, dtypes
and shapes, and the SHA-256 of the payload), then the payload (the arrays' bytes in order).
A file of another format or world version, a truncated one or one whose payload does not match
its hash is refused with :class:`RecordingError`. Files are written atomically.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from torchgf.atomic_files import atomic_save

__all__ = ["FORMAT_VERSION", "Recording", "RecordingError", "check_recording", "read_recording", "recording_from_events",
           "recording_header", "write_recording"]

MAGIC = b"TORCHGF-RECORDING\n"
#: Bumped when the file layout changes.
FORMAT_VERSION = 1
#: The arrays of a recording, in payload order, with their dtypes.
FIELDS = {"kind": np.uint8, "heading_offset": np.float64, "collided": np.bool_, "irradiance": np.uint16,
          "ir_distance": np.float32, "odometry": np.float64, "pose": np.float64, "light_on": np.bool_}
#: Event kinds.
RESET, STEP, OBSERVE = 0, 1, 2
#: Irradiance is stored as ``round(irradiance * IRRADIANCE_SCALE)`` in uint16 (1/65 280 of full
#: scale: far below the shot noise of a full well of 20 000 e-).
IRRADIANCE_SCALE = 65280.0


class RecordingError(ValueError):
    """A recording that cannot be replayed here (format, version, truncation, hash, settings)."""


@dataclass
class Recording:
    """A world's stream: ``arrays`` by :data:`FIELDS` name (first axis: events), the world's
    ``settings`` (JSON-able) and ``world_version``."""

    arrays: dict[str, np.ndarray]
    settings: dict
    world_version: int

    def __len__(self) -> int:
        return int(self.arrays["kind"].shape[0])

    def check_event(self, index: int, kind: int, heading_offset: float) -> int:
        """``index`` if event ``index`` is of ``kind`` and ``heading_offset`` (rad), else a
        :class:`RecordingError` naming where the run diverged from the recording."""
        if index >= len(self):
            raise RecordingError(f"the recording ends after {index} events; this run asks for more")
        got_kind, got_offset = int(self.arrays["kind"][index]), float(self.arrays["heading_offset"][index])
        if got_kind != kind or got_offset != heading_offset:
            raise RecordingError(f"the run diverged from the recording at event {index}: recorded kind {got_kind}, "
                                 f"heading offset {got_offset}; asked kind {kind}, heading offset {heading_offset}")
        return index


def recording_from_events(events: list, settings: dict, world_version: int, image_shape: tuple[int, int]) -> Recording:
    """A :class:`Recording` of ``events``: tuples ``(kind, heading_offset, collided, irradiance
    (H, W) uint16 or None, ir_distance (8,), odometry (3,), pose (3,), light_on)``."""
    columns = list(zip(*events)) if events else [[]] * len(FIELDS)
    arrays = {}
    for (name, dtype), column in zip(FIELDS.items(), columns):
        if name == "irradiance":
            column = [np.zeros(image_shape, np.uint16) if c is None else c for c in column]
        shape = {"irradiance": image_shape, "ir_distance": (8,), "odometry": (3,), "pose": (3,)}.get(name, ())
        arrays[name] = np.stack(column).astype(dtype) if len(column) else np.zeros((0, *shape), dtype)
    return Recording(arrays=arrays, settings=settings, world_version=world_version)


def write_recording(path: str | Path, recording: Recording) -> Path:
    """Write ``recording`` atomically to ``path``; returns the path."""
    arrays = {name: np.ascontiguousarray(recording.arrays[name], dtype=dtype) for name, dtype in FIELDS.items()}
    n = len(recording)
    for name, a in arrays.items():
        if a.shape[0] != n:
            raise ValueError(f"recording array {name!r} has {a.shape[0]} events, expected {n}")
    payload = [a.tobytes() for a in arrays.values()]
    digest = hashlib.sha256()
    for chunk in payload:
        digest.update(chunk)
    header = {"format": "torchgf-khepera-recording", "format_version": FORMAT_VERSION,
              "world_version": int(recording.world_version), "settings": recording.settings, "events": n,
              "arrays": {name: {"dtype": np.dtype(a.dtype).str, "shape": list(a.shape)} for name, a in arrays.items()},
              "sha256": digest.hexdigest()}
    blob = json.dumps(header, sort_keys=True).encode()

    def writer(tmp: Path) -> None:
        with open(tmp, "wb") as f:
            f.write(MAGIC)
            f.write(len(blob).to_bytes(8, "little"))
            f.write(blob)
            for chunk in payload:
                f.write(chunk)

    return atomic_save(path, writer)


def _parse_header(path: Path, data: bytes) -> tuple[dict, int]:
    """The header of a recording's bytes ``data`` (at least the magic, the length and the header)
    and the payload's offset."""
    if not data.startswith(MAGIC):
        raise RecordingError(f"{path} is not a torchgf recording (its first bytes are {data[:len(MAGIC)]!r})")
    start = len(MAGIC) + 8
    if len(data) < start:
        raise RecordingError(f"{path} is truncated: {len(data)} bytes, shorter than its header")
    size = int.from_bytes(data[len(MAGIC):start], "little")
    if len(data) < start + size:
        raise RecordingError(f"{path} is truncated: its header needs {start + size} bytes, the file has {len(data)}")
    try:
        header = json.loads(data[start:start + size])
    except ValueError as err:
        raise RecordingError(f"{path}: unreadable header ({err})") from None
    return header, start + size


def recording_header(path: str | Path) -> dict:
    """The header of the recording at ``path`` (format and world version, settings, arrays, the
    payload's SHA-256), read without the payload (the payload is not verified here)."""
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"no recording at {path}")
    with open(path, "rb") as f:
        start = f.read(len(MAGIC) + 8)
        complete = start.startswith(MAGIC) and len(start) == len(MAGIC) + 8
        return _parse_header(path, start + f.read(int.from_bytes(start[len(MAGIC):], "little") if complete else 0))[0]


def _check_header(path: Path, header: dict, offset: int, file_size: int, world_version: int) -> None:
    """The checks of a recording that need no payload: format and world version, and the size."""
    if header.get("format_version") != FORMAT_VERSION:
        raise RecordingError(f"{path} has format version {header.get('format_version')}, this torchgf reads "
                             f"version {FORMAT_VERSION}")
    if header.get("world_version") != world_version:
        raise RecordingError(f"{path} was recorded by world version {header.get('world_version')}, this world is "
                             f"version {world_version}: record it again")
    expected = offset + sum(int(np.prod(spec["shape"])) * np.dtype(spec["dtype"]).itemsize
                            for spec in header["arrays"].values())
    if file_size != expected:
        raise RecordingError(f"{path} is truncated or padded: expected {expected} bytes, the file has {file_size}")


def check_recording(path: str | Path, *, world_version: int) -> dict:
    """The header of the recording at ``path`` after every check that :func:`read_recording` makes
    except the payload's hash (format and world version, truncation), without reading the
    payload: for a caller that replays a stream derived from the recording and keyed by its hash."""
    path = Path(path)
    header = recording_header(path)
    with open(path, "rb") as f:
        start = f.read(len(MAGIC) + 8)
    offset = len(start) + int.from_bytes(start[len(MAGIC):], "little")
    _check_header(path, header, offset, path.stat().st_size, world_version)
    return header


def read_recording(path: str | Path, *, world_version: int) -> Recording:
    """Read and verify a recording written by :func:`write_recording` for ``world_version``."""
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"no recording at {path}")
    data = path.read_bytes()
    header, offset = _parse_header(path, data)
    _check_header(path, header, offset, len(data), world_version)
    arrays = {}
    digest = hashlib.sha256(memoryview(data)[offset:])
    if digest.hexdigest() != header["sha256"]:
        raise RecordingError(f"{path}: the payload's SHA-256 does not match its header (a corrupted file)")
    for name in FIELDS:
        spec = header["arrays"][name]
        count = int(np.prod(spec["shape"]))
        a = np.frombuffer(data, dtype=np.dtype(spec["dtype"]), count=count, offset=offset).reshape(spec["shape"])
        arrays[name] = a
        offset += a.nbytes
    return Recording(arrays=arrays, settings=header["settings"], world_version=header["world_version"])
