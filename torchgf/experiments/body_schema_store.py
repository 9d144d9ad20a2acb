"""The learned body schema as an artifact (:mod:`torchgf.artifacts`): every learning run saves HE
(the BodySchema's state_dict, loadable with ``torch.load(..., weights_only=True)``, written
atomically, with its key and content hash), and the body-schema experiments reuse it: from a
given file, or from a cache keyed by :func:`torchgf.artifacts.cache_key` of everything the
learning depends on (world, model, learning settings, seed, torchgf's version), so that
Experiments 2 and 3 learn HE once per config instead of once per run. A cache file of another
key, altered, or holding a non-finite weight is ignored with one warning line and learned again;
a given file that fails a check is refused in one line.

HE is stored as what was learned (:mod:`torchgf.experiments.sparse_weights`: the weights above
1e-6 of the largest, as int32 flat index + float32 value), and a run that learns evaluates that
stored form too, so that learning and loading give the same metrics. Each run writes the file
once: the cache's copy is a hard link to the run folder's where the file system allows.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
from pathlib import Path

from torchgf.artifacts import ArtifactError, cache_file, cache_key, load_artifact, load_cached, save_artifact, save_cached
from torchgf.experiments import body_schema_learning
from torchgf.experiments import jaco_setup, sparse_weights, touch_stream

log = logging.getLogger("torchgf")

FILE_NAME = "body_schema.pt"
KIND = "body_schema"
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
    if learning.get("teaching", "target_centre") != "target_centre":  # the paper's signal keeps its earlier keys
        record["learning"]["teaching"] = learning["teaching"]
    return cache_key(KIND, record)


def body_schema_payload(learned: dict) -> dict:
    """What is saved of the gated model of ``learned`` (a :func:`body_schema_learning.learn_body_schema`
    dict): ``{"state_dict", "n_taxels", "height", "width", "touch_events", "false_touch_rate"}``.
    The stored form is ``learned["stored_state_dict"]`` where the model was just loaded from it
    (:func:`_evaluate_as_stored`: encoding it again gives the same record), else the model's encoded."""
    model = learned["model"]
    state = learned.get("stored_state_dict")
    if state is None:
        state = sparse_weights.encode_state_dict(model.state_dict())
    return {"state_dict": state, "n_taxels": model.n_taxels, "height": model.height,
            "width": model.width, "touch_events": int(learned["touch_events"]),
            "false_touch_rate": learned.get("false_touch_rate")}


def save_body_schema(path: str | Path, learned: dict, key: str) -> Path:
    """Save :func:`body_schema_payload` of ``learned`` with its ``key`` (an artifact)."""
    return save_artifact(path, body_schema_payload(learned), kind=KIND, key=key)


def apply_body_schema(state: dict, model, source: str) -> dict:
    """Load a saved body schema's ``state`` into ``model`` (built for the same world); returns
    ``state``. A record of another size is refused by name (``source``)."""
    if "state_dict" not in state:
        raise ArtifactError(f"{source} is not a saved body schema (no 'state_dict' in it)")
    sizes = tuple(state.get(k) for k in ("n_taxels", "height", "width"))
    if sizes != (model.n_taxels, model.height, model.width):
        raise ArtifactError(f"{source} was learned for (taxels, height, width) = {sizes}, "
                            f"this world has {(model.n_taxels, model.height, model.width)}")
    try:
        model.load_state_dict(sparse_weights.decode_state_dict(state["state_dict"], model.motor.centers.device))
    except (RuntimeError, KeyError, TypeError, ValueError) as exc:
        first = str(exc).strip().splitlines()
        raise ArtifactError(f"{source} does not fit this model: {first[0] if first else type(exc).__name__}") from None
    return state


def _evaluate_as_stored(learned: dict, eval_truths: dict) -> None:
    """Give the learned model the weights its file holds (the stored form drops the weights under
    1e-6 of the largest), and measure its final IoU again, as a run that loads it does. The
    stored form is kept as ``learned["stored_state_dict"]``, for the file (:func:`body_schema_payload`)."""
    model = learned["model"]
    stored = sparse_weights.encode_state_dict(model.state_dict())
    model.load_state_dict(sparse_weights.decode_state_dict(stored, model.motor.centers.device))
    learned["stored_state_dict"] = stored
    learned["final_iou"] = {**learned["final_iou"], "touch_gated": body_schema_learning.schema_iou(model, eval_truths)}


def _link(source: Path, path: Path) -> bool:
    """``path`` as a hard link to ``source`` (one file on the disk), made atomically; False where no
    link can be made (another file system, a folder that cannot be written)."""
    tmp = path.with_name(f".{path.name}.link-{os.getpid()}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        os.link(source, tmp)
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)
        return False
    return True


def load_body_schema(path: str | Path, model, key: str | None = None) -> dict:
    """Load a saved body schema into ``model`` (built for the same world); returns the saved record.
    A missing file, a file that fails the artifact's checks (:func:`torchgf.artifacts.load_artifact`)
    or one of another size is refused in one line; one learned for another config than ``key``
    is used, with a warning naming it."""
    state, header = load_artifact(path, kind=KIND, name="body_schema", map_location=model.motor.centers.device)
    if key is not None and header["key"] != key:
        log.warning("body_schema=%r was learned for another config than this run's (key %s, this run's %s): "
                    "using it as given", str(path), header["key"], key)
    return apply_body_schema(state, model, f"body_schema={str(path)!r}")


def read_body_schema(path: str | Path, *, device="cpu", **model_kwargs):
    """A :class:`~torchgf.models.BodySchema` holding the HE of a run's ``body_schema.pt``.

    The file is checked as an artifact (:func:`torchgf.artifacts.load_artifact`: its kind, its
    content hash, finite weights) and its sparse HE expanded into the dense layer. The model is
    built with the file's (taxels, height, width) and ``model_kwargs`` (the run's other
    ``experiment.model`` settings, where they differ from the defaults); a file that does not
    fit that model is refused in one line.
    """
    from torchgf.models import BodySchema

    state, _ = load_artifact(path, kind=KIND, name="body_schema", map_location=device)
    missing = [k for k in ("n_taxels", "height", "width") if not isinstance(state.get(k), int)]
    if missing:
        raise ArtifactError(f"{str(path)!r} is not a saved body schema (no {missing[0]!r} in it)")
    model = BodySchema(state["n_taxels"], state["height"], state["width"], **model_kwargs).to(device)
    apply_body_schema(state, model, repr(str(path)))
    return model


def learned_body_schema(world, cfg, seed: int, device, run_dir: Path, extra_angles_deg=(), *, body_schema=None,
                        cache_dir=None, always_learn: bool = False):
    """The body schema an experiment runs with: loaded from ``body_schema`` (a path), else from
    ``cache_dir`` when this config learned it before, else learned (and stored there). It is
    always saved as ``run_dir/body_schema.pt``. The world's sensor noise is reseeded afterwards,
    so that what follows reads the same whichever way the model came.

    Returns (the :func:`body_schema_learning.learn_body_schema` dict, with ``curves`` only when learned
    here, and {angle: true skin silhouette}).
    """
    key = learning_key(cfg, seed)
    cached = cache_file(cache_dir, key) if cache_dir else None
    state = source = None
    if body_schema:
        source = body_schema
    elif cached is not None and not always_learn:
        state = load_cached(cached, kind=KIND, key=key)
        source = cached if state is not None else None
    if source is None:
        learned, truths = body_schema_learning.learn_in_world(world, cfg, seed, device, extra_angles_deg)
        _evaluate_as_stored(learned, {float(a): truths[float(a)] for a in cfg.learning.eval_angles_deg})
    else:
        angles = sorted({float(a) for a in cfg.learning.eval_angles_deg} | {float(a) for a in extra_angles_deg})
        truths = body_schema_learning.true_skin_silhouettes(world, angles)
        model = jaco_setup.make_model(cfg.model, world, cfg.learning, device)
        if state is None:
            state = load_body_schema(source, model, key)
        else:
            try:
                apply_body_schema(state, model, f"the cached body schema {source}")
            except ArtifactError as exc:  # a cache of this key that no longer fits: learn again
                log.warning("ignored a cached body schema: %s; rebuilding it", exc)
                return learned_body_schema(world, cfg, seed, device, run_dir, extra_angles_deg, cache_dir=cache_dir,
                                           always_learn=True)
        log.info("body schema loaded from %s (not learned again)", source)
        eval_truths = {float(a): truths[float(a)] for a in cfg.learning.eval_angles_deg}
        learned = {"model": model, "curves": None, "final_iou": {"touch_gated": body_schema_learning.schema_iou(model, eval_truths)},
                   "touch_events": state.get("touch_events"), "false_touch_rate": state.get("false_touch_rate")}
    run_file = Path(run_dir) / FILE_NAME
    if state is None or not _link(Path(source), run_file):  # a cached schema: the run's copy is a link to it
        save_body_schema(run_file, learned, key)  # the run's own copy first: a cache may fail
    if source is None and cached is not None and not _link(run_file, cached):
        save_cached(cached, body_schema_payload(learned), kind=KIND, key=key)
    world.hide_target()
    world.reseed(seed)
    return learned, truths


def check_config(cfg, run_dir: Path | None = None, *, learning_only: bool = False) -> None:
    """Refuse a bad body-schema experiment config (Experiments 1-3) before the run starts: the
    learning settings by name, the world built (and closed), the model built for it on the
    ``meta`` device, the target locator run on a blank image, the touchable taxels found, and the
    paths (``body_schema`` a readable file outside the run folder, ``cache_dir`` writable)."""
    import torch

    from torchgf.experiments.config_checks import (built, check_cache_dir, check_fraction, check_input_file,
                                                   check_ints, check_numbers)

    learning = cfg.learning
    prefix = "experiment.learning."
    check_ints(learning, ("n_events", "batch_size", "eval_every"), prefix=prefix)
    check_fraction(learning, ("p_touch",), prefix=prefix)
    check_numbers(learning, ("false_touch_rate",), low=0.0, high=1.0, low_open=True, prefix=prefix)
    check_numbers(learning, ("touch_max_phi_deg",), low=0.0, high=180.0, low_open=True, prefix=prefix)
    check_numbers(learning, ("factored_lr",), low=0.0, low_open=True, prefix=prefix)
    if learning.touch_threshold is not None:
        check_numbers(learning, ("touch_threshold",), low=0.0, low_open=True, prefix=prefix)
    for name in ("eval_angles_deg", "ungated_lrs"):
        values = list(getattr(learning, name))
        if not values or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in values):
            raise ValueError(f"{prefix}{name} must be a non-empty list of finite numbers, got {values!r}")
    if min(learning.ungated_lrs) <= 0:
        raise ValueError(f"{prefix}ungated_lrs must be learning rates > 0, got {list(learning.ungated_lrs)!r}")
    from torchgf.experiments.teaching_signal import check_teaching

    check_teaching(getattr(learning, "teaching", "target_centre"))
    check_cache_dir(cfg.cache_dir, "experiment.cache_dir")
    given = None if learning_only else check_input_file(getattr(cfg, "body_schema", None), "experiment.body_schema", run_dir)
    world = built("experiment.world", jaco_setup.make_world, cfg.world, 0)
    try:
        built("experiment.model", jaco_setup.make_model, cfg.model, world, learning, torch.device("meta"))
        if given is not None:  # the schema is loaded, not learned: it must be an intact one of this world's sizes
            state, _ = load_artifact(given, kind=KIND, name="body_schema")
            sizes, expected = tuple(state.get(k) for k in ("n_taxels", "height", "width")), (world.num_taxels, *world.image_size)
            if sizes != expected:
                raise ValueError(f"body_schema={str(given)!r} was learned for (taxels, height, width) = {sizes}, "
                                 f"this world has {expected}")
        else:
            built("experiment.learning.touch_max_phi_deg", touch_stream.touchable_taxels, world, learning.touch_max_phi_deg)
        height, width = world.image_size
        locate = built("experiment.vision", jaco_setup.make_locator, cfg.vision)
        built("experiment.vision", locate, torch.zeros(height, width, 3, dtype=torch.uint8), world.target_colour)
    finally:
        world.close()


def refuse_resume(name: str, checkpoint) -> None:
    """The body-schema experiments have no loop to resume: ``resume=true`` is refused in one line."""
    if checkpoint is not None and checkpoint.resume:
        raise ValueError(f"resume=true: {name} cannot resume a run; rerun it (its learned body schema is reused "
                         f"from experiment.cache_dir, or pass experiment.body_schema=<run_dir>/{FILE_NAME})")
