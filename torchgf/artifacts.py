"""The artifact store: what torchgf writes and later reads back proves what it is.

An artifact is a dict saved with ``torch.save`` (so ``torch.load(path, weights_only=True)`` still
reads it, and its entries stay where they were), with one entry added, ``"artifact"``, its header:

- ``kind``: what it is (``"body_schema"``, ``"multi_joint_body_schema"``, ``"checkpoint"``,
  ``"sensed_stream"``, ``"eit_sheet"``);
- ``key``: :func:`cache_key` of everything the artifact depends on (the config that learned it,
  the seed, the versions and sources), the one cache-key function of torchgf;
- ``sha256``: :func:`content_hash` of every other entry (tensor bytes, dtypes, shapes, plain
  values), since ``torch.load`` does not verify the archive's CRC: a flipped byte, a scaled
  tensor or an edited entry changes it.

:func:`load_artifact` verifies the kind, the key (when given), the hash, and that every stored
floating-point value is finite, and raises :class:`ArtifactError` (one line naming the file and
the reason) otherwise. A cache (:func:`load_cached`) whose file fails any check is ignored with
one warning line and rebuilt; :func:`save_cached` keeps going with one warning line when the
cache cannot be written (a full disk, a read-only folder): the caller's own copy (in the run
folder) is what counts. The payload is generic: any nesting of dicts, lists, tuples, tensors
(strided or sparse COO) and plain values. Recordings (:mod:`torchgf.sim.recording`) carry their
own header with the payload's SHA-256.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import stat
from pathlib import Path
from typing import Any, Callable, Mapping

import torch
from torch import Tensor

from torchgf.atomic_files import atomic_torch_save

__all__ = ["ARTIFACT", "ArtifactError", "FORMAT", "cache_file", "cache_key", "content_hash", "first_non_finite",
           "load_artifact", "load_cached", "save_artifact", "save_cached"]

log = logging.getLogger("torchgf")

#: The header's entry in a saved dict.
ARTIFACT = "artifact"
#: Bumped when the header's fields or the content hash change.
FORMAT = 1
#: Hex digits of a cache key (128 bits): file names stay short, collisions stay out of reach.
KEY_DIGITS = 32


class ArtifactError(ValueError):
    """An artifact that cannot be used: unreadable, of another kind or config, altered, or not finite."""


def cache_key(kind: str, record: Mapping[str, Any]) -> str:
    """The key of an artifact of ``kind`` built from ``record`` (JSON-able: settings, seed,
    versions, digests), a hex SHA-256 prefix of its canonical JSON."""
    text = json.dumps({"kind": kind, "record": record}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:KEY_DIGITS]


def cache_file(folder: str | os.PathLike, key: str, prefix: str = "") -> Path:
    """``folder/<prefix><key>.pt`` (``~`` expanded)."""
    return Path(folder).expanduser() / f"{prefix}{key}.pt"


def _feed(digest, obj: Any) -> None:
    if isinstance(obj, Tensor):
        t = obj.detach()
        if t.layout == torch.sparse_coo:
            t = t.coalesce()
            digest.update(f"S{t.dtype}{tuple(t.shape)};".encode())
            _feed(digest, t.indices())
            _feed(digest, t.values())
            return
        if t.layout != torch.strided:
            t = t.to_dense()
        digest.update(f"T{t.dtype}{tuple(t.shape)};".encode())
        flat = t.cpu().contiguous().reshape(-1)
        if flat.numel():
            digest.update(memoryview(flat.view(torch.uint8).numpy()))
    elif isinstance(obj, Mapping):
        digest.update(f"D{len(obj)};".encode())
        for key in sorted(obj, key=repr):
            digest.update(f"{key!r}:".encode())
            _feed(digest, obj[key])
    elif isinstance(obj, (list, tuple)):
        digest.update(f"L{len(obj)};".encode())
        for item in obj:
            _feed(digest, item)
    elif isinstance(obj, (bytes, bytearray)):
        digest.update(f"B{len(obj)};".encode())
        digest.update(obj)
    else:  # str, int, float, bool, None, torch.Size, dtypes: their repr is exact
        digest.update(f"V{type(obj).__name__}:{obj!r};".encode())


def content_hash(payload: Mapping[str, Any]) -> str:
    """The hex SHA-256 of ``payload``'s content: every tensor's dtype, shape and bytes, every plain
    value, in a canonical order (dict keys sorted)."""
    digest = hashlib.sha256()
    _feed(digest, payload)
    return digest.hexdigest()


def first_non_finite(obj: Any, where: str = "") -> str | None:
    """Where ``obj`` first holds a NaN or an infinity (``"a.b[2] (1 NaN, 0 inf of 12)"``), or None."""
    if isinstance(obj, Tensor):
        t = obj.detach()
        if t.layout == torch.sparse_coo:
            t = t.coalesce().values()
        if (t.is_floating_point() or t.is_complex()) and t.numel() and not bool(torch.isfinite(t).all()):
            return f"{where or 'the tensor'} ({int(torch.isnan(t).sum())} NaN, {int(torch.isinf(t).sum())} inf of {t.numel()})"
        return None
    if isinstance(obj, float):
        return None if math.isfinite(obj) else f"{where or 'the value'} ({obj})"
    if isinstance(obj, Mapping):
        for key, value in obj.items():
            found = first_non_finite(value, f"{where}.{key}" if where else str(key))
            if found:
                return found
    elif isinstance(obj, (list, tuple)):
        for i, value in enumerate(obj):
            found = first_non_finite(value, f"{where}[{i}]")
            if found:
                return found
    return None


def save_artifact(path: str | os.PathLike, payload: Mapping[str, Any], *, kind: str, key: str) -> Path:
    """Write ``payload`` with its header (kind, key, content hash) to ``path`` atomically.

    A payload holding a non-finite value is refused (``ArtifactError``): it could not be read back.
    """
    if ARTIFACT in payload:
        raise ValueError(f"an artifact's payload may not hold the entry {ARTIFACT!r} (its header)")
    bad = first_non_finite(payload)
    if bad:
        raise ArtifactError(f"refusing to write the {kind} {path}: {bad} is not finite")
    header = {"format": FORMAT, "kind": kind, "key": key, "sha256": content_hash(payload)}
    return atomic_torch_save({**payload, ARTIFACT: header}, path)


def load_artifact(path: str | os.PathLike, *, kind: str, key: str | None = None, name: str | None = None,
                  map_location: Any = "cpu") -> tuple[dict, dict]:
    """``(payload, header)`` of the artifact at ``path`` after every check (a regular file, a
    torchgf artifact of ``kind``, of ``key`` when given, whose content matches its SHA-256 and
    whose floating-point values are all finite); else :class:`ArtifactError` (``FileNotFoundError``
    for a missing file) naming ``name`` (the argument it came from) or the path."""
    path = Path(path).expanduser()
    what = f"{name}={str(path)!r}" if name else str(path)
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        raise FileNotFoundError(f"{what}: no such file") from None
    except OSError as exc:
        raise ArtifactError(f"{what} cannot be read ({exc.strerror or exc})") from None
    if not stat.S_ISREG(mode):  # a FIFO would block torch.load, a device would never end
        raise ArtifactError(f"{what} is not a regular file")
    try:
        data = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as exc:  # torch.load's errors vary with the damage
        first = str(exc).strip().splitlines()
        raise ArtifactError(f"{what} cannot be read as a torchgf {kind} ({type(exc).__name__}"
                            f"{': ' + first[0][:200] if first else ''})") from None
    header = data.get(ARTIFACT) if isinstance(data, dict) else None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise ArtifactError(f"{what} is not a torchgf artifact of format {FORMAT} (no header: written by "
                            f"another program or an older torchgf)")
    if header.get("kind") != kind:
        raise ArtifactError(f"{what} holds a {header.get('kind')!r}, not a {kind}")
    payload = {k: v for k, v in data.items() if k != ARTIFACT}
    if header.get("sha256") != content_hash(payload):
        raise ArtifactError(f"{what}: its content does not match its SHA-256 (a damaged or edited file)")
    if key is not None and header.get("key") != key:
        raise ArtifactError(f"{what} was built for another config (key {header.get('key')!r}, this run's {key!r})")
    bad = first_non_finite(payload)
    if bad:
        raise ArtifactError(f"{what}: {bad} is not finite")
    return payload, header


def _warn(message: str) -> None:
    log.warning("%s", message)


def load_cached(path: str | os.PathLike | None, *, kind: str, key: str, map_location: Any = "cpu",
                warn: Callable[[str], None] = _warn) -> dict | None:
    """The payload of a cache file, or None when there is none or it fails a check of
    :func:`load_artifact` (then ``warn`` gets one line naming the file and why, and the caller
    rebuilds it)."""
    if path is None:
        return None
    path = Path(path).expanduser()
    if not os.path.lexists(path):
        return None
    try:
        return load_artifact(path, kind=kind, key=key, map_location=map_location)[0]
    except (ArtifactError, OSError) as exc:
        warn(f"ignored a cached {kind}: {exc}; rebuilding it")
        return None


def save_cached(path: str | os.PathLike | None, payload: Mapping[str, Any], *, kind: str, key: str,
                warn: Callable[[str], None] = _warn) -> bool:
    """Write a cache file (:func:`save_artifact`); a failure to write (a full disk, a read-only
    folder) gives ``warn`` one line and returns False instead of raising."""
    if path is None:
        return False
    try:
        save_artifact(path, payload, kind=kind, key=key)
    except OSError as exc:
        warn(f"could not write the cached {kind} {path} ({exc.strerror or exc}); it is rebuilt next time")
        return False
    return True
