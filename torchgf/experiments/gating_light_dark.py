"""``experiment=gating_light_dark``: the learned visual/tactile gate of Strösslin et al. 2002 (Fig. 3).

A Khepera explores the paper's 80 x 80 cm boarded arena on a table in an office, with one
rectangular object (:class:`~torchgf.sim.khepera.world.KheperaWorld`, node ``world``; its camera
is a CCD with a fixed gain, node ``world.camera_sensor``). Three phases:

1. Exploration, light on. At every new location (no idiothetic place cell active above its
   creation threshold) the robot turns on the spot and takes ``views_per_place`` snapshots; each
   creates a view cell, a tactile cell and an allothetic place cell centred at the odometry
   position; one idiothetic (path-integration) cell marks the location. At every step the
   allothetic synapses and the superior colliculus learn by eq. (2).
2. Gate learning: the light switches at each step with probability ``light_switch_probability``
   (``P_L``); the gating network's gates (plus exploratory noise) weigh eq. (5), the model's
   quality signal rates the resulting code and modulates the Hebbian update.
3. Evaluation in good light and with 5x fewer photons (no switching, no learning): the gates along
   the trajectory (Fig. 3a, 3b) and the localisation error of the population vector with the
   learned gates and with fixed weightings (vision only, touch only, equal).

A step is "border" when an IR sensor reads anything (an obstacle within its range), "open" else.
The model (:class:`~torchgf.models.SpatialLearningModel`, node ``model``) documents its own choices;
the constants of eq. (6) are calibrated against the idiothetic code after exploration.
The camera has a fixed gain, the faithful sensor; ``world.camera_sensor.max_auto_gain=inf`` is an
uncapped automatic gain. ``model.tactile=allocentric`` (beyond the paper) has the tactile cells
read boundary-vector cells (:class:`~torchgf.nn.BoundaryVectorCells`): each IR contact turned
allocentric by a gain field with the odometry heading of the step, or of the snapshot.

The world's stream does not depend on the model's learning, so a run first drives the world
through all three phases and senses every observation in batches
(:func:`~torchgf.experiments.sensed_stream.collect`), then runs the model on that sensed stream:
exploration over the whole phase (:meth:`~torchgf.models.SpatialLearningModel.explore_sequence`:
the sensory cells rated at once between new locations, the synapses learning step by step), gate
learning with one batched :meth:`~torchgf.models.SpatialLearningModel.step` over the phase and the
gates learning row by row (:meth:`~torchgf.models.SpatialLearningModel.learn_sequence_`), evaluation
batched. Each sequence method checks its stream's values once, not at every step.

Recorded streams: ``record=PATH`` writes the world's noise-free stream, ``replay=PATH`` replays it
instead of simulating, with this run's sensor models (same seed: the same metrics.json bytes).
``sensed_cache`` (default on) keeps the sensed stream of a recording (written by the recording run
or by the first replay) beside it, keyed by what it depends on
(:func:`~torchgf.experiments.sensed_stream.cache_path`), so that a replay with other model or gate
settings runs the model only (no world is built then: the recording's header is checked, its
payload is not read).

Metrics: ``gates.{light,dark}.{open,border}.{vision,touch}`` (mean learned gates);
``localisation_error_m.{light,dark}.{learned,vision_only,touch_only,equal,idiothetic,centre_guess}``
(mean distance of the decoded from the true position, m; ``centre_guess`` always answers the centre
of the place fields: chance level), the same by region (``localisation_error_by_region_m``) and as
mean squared errors (``localisation_mse_by_region_m2``, m^2), and with ``share_sweep`` the mean
squared errors of the fixed weightings ``(s, 1 - s)`` by region (``localisation_mse_by_share_m2``,
keyed by ``s``); ``reward_by_region`` (the quality
signal each weighting's code earns); ``targets`` (the paper's orderings, checked); ``pixel_snr``
(the camera's measured pixel SNR of the last frame, lit and dark); cell counts, the reward before
and after learning, the calibrated reward constants.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import torch
import yaml
from hydra_zen import builds, instantiate, to_yaml
from torch import Tensor
from tqdm import tqdm

from torchgf.experiments import sensed_stream as sensed
from torchgf.atomic_files import atomic_savefig
from torchgf.experiments.sensed_stream import CHUNK
from torchgf.functional.place_cells import population_vector
from torchgf.models.seed_batch import SeedBatch
from torchgf.models.spatial_learning import SpatialLearningModel, StepOutput
from torchgf.sim.khepera.exploration import RandomExploration
from torchgf.sim.image_sensor import ImageSensor
from torchgf.sim.khepera.world import WORLD_VERSION, KheperaWorld
from torchgf.sim.recording import check_recording

#: The fixed weightings ``(g_VC, g_TC)`` the learned gate is compared with.
FIXED_WEIGHTINGS = {"vision_only": (1.0, 0.0), "touch_only": (0.0, 1.0), "equal": (0.5, 0.5)}


#: The torch CPU threads the runner gives this experiment when the run sets none (``threads=null``):
#: its tensors are small, and one thread is fastest.
THREADS = 1


@dataclass
class Config:
    name: str = "gating_light_dark"
    # -- the world (section 4) --
    world: Any = field(default_factory=builds(
        KheperaWorld, populate_full_signature=True, zen_partial=True, zen_exclude=("seed", "robot", "record", "replay"),
        camera_sensor=builds(ImageSensor, populate_full_signature=True)))  # the seed and the stream come from the run
    exploration: Any = field(default_factory=builds(RandomExploration, populate_full_signature=True, zen_partial=True,
                                                    zen_exclude=("robot", "seed")))
    light_switch_probability: float = 0.01  # P_L, during gate learning
    # -- phases --
    explore_steps: int = 3000
    learn_steps: int = 8000
    eval_steps: int = 1000  # per illumination
    views_per_place: int = 24  # snapshots taken on the spot at each new location
    # -- the model (sections 3.1-3.3); the image size and device come from the world and the run --
    model: Any = field(default_factory=builds(SpatialLearningModel, populate_full_signature=True, zen_partial=True,
                                              zen_exclude=("image_height", "image_width", "device")))
    # -- evaluation and output --
    equal_tolerance: float = 0.25  # "about equal": |g_VC - g_TC| <= tolerance * max(g_VC, g_TC)
    error_tolerance_m: float = 0.001  # "no worse": at most this much larger (m)
    figure_steps: int = 400  # evaluation steps shown in Fig. 3a/3b
    # vision shares s of fixed weightings (s, 1 - s) also evaluated (the best share the code can
    # pick, for the cue-combination study); none by default
    share_sweep: list[float] = field(default_factory=list)
    progress: bool = True
    # -- recorded sensor streams (torchgf.sim.recording) --
    record: Optional[str] = None  # write the world's noise-free stream to this file
    replay: Optional[str] = None  # replay this recording instead of simulating (sensor models applied anew)
    overwrite_record: bool = False  # let record= replace an existing file (never the replayed one)
    sensed_cache: bool = True  # keep the sensed stream beside the recording (torchgf.experiments.sensed_stream)


def _check_config(cfg: Config) -> None:
    from torchgf.experiments.config_checks import check_fraction, check_ints, check_numbers

    check_ints(cfg, ("explore_steps", "learn_steps", "eval_steps", "views_per_place", "figure_steps"))
    check_fraction(cfg, ("light_switch_probability",))
    check_numbers(cfg, ("equal_tolerance", "error_tolerance_m"), low=0.0)
    for i, share in enumerate(cfg.share_sweep):
        if isinstance(share, bool) or not isinstance(share, (int, float)) or not 0.0 <= share <= 1.0:
            raise ValueError(f"experiment.share_sweep[{i}] must be a vision share in [0, 1], got {share!r}")


def check(cfg: Config, run_dir: Path | None = None) -> None:
    """Refuse a bad config before the run starts: the settings by name; ``replay`` an existing
    recording of this world version (its header and size checked, the payload not read);
    ``record`` a writable file that is not the replayed one and, unless ``overwrite_record``, does
    not exist yet; the world (without a replay), the camera sensor, the model and the exploration built."""
    from torchgf.experiments.config_checks import built, check_input_file, check_output_file
    from torchgf.robots.khepera import Khepera

    _check_config(cfg)
    replay = check_input_file(cfg.replay, "experiment.replay", run_dir)
    if replay is not None:
        check_recording(replay, world_version=WORLD_VERSION)
    check_output_file(cfg.record, "experiment.record", overwrite=bool(cfg.overwrite_record),
                      overwrite_option="experiment.overwrite_record", inputs={"experiment.replay": cfg.replay})
    if replay is None:
        built("experiment.world", lambda: instantiate(cfg.world)(seed=0)).close()
    else:
        built("experiment.world.camera_sensor", instantiate, cfg.world.camera_sensor)
    robot = Khepera()
    built("experiment.model", make_model, cfg)
    built("experiment.exploration", lambda: instantiate(cfg.exploration)(robot, seed=0))


def make_model(cfg: Config, device=None) -> SpatialLearningModel:
    """The model ``cfg.model`` describes, for the camera image size of ``cfg.world``."""
    return instantiate(cfg.model)(cfg.world.image_height, cfg.world.image_width, device=device)


# ---------------------------------------------------------------------------------------------------
def make_world(cfg: Config, seed: int) -> KheperaWorld:
    """The world of ``cfg.world`` with ``seed`` (recording or replaying as ``cfg`` says)."""
    return instantiate(cfg.world)(seed=seed, record=cfg.record is not None, replay=cfg.replay)


#: Rows per :meth:`SpatialLearningModel.step` call over a phase: the fused eq.-3 gather of 64 rows
#: (7 MiB) stays in cache, where 256 rows took about 1.6x as long per row (measured); a multiple of
#: 16 (two AVX vectors), so elementwise kernels split every row as with any other such chunk.
STEP_CHUNK = 64


def _batched_step(model: SpatialLearningModel, phase: dict) -> StepOutput:
    """:meth:`SpatialLearningModel.step` over a whole phase, in chunks (nothing learns meanwhile)."""
    dev = model.gabor.kernels.device
    heading = phase["odometry"][:, 2]  # what the allocentric touch reads (the egocentric ignores it)
    parts = [model.step(*(phase[k][i:i + STEP_CHUNK].to(dev) for k in ("features", "proximity", "brightness")),
                        heading=heading[i:i + STEP_CHUNK].to(dev))
             for i in range(0, phase["features"].shape[0], STEP_CHUNK)]
    return StepOutput(*(torch.cat(x) for x in zip(*parts)))


@torch.no_grad()
def explore(cfg: Config, model: SpatialLearningModel, phase: dict, progress: bool = False) -> dict:
    """Phase 1 on the sensed exploration ``phase``: build the place code
    (:meth:`~torchgf.models.SpatialLearningModel.explore_sequence`). Returns exploration statistics."""
    dev = model.gabor.kernels.device
    positions = phase["odometry"][:, :2].to(dev)
    with tqdm(total=positions.shape[0], desc="exploration", leave=False, disable=not progress) as bar:
        model.explore_sequence(*(phase[k].to(dev) for k in ("features", "proximity", "brightness")), positions,
                               phase["new_location"].to(dev),
                               *(phase[k].to(dev) for k in ("snapshot_features", "snapshot_proximity")),
                               heading=phase["odometry"][:, 2].to(dev),
                               snapshot_heading=(phase["snapshot_odometry"][:, 2].to(dev) if "snapshot_odometry" in phase
                                                 else None),
                               on_steps=bar.update)
    return _explored(phase, positions)


def _explored(phase: dict, positions: Tensor) -> dict:
    """The exploration statistics of :func:`explore`."""
    mask = phase["new_location"]
    err = (phase["pose"][mask, :2] - phase["odometry"][mask, :2]).norm(dim=-1)
    return {"odometry_positions": positions, "place_centre_error_m": float(err.mean()),
            "place_centre_error_max_m": float(err.max())}


@torch.no_grad()
def learn_gates(cfg: Config, model: SpatialLearningModel, phase: dict, gen: torch.Generator,
                progress: bool = False) -> dict:
    """Phase 2 on the sensed gate-learning ``phase`` (the lights switched with probability P_L):
    the model's step for the whole phase at once, then the gating network learns step by step."""
    out = _batched_step(model, phase)
    positions = phase["odometry"][:, :2].to(out.gates.device)
    rewards, gates = [], []
    with tqdm(total=out.gates.shape[0], desc="gate learning", leave=False, disable=not progress) as bar:
        for i in range(0, out.gates.shape[0], CHUNK):
            g, _, q = model.learn_sequence_(StepOutput(*(x[i:i + CHUNK] for x in out)), gen,
                                           position=positions[i:i + CHUNK])
            rewards.append(q)
            gates.append(g)
            bar.update(g.shape[0])
    return {"reward": torch.cat(rewards).cpu(), "gates": torch.cat(gates).cpu(), "light": phase["light_on"]}


@torch.no_grad()
def evaluate(cfg: Config, model: SpatialLearningModel, phase: dict) -> dict:
    """Phase 3 on one illumination's sensed ``phase`` (no learning): gates, border flags, decoded
    positions and the quality signal of the learned and the fixed weightings' codes."""
    out = _batched_step(model, phase)
    dev = out.gates.device
    odometry = phase["odometry"][:, :2]
    res = {"gates": out.gates.cpu(), "border": phase["ir"].amax(-1) > 0, "true": phase["pose"][:, :2],
           "odometry": odometry, "reward": {}}
    weightings = {"learned": out.gates, **{k: torch.tensor(v, device=dev) for k, v in FIXED_WEIGHTINGS.items()}}
    for name, g in weightings.items():
        code = model.place_code(out, g)
        res[name] = model.decode(code).cpu()
        res["reward"][name] = model.code_quality(code, odometry.to(dev)).cpu()
    res["share"] = {float(s): model.decode(model.place_code(out, torch.tensor((s, 1.0 - s), device=dev))).cpu()
                    for s in cfg.share_sweep}
    pi_rates = model.path_integration(odometry.to(dev))
    res["idiothetic"] = population_vector(pi_rates, model.path_integration.active_centres,
                                          threshold=model.code_threshold).cpu()
    # chance level: always answer the centre of the place fields
    res["centre_guess"] = model.path_integration.active_centres.mean(0).cpu().expand_as(res["true"])
    return res


def _settings(cfg: Config) -> dict:
    """What shapes the sensed stream, besides the recording, the seed and the model's first stage."""
    return {"world": yaml.safe_load(to_yaml(cfg.world)), "exploration": yaml.safe_load(to_yaml(cfg.exploration)),
            **{k: getattr(cfg, k) for k in ("explore_steps", "learn_steps", "eval_steps", "views_per_place",
                                             "light_switch_probability")}}


def sensed_stream(cfg: Config, model: SpatialLearningModel, seed: int) -> dict:
    """The run's sensed stream: from the replay's cache when it holds one (then no world is built:
    neither PyBullet nor the recording's payload is read, only its header is checked), else
    collected from the world of ``cfg``. With ``sensed_cache`` a collected stream is cached beside
    its recording: a replay's, and a live run's that records (its stream is the one a replay of
    the recording senses)."""
    source = cfg.replay if cfg.replay is not None else cfg.record
    key = dict(seed=seed, settings=_settings(cfg), model=model)
    cache = sensed.cache_path(cfg.replay, **key) if cfg.replay is not None and cfg.sensed_cache else None
    stream = sensed.load_cache(cache) if cache is not None else None
    if stream is not None:
        check_recording(cfg.replay, world_version=WORLD_VERSION)  # the key holds its hash: no truncated file
        return stream
    with make_world(cfg, seed) as world:
        policy = instantiate(cfg.exploration)(world.robot, seed=world.exploration_seed)
        stream = sensed.collect(cfg, world, model, policy, seed, cfg.progress)
        if cfg.record is not None:
            world.save_recording(cfg.record)
    if source is not None and cfg.sensed_cache:
        sensed.save_cache(sensed.cache_path(source, **key), stream)
    return stream


def _mean_or_none(x: Tensor) -> float | None:
    return float(x.mean()) if x.numel() else None


def summarize(cfg: Config, evals: dict[str, dict]) -> dict:
    """The metrics of the two evaluation runs."""
    gates, errors, fractions, region_errors, region_rewards, region_mse, share_mse = {}, {}, {}, {}, {}, {}, {}
    decoders = ("learned", *FIXED_WEIGHTINGS, "idiothetic", "centre_guess")
    for cond, res in evals.items():
        border = res["border"]
        regions = (("open", ~border), ("border", border))
        distance = {name: (res[name] - res["true"]).norm(dim=-1) for name in decoders}
        gates[cond], region_errors[cond], region_rewards[cond], region_mse[cond] = {}, {}, {}, {}
        for place, mask in regions:
            g = res["gates"][mask]
            gates[cond][place] = {"vision": _mean_or_none(g[:, 0]), "touch": _mean_or_none(g[:, 1])}
            region_errors[cond][place] = {name: _mean_or_none(d[mask]) for name, d in distance.items()}
            region_mse[cond][place] = {name: _mean_or_none(d[mask].square()) for name, d in distance.items()}
            region_rewards[cond][place] = {name: _mean_or_none(q[mask]) for name, q in res["reward"].items()}
        errors[cond] = {name: float(d.mean()) for name, d in distance.items()}
        if cfg.share_sweep:
            shared = {s: (decoded - res["true"]).norm(dim=-1).square() for s, decoded in res["share"].items()}
            share_mse[cond] = {place: {f"{s:g}": _mean_or_none(d[mask]) for s, d in shared.items()}
                               for place, mask in regions}
        fractions[cond] = float(border.float().mean())

    def above(a, b):
        return None if a is None or b is None else bool(a > b)

    def about_equal(a, b):
        return None if a is None or b is None else bool(abs(a - b) <= cfg.equal_tolerance * max(a, b, 1e-12))

    lo, lb, do, db = gates["light"]["open"], gates["light"]["border"], gates["dark"]["open"], gates["dark"]["border"]
    best_fixed_dark = min(errors["dark"][k] for k in FIXED_WEIGHTINGS)
    targets = {
        "light_open_vision_above_touch": above(lo["vision"], lo["touch"]),
        "light_border_touch_above_vision": above(lb["touch"], lb["vision"]),
        "dark_open_about_equal": about_equal(do["vision"], do["touch"]),
        "dark_border_touch_above_vision": above(db["touch"], db["vision"]),
        "dark_learned_no_worse_than_best_fixed": bool(errors["dark"]["learned"] <= best_fixed_dark + cfg.error_tolerance_m),
    }
    out = {"gates": gates, "localisation_error_m": errors, "border_fraction": fractions, "targets": targets,
           "localisation_error_by_region_m": region_errors, "localisation_mse_by_region_m2": region_mse,
           "reward_by_region": region_rewards}
    if cfg.share_sweep:
        out["localisation_mse_by_share_m2"] = share_mse
    return out


def model_phases(cfg: Config, model: SpatialLearningModel, stream: dict, gen: torch.Generator,
                 progress: bool = False) -> dict:
    """The model's three phases on one seed's sensed ``stream``: exploration, the calibration of
    eq. (6), gate learning (noise from ``gen``) and the two evaluations."""
    explored = explore(cfg, model, stream["explore"], progress)
    reward_constants = model.calibrate_reward(explored["odometry_positions"])
    learned = learn_gates(cfg, model, stream["learn"], gen, progress)
    evals = {cond: evaluate(cfg, model, stream[cond]) for cond in ("light", "dark")}
    return {"explored": explored, "reward_constants": reward_constants, "learned": learned, "evals": evals}


def report(cfg: Config, model: SpatialLearningModel, phases: dict, pixel_snr: dict, run_dir: Path) -> dict:
    """The metrics of one seed's :func:`model_phases` and its figures in ``run_dir``."""
    from torchgf.plotting import gating as plots

    explored, learned, evals = phases["explored"], phases["learned"], phases["evals"]
    metrics = summarize(cfg, evals)
    q = learned["reward"]
    tenth = max(len(q) // 10, 1)
    metrics.update({
        "cells": {"place": model.place_cells.n_cells, "locations": model.path_integration.n_cells,
                  "view": model.view_cells.n_cells, "tactile": model.tactile_cells.n_cells,
                  "unimodal_visual": model.colliculus.unimodal_visual.n_cells,
                  "unimodal_tactile": model.colliculus.unimodal_tactile.n_cells,
                  "multimodal": model.colliculus.multimodal.n_cells},
        "place_centre_error_m": explored["place_centre_error_m"],
        "reward": {"first_tenth": float(q[:tenth].mean()), "last_tenth": float(q[-tenth:].mean())},
        "reward_constants": phases["reward_constants"],
        "gating_weights": model.gating.weight.cpu().tolist(),
        "pixel_snr": pixel_snr,
    })

    n = min(cfg.figure_steps, cfg.eval_steps)
    label = model.quality if model.tactile == "egocentric" else f"{model.quality}, {model.tactile} touch"
    fig = plots.fig3(evals["light"], evals["dark"], steps=n, dt=cfg.world.dt, signal=label)
    atomic_savefig(fig, run_dir / "fig3_gates.png", dpi=110)
    fig = plots.gate_learning(learned["reward"], learned["gates"], learned["light"])
    atomic_savefig(fig, run_dir / "gate_learning.png", dpi=110)
    fig = plots.localisation(metrics["localisation_error_m"], evals["light"], model.place_cells.active_centres.cpu(),
                             arena_size=cfg.world.arena_size, obstacle=(*cfg.world.object_center, *cfg.world.object_size))
    atomic_savefig(fig, run_dir / "localisation.png", dpi=110)
    return metrics


#: Model results of seeds whose phases ran in a batch (:func:`run_batched`), each taken by its seed's
#: :func:`run` (keyed by the seed and the config).
_BATCHED: dict = {}


def _batch_key(cfg: Config, seed: int) -> tuple:
    return int(seed), repr(cfg)


@torch.no_grad()
def model_phases_batched(cfg: Config, models: list[SpatialLearningModel], streams: list[dict],
                         gens: list[torch.Generator]) -> list[dict]:
    """:func:`model_phases` for several seeds (one model, sensed stream and generator each) as one
    batch (:class:`~torchgf.models.seed_batch.SeedBatch`): exploration and gate learning run with
    a leading seed dimension; calibration and evaluation, a few batched calls per seed, per seed."""
    batch = SeedBatch(models)
    dev = models[0].gabor.kernels.device
    keys = ("features", "proximity", "brightness", "new_location", "snapshot_features", "snapshot_proximity")
    explore_in = [{**{k: st["explore"][k].to(dev) for k in keys}, "position": st["explore"]["odometry"][:, :2].to(dev)}
                  for st in streams]
    batch.explore_sequence(explore_in)
    explored = [_explored(st["explore"], x["position"]) for st, x in zip(streams, explore_in)]
    constants = [m.calibrate_reward(e["odometry_positions"]) for m, e in zip(models, explored)]
    t_steps = streams[0]["learn"]["features"].shape[0]
    rewards, gates = [[] for _ in models], [[] for _ in models]
    for i in range(0, t_steps, CHUNK):
        chunks = [{k: st["learn"][k][i:i + CHUNK] for k in ("features", "proximity", "brightness", "odometry")}
                  for st in streams]
        outs = [_batched_step(m, c) for m, c in zip(models, chunks)]
        res = batch.learn_sequence_(outs, gens, [c["odometry"][:, :2].to(dev) for c in chunks])
        for s, (g, _, q) in enumerate(res):
            rewards[s].append(q)
            gates[s].append(g)
    phases = []
    for s, (m, st) in enumerate(zip(models, streams)):
        learned = {"reward": torch.cat(rewards[s]).cpu(), "gates": torch.cat(gates[s]).cpu(),
                   "light": st["learn"]["light_on"]}
        phases.append({"explored": explored[s], "reward_constants": constants[s], "learned": learned,
                       "evals": {cond: evaluate(cfg, m, st[cond]) for cond in ("light", "dark")}})
    return phases


#: The settings that may differ between the seeds of one batch (each seed has its own stream).
_PER_SEED = ("record", "replay", "overwrite_record")


def run_batched(cfgs: list[Config], seeds: list[int], device=None) -> list[dict]:
    """Run the model phases of several seeds as one batch (:func:`model_phases_batched`): each
    ``cfgs[i]`` (the same settings but for its recorded stream, ``record``/``replay``) senses its
    seed's stream, and the results are kept for that seed's :func:`run` (a normal run of the same
    config and seed then writes its metrics and figures without running the model again).
    Returns the phases per seed."""
    cfgs, seeds = list(cfgs), [int(s) for s in seeds]
    if len(cfgs) != len(seeds) or not seeds:
        raise ValueError(f"need one config per seed, got {len(cfgs)} configs and {len(seeds)} seeds")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"the seeds of a batch must differ, got {seeds}")
    for cfg in cfgs:
        _check_config(cfg)
        shared = {k: getattr(cfg, k) for k in Config.__dataclass_fields__ if k not in _PER_SEED}
        first = {k: getattr(cfgs[0], k) for k in Config.__dataclass_fields__ if k not in _PER_SEED}
        if repr(shared) != repr(first):
            raise ValueError("the configs of a batch may differ only in " + ", ".join(_PER_SEED))
    device = torch.device("cpu") if device is None else torch.device(device)
    with torch.no_grad():
        models = [make_model(cfg, device) for cfg in cfgs]
        streams = [sensed_stream(cfg, m, seed) for cfg, m, seed in zip(cfgs, models, seeds)]
        gens = [torch.Generator(device=device).manual_seed(seed) for seed in seeds]
        phases = model_phases_batched(cfgs[0], models, streams, gens)
    for cfg, seed, m, st, ph in zip(cfgs, seeds, models, streams, phases):
        _BATCHED[_batch_key(cfg, seed)] = {"model": m, "phases": ph, "pixel_snr": st["pixel_snr"]}
    return phases


def run(cfg: Config, run_dir: Path, *, seed: int, device: torch.device) -> dict:
    _check_config(cfg)
    run_dir = Path(run_dir)
    batched = _BATCHED.pop(_batch_key(cfg, seed), None)
    if batched is not None:  # this seed's model phases ran in a batch (run_batched): its results
        return report(cfg, batched["model"], batched["phases"], batched["pixel_snr"], run_dir)
    with torch.no_grad():
        gen = torch.Generator(device=device).manual_seed(seed)
        model = make_model(cfg, device)
        stream = sensed_stream(cfg, model, seed)
        phases = model_phases(cfg, model, stream, gen, cfg.progress)
    return report(cfg, model, phases, stream["pixel_snr"], run_dir)
