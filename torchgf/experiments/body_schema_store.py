"""The learned body schema as an artifact: every learning run saves HE (the BodySchema's
state_dict, loadable with ``torch.load(..., weights_only=True)``, written atomically), and the
body-schema experiments reuse it: from a given file, or from a cache keyed by a hash of
everything the learning depends on (world, model, learning settings, seed, torchgf's version),
so that Experiments 2 and 3 learn HE once per config instead of once per run.

HE is stored as what was learned (:mod:`torchgf.experiments.sparse_weights`: the weights above
1e-6 of the largest, as int32 flat index + float32 value; 47 MB instead of 737 MB for Exp. 1),
and a run that learns evaluates that stored form too, so that learning and loading give the same
metrics. Each run writes the file once: the run folder's copy is a hard link to the cache's.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
from pathlib import Path

import torch

from torchgf.experiments import jaco_protocol as P
from torchgf.experiments import sparse_weights
from torchgf.experiments.io import atomic_torch_save

log = logging.getLogger("torchgf")

FILE_NAME = "body_schema.pt"
# the learning settings that change the learned (gated) HE; the comparisons and evaluations do not
_LEARNING_KEYS = ("n_events", "p_touch", "batch_size", "touch_max_phi_deg", "touch_threshold", "false_touch_rate")
# the model's settings that only read the learned HE (denoising, mask, TE, TH) and leave it as it was learned:
# every other model setting (and any new one) is part of the key
_READOUT_KEYS = ("readout",)


def _plain(node) -> dict:
    return dataclasses.asdict(node) if dataclasses.is_dataclass(node) else dict(node)


def learning_key(cfg, seed: int) -> str:
    """A hex digest of what the learned HE depends on (``cfg`` holds world, model, vision and
    learning): the readout's settings are left out (changing them reads the same HE), the
    target locator's are in (it places the teaching field of every touch)."""
    from torchgf import __version__

    learning = _plain(cfg.learning)
    model = {k: v for k, v in _plain(cfg.model).items() if k not in _READOUT_KEYS}
    vision = getattr(cfg, "vision", None)  # the locator finds the touched target HE learns to predict
    record = {"world": _plain(cfg.world), "model": model, "seed": int(seed), "torchgf": __version__,
              "learning": {k: learning[k] for k in _LEARNING_KEYS}, "vision": None if vision is None else _plain(vision)}
    text = json.dumps(record, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def save_body_schema(path: str | Path, learned: dict, key: str) -> Path:
    """Save the gated model of ``learned`` (a :func:`jaco_protocol.learn_body_schema` dict):
    ``{"state_dict", "key", "n_taxels", "height", "width", "touch_events", "false_touch_rate"}``."""
    model = learned["model"]
    state = {"state_dict": sparse_weights.encode_state_dict(model.state_dict()), "key": key, "n_taxels": model.n_taxels, "height": model.height,
             "width": model.width, "touch_events": int(learned["touch_events"]),
             "false_touch_rate": learned.get("false_touch_rate")}
    return atomic_torch_save(state, path)


def load_body_schema(path: str | Path, model) -> dict:
    """Load a saved body schema into ``model`` (built for the same world); returns the saved record.
    A file of another size or a foreign object is refused by name."""
    path = Path(path).expanduser()
    try:
        state = torch.load(path, map_location=model.motor.centers.device, weights_only=True)
    except FileNotFoundError:
        raise FileNotFoundError(f"body_schema={str(path)!r}: no such file (a body_schema.pt written by a learning run)") from None
    except Exception as exc:
        raise ValueError(f"body_schema={str(path)!r} is not a saved body schema: {exc}") from exc
    if not isinstance(state, dict) or "state_dict" not in state:
        raise ValueError(f"body_schema={str(path)!r} is not a saved body schema (no 'state_dict' in it)")
    sizes = tuple(state.get(k) for k in ("n_taxels", "height", "width"))
    if sizes != (model.n_taxels, model.height, model.width):
        raise ValueError(f"body_schema={str(path)!r} was learned for (taxels, height, width) = {sizes}, "
                         f"this world has {(model.n_taxels, model.height, model.width)}")
    model.load_state_dict(sparse_weights.decode_state_dict(state["state_dict"], model.motor.centers.device))
    return state


def _evaluate_as_stored(learned: dict, eval_truths: dict) -> None:
    """Give the learned model the weights its file holds (the stored form drops the weights under
    1e-6 of the largest), and measure its final IoU again, as a run that loads it does."""
    model = learned["model"]
    stored = sparse_weights.encode_state_dict(model.state_dict())
    model.load_state_dict(sparse_weights.decode_state_dict(stored, model.motor.centers.device))
    learned["final_iou"] = {**learned["final_iou"], "touch_gated": P.schema_iou(model, eval_truths)}


def _link_or_save(source: Path, path: Path, learned: dict, key: str) -> None:
    """``path`` as a hard link to ``source`` (one file on the disk), or a saved copy where no link
    can be made (another file system)."""
    tmp = path.with_name(f".{path.name}.link-{os.getpid()}")
    try:
        os.link(source, tmp)
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)
        save_body_schema(path, learned, key)


def learned_body_schema(world, cfg, seed: int, device, run_dir: Path, extra_angles_deg=(), *, body_schema=None,
                        cache_dir=None, always_learn: bool = False):
    """The body schema an experiment runs with: loaded from ``body_schema`` (a path), else from
    ``cache_dir`` when this config learned it before, else learned (and stored there). It is
    always saved as ``run_dir/body_schema.pt``. The world's sensor noise is reseeded afterwards,
    so that what follows reads the same whichever way the model came.

    Returns (the :func:`jaco_protocol.learn_body_schema` dict, with ``curves`` only when learned
    here, and {angle: true skin silhouette}).
    """
    key = learning_key(cfg, seed)
    cached = Path(cache_dir).expanduser() / f"{key}.pt" if cache_dir else None
    source = body_schema if body_schema else (cached if cached is not None and cached.is_file() and not always_learn else None)
    run_file = Path(run_dir) / FILE_NAME
    if source is None:
        learned, truths = P.learn_in_world(world, cfg, seed, device, extra_angles_deg)
        _evaluate_as_stored(learned, {float(a): truths[float(a)] for a in cfg.learning.eval_angles_deg})
        if cached is not None:
            save_body_schema(cached, learned, key)
            _link_or_save(cached, run_file, learned, key)
        else:
            save_body_schema(run_file, learned, key)
    else:
        angles = sorted({float(a) for a in cfg.learning.eval_angles_deg} | {float(a) for a in extra_angles_deg})
        truths = P.true_skin_silhouettes(world, angles)
        model = P.make_model(cfg.model, world, cfg.learning, device)
        state = load_body_schema(source, model)
        log.info("body schema loaded from %s (not learned again)", source)
        eval_truths = {float(a): truths[float(a)] for a in cfg.learning.eval_angles_deg}
        learned = {"model": model, "curves": None, "final_iou": {"touch_gated": P.schema_iou(model, eval_truths)},
                   "touch_events": state.get("touch_events"), "false_touch_rate": state.get("false_touch_rate")}
        _link_or_save(Path(source), run_file, learned, key)
    world.hide_target()
    world.reseed(seed)
    return learned, truths


def refuse_resume(name: str, checkpoint) -> None:
    """The body-schema experiments have no loop to resume: ``resume=true`` is refused in one line."""
    if checkpoint is not None and checkpoint.resume:
        raise ValueError(f"resume=true: {name} cannot resume a run; rerun it (its learned body schema is reused "
                         f"from experiment.cache_dir, or pass experiment.body_schema=<run_dir>/{FILE_NAME})")
