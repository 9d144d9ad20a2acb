"""The gating experiment over seeds and sensor settings, by replaying recorded sensor streams.

``python scripts/gating_study.py seeds --out DIR [--seeds 0 1 2 3 4] [--signals place_code path_integration] [--tactile egocentric allocentric] [--sequential]``
    records each seed's world stream once (``DIR/recordings/seed<N>.tgfrec`` and its sensed cache,
    kept for later studies), replays it for every quality signal and tactile coding
    (``experiment.model.tactile``; the runs of a row are in ``DIR/<signal>`` for egocentric touch,
    ``DIR/<signal>+allocentric`` for the allocentric coding), and writes
    ``DIR/seeds_summary.json`` (the gates, localisation errors and rewards by condition x region,
    mean and std over seeds, and how many seeds meet each of the paper's orderings) and
    ``DIR/seeds_summary.png``. The model phases of all seeds of an egocentric row run as one batch
    (:func:`torchgf.experiments.gating_light_dark.run_batched`: each seed's metrics are its
    single-seed run's; the batch steps the egocentric tactile cells only, so an allocentric row
    runs seed by seed); ``--sequential`` runs every seed one after the other (the first run of a
    seed is then the live run that records it).

``python scripts/gating_study.py cue-combination --out DIR [--seed 0] [--light 1 0.5 0.2 0.1 0.05] [--sensor agc:8] [--tactile egocentric allocentric] [--signals path_integration place_code] [--ir-noise 1]``
    the normative check (Ernst & Banks 2002): for each quality signal, tactile coding, light level
    and IR noise scale, a replay of the seed's recording (it serves every sensor setting) whose
    dark condition runs at that light, with the camera sensor ``--sensor`` (as in ``light-sweep``;
    ``agc:8``, the capped automatic gain whose vision falls gradually with light). Per region, the
    modalities' localisation error variances on the same evaluation steps (the mean squared
    errors of vision-only and touch-only decoding, sigma_V^2 and sigma_T^2), the ideal vision
    share sigma_T^2 / (sigma_V^2 + sigma_T^2) and the ideal combined bound
    1 / sigma^2 = 1 / sigma_V^2 + 1 / sigma_T^2, against the learned share ``g_V / (g_V + g_T)``
    and the learned code's mean squared error. Writes ``DIR/cue_combination.json`` (the points
    and, per signal and coding, Pearson's r, the light levels with a graded learned share and the
    largest learned RMS error over the bound's) and ``DIR/cue_combination_<signal>.png``.

``python scripts/gating_study.py touch-aliasing --out DIR [--seed 0] [--tactile egocentric|allocentric]``
    what a contact tells about position, per illumination, on the seed's recording (replayed
    from its sensed cache: exploration only, no gate learning, since the touch-only code does not
    depend on the gates), with the model's tactile coding ``--tactile``
    (``experiment.model.tactile``): at each border step of the evaluation, which obstacle the
    robot is at (one of the four boards or the object, nearest to its true position) against the
    obstacle nearest to the field centre of the best-matching tactile cell (the cell whose stored
    contact pattern is closest, eq. 1); their agreement against the agreement by chance and their
    mutual information (bits); the spread (m) of the field centres of the place cells the
    touch-only code activates above half its peak, against the vision-only and idiothetic codes';
    and the mean error (m) at the border steps of the touch-only code, of the centre guess, of
    path integration (the idiothetic rates at the place cells' centres), of their product
    with the touch-only code (touch combined with self-motion), and of the obstacle's centroid
    (the mean true position of the border steps at the robot's obstacle: what a code that
    identifies the obstacle without error, and tells nothing else, answers at best). Writes
    ``DIR/touch_aliasing.json`` (egocentric) or ``DIR/touch_aliasing_allocentric.json``.

``python scripts/gating_study.py ceilings --out DIR [--seed 0] [--grid-step 0.05] [--headings 8]``
    where the position information goes: after the exploration (live world), a grid of test poses
    over the whole arena (``--grid-step`` m apart, ``--headings`` headings each), sensed in light and
    dark, decoded by the nearest stored exploration snapshot at every stage of vision and touch
    (:mod:`torchgf.experiments.gating_ceilings`), with path integration and the centre guess.
    Writes ``DIR/ceilings.json`` and ``DIR/ceilings.md`` (the median errors, a Markdown table).

``python scripts/gating_study.py light-sweep --out DIR [--seed 0] [--lights 1 0.5 0.2 0.1 0.05] [--sensors fixed agc:8 agc:inf]``
    vision against light, per camera sensor setting (``fixed``: the configured fixed gain;
    ``agc:CAP``: ``experiment.world.camera_sensor.max_auto_gain=CAP``, ``inf`` uncapped): for each
    setting, one exploration in full light (live world) and the grid of test poses of ``ceilings``
    (``--grid-step``, ``--headings``) rendered once, its irradiance read by that sensor at every
    light level (:func:`torchgf.experiments.gating_ceilings.light_sweep`). Writes
    ``DIR/light_sweep.json`` and ``DIR/light_sweep.md`` (median vision errors over the whole arena,
    the centre guess, the pixel SNR and the mean image per level, and each setting's wall time).

``python scripts/gating_study.py read-out --out DIR [--seed 0] [--tactile allocentric] [--condition dark] [--region border] [--shares 0 0.01 0.02 0.05 0.1 0.5 1]``
    what a vision share does to the place code's read-out, on the seed's recording (exploration
    only: the visual and tactile terms of eq. 5 do not depend on the gates): at the steps of one
    condition and region, each term's peak and how many cells stand above the read-out's
    threshold (``code_threshold`` of the peak) of each term alone, and for each fixed share
    ``(s, 1 - s)`` how many cells pass in the gated sum, how many of them pass on touch's own
    threshold, and the decoded position's mean and RMS error. Writes ``DIR/read_out.json``.

Every run is a normal ``torchgf experiment=gating_light_dark`` run (its folder under ``DIR`` has
``metrics.json`` and the figures); ``--debug`` uses the debug config (a few minutes in all);
further ``--override key=value`` pairs go to every run.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from pathlib import Path

from torchgf.atomic_files import atomic_savefig, atomic_write_json

SIGNAL_KEY = "experiment.model.quality"  # the model's quality-signal setting
CONDITIONS = ("light", "dark")
REGIONS = ("open", "border")


def _compose(overrides: list[str]):
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from torchgf.experiments import register_configs
    from torchgf.resources import config_dir

    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=["experiment=gating_light_dark", "threads=1",
                                                        "experiment.progress=false", *overrides])


def run_once(run_dir: Path, overrides: list[str]) -> dict:
    """One run (or its metrics.json when that run is already complete)."""
    from torchgf.experiments import run_experiment

    done = run_dir / "metrics.json"
    if done.is_file():
        return json.loads(done.read_text())
    print(f"run {run_dir}: {' '.join(overrides)}", flush=True)
    return run_experiment(_compose(overrides), run_dir=run_dir)


def _stream_overrides(out: Path, seed: int, base: list[str]) -> list[str]:
    """Record the seed's stream on its first run, replay it afterwards."""
    stream = out / "recordings" / f"seed{seed}.tgfrec"
    stream.parent.mkdir(parents=True, exist_ok=True)
    key = "experiment.replay" if stream.is_file() else "experiment.record"
    return [*base, f"seed={seed}", f"{key}={stream}"]


def _torch_settings(cfg):
    """The device of a composed config, and its thread count applied (as the runner would)."""
    import torch

    from torchgf.experiments.gating_light_dark import THREADS
    from torchgf.experiments.runner import check_run_settings

    _, device, threads, _ = check_run_settings(cfg)
    torch.set_num_threads(int(threads if threads is not None else THREADS))
    return device


def record_stream(out: Path, seed: int, base: list[str]) -> None:
    """The seed's recording and its sensed cache, collected from a live world (no model phase),
    unless the recording exists."""
    import torch
    from omegaconf import OmegaConf

    from torchgf.experiments.gating_light_dark import make_model, sensed_stream

    overrides = _stream_overrides(out, seed, base)
    if "experiment.record" not in overrides[-1]:
        return
    print(f"recording seed {seed}: {overrides[-1]}", flush=True)
    full = _compose(overrides)
    device = _torch_settings(full)
    cfg = OmegaConf.to_object(full.experiment)
    with torch.no_grad():
        sensed_stream(cfg, make_model(cfg, device), seed)


def run_seeds_batched(out: Path, seeds: list[int], overrides: dict[int, list[str]]) -> None:
    """The model phases of the seeds whose run is not complete yet, as one batch; their runs
    (:func:`run_once`) then write the batched results."""
    from omegaconf import OmegaConf

    from torchgf.experiments.gating_light_dark import run_batched

    todo = [seed for seed in seeds if not (out / f"seed{seed}" / "metrics.json").is_file()]
    if not todo:
        return
    composed = [_compose(overrides[seed]) for seed in todo]
    device = _torch_settings(composed[0])
    print(f"batch of seeds {todo}: {out}", flush=True)
    run_batched([OmegaConf.to_object(c.experiment) for c in composed], todo, device)


def _mean_std(values: list[float | None]) -> tuple[float | None, float | None]:
    v = [x for x in values if x is not None]
    if not v:
        return None, None
    return statistics.fmean(v), (statistics.stdev(v) if len(v) > 1 else 0.0)


def summarize_seeds(runs: dict[str, list[dict]]) -> dict:
    """``runs[signal]``: the metrics of each seed -> mean and std by condition x region."""
    out = {}
    for signal, metrics in runs.items():
        out[signal] = {}
        for cond in CONDITIONS:
            out[signal][cond] = {}
            for place in REGIONS:
                decoders = metrics[0]["localisation_error_by_region_m"][cond][place]
                rewards = metrics[0]["reward_by_region"][cond][place]
                out[signal][cond][place] = {
                    "n": len(metrics),
                    "gates": {m: _mean_std([r["gates"][cond][place][m] for r in metrics]) for m in ("vision", "touch")},
                    "errors": {d: _mean_std([r["localisation_error_by_region_m"][cond][place][d] for r in metrics])
                               for d in decoders},
                    "reward": {d: _mean_std([r["reward_by_region"][cond][place][d] for r in metrics]) for d in rewards},
                }
        out[signal]["targets_met"] = {t: sum(bool(r["targets"][t]) for r in metrics) for t in metrics[0]["targets"]}
        out[signal]["seeds"] = [r["seed"] for r in metrics]
    return out


def study_name(signal: str, tactile: str) -> str:
    """A (quality signal, tactile coding) study row's name and folder: the signal alone for the
    paper's egocentric touch, ``signal+allocentric`` for the allocentric coding."""
    return signal if tactile == "egocentric" else f"{signal}+{tactile}"


def seeds(args) -> None:
    from torchgf.plotting import gating as plots

    out = Path(args.out)
    rows = [(signal, tactile) for tactile in args.tactile for signal in args.signals]
    runs: dict[str, list[dict]] = {study_name(*row): [] for row in rows}
    has_key = SIGNAL_KEY.rsplit(".", 1)[1] in _compose(args.base).experiment.model
    if not has_key and args.signals != ["place_code"]:
        raise SystemExit(f"this model has no {SIGNAL_KEY}: only --signals place_code (eq. 6) runs")

    def overrides_of(signal: str, tactile: str, seed: int) -> list[str]:
        choice = [f"{SIGNAL_KEY}={signal}"] if has_key else []
        coding = [] if tactile == "egocentric" else [f"experiment.model.tactile={tactile}"]
        return _stream_overrides(out, seed, [*args.base, *choice, *coding])

    if not args.sequential:
        for seed in args.seeds:
            record_stream(out, seed, list(args.base))
    for signal, tactile in rows:
        name = study_name(signal, tactile)
        overrides = {seed: overrides_of(signal, tactile, seed) for seed in args.seeds}
        # SeedBatch steps the egocentric tactile cells only: allocentric rows run seed by seed
        if not args.sequential and tactile == "egocentric":
            run_seeds_batched(out / name, args.seeds, overrides)
        for seed in args.seeds:
            runs[name].append(run_once(out / name / f"seed{seed}", overrides[seed]))
    summary = summarize_seeds(runs)
    atomic_write_json(out / "seeds_summary.json", summary)
    fig = plots.seeds_summary({s: {c: summary[s][c] for c in CONDITIONS} for s in summary})
    atomic_savefig(fig, out / "seeds_summary.png", dpi=110)
    print(json.dumps({s: summary[s]["targets_met"] for s in summary}, indent=1))


def ml_share(error_vision: float, error_touch: float) -> float:
    """The vision share of maximum-likelihood cue combination from two mean squared errors (m^2):
    ``(1 / e_V) / (1 / e_V + 1 / e_T) = e_T / (e_V + e_T)``."""
    return (1 / error_vision) / (1 / error_vision + 1 / error_touch)


def ml_bound(error_vision: float, error_touch: float) -> float:
    """The mean squared error (m^2) of the maximum-likelihood combination of two independent,
    unbiased cues with these mean squared errors: ``1 / (1 / e_V + 1 / e_T)`` (Ernst & Banks
    2002); no weighting of the two does better."""
    return 1 / (1 / error_vision + 1 / error_touch)


def cue_point(gates: dict, mse: dict, by_share: dict | None = None) -> dict | None:
    """One condition's point of the cue-combination check: the learned vision share
    ``g_V / (g_V + g_T)``, the ideal share :func:`ml_share` and bound :func:`ml_bound` from the
    vision-only and touch-only mean squared errors, and the learned code's RMS error over the
    bound's (``rms_over_bound``: ``sqrt(mse_learned / bound)``). With ``by_share`` (the mean
    squared error of each fixed weighting ``(s, 1 - s)``, keyed by ``s``) also the best of those
    shares (``best_share``, the share this code would pick if it knew the errors), its mean
    squared error and its RMS error over the bound's. None when the condition has no steps (its
    gates or errors are None)."""
    if gates["vision"] is None or mse["vision_only"] is None or mse["touch_only"] is None:
        return None
    total = gates["vision"] + gates["touch"]
    bound = ml_bound(mse["vision_only"], mse["touch_only"])
    return {"learned_share": gates["vision"] / total if total > 0 else float("nan"),
            "ml_share": ml_share(mse["vision_only"], mse["touch_only"]),
            "mse_vision_m2": mse["vision_only"], "mse_touch_m2": mse["touch_only"],
            "mse_learned_m2": mse["learned"], "bound_m2": bound,
            "rms_over_bound": math.sqrt(mse["learned"] / bound),
            **_best_share(by_share or {}, bound)}


def _best_share(by_share: dict, bound: float) -> dict:
    """The fixed weighting of least mean squared error among ``by_share`` ({share: mse}; empty:
    nothing), and its RMS error over ``bound``'s."""
    done = {float(s): e for s, e in by_share.items() if e is not None}
    if not done:
        return {}
    share = min(done, key=lambda s: (done[s], s))
    return {"best_share": share, "mse_best_m2": done[share], "best_over_bound": math.sqrt(done[share] / bound)}


def _pearson(x: list[float], y: list[float]) -> float | None:
    """Pearson's r, or None where it is undefined (fewer than 3 points, or no spread)."""
    if len(x) < 3 or statistics.pstdev(x) == 0 or statistics.pstdev(y) == 0:
        return None
    return statistics.correlation(x, y)


def cue_summary(points: list[dict], graded=(0.1, 0.9)) -> dict:
    """The issue's three checks over one (signal, tactile coding)'s points, per region and over
    both: Pearson's r of the learned share with the ideal one, the light levels whose learned
    share lies strictly inside ``graded``, and the largest ``rms_over_bound``."""
    out = {}
    for region in (*REGIONS, "both"):
        pts = [p for p in points if (region == "both" or p["region"] == region) and math.isfinite(p["learned_share"])]
        out[region] = {
            "n": len(pts),
            "pearson_r": _pearson([p["ml_share"] for p in pts], [p["learned_share"] for p in pts]),
            "graded_lights": sorted({p["light"] for p in pts if graded[0] < p["learned_share"] < graded[1]}),
            "max_rms_over_bound": max((p["rms_over_bound"] for p in pts), default=None),
        }
        best = [p for p in pts if "best_share" in p]
        if best:  # the same checks for the best fixed share: what a perfect gate learner would reach
            out[region]["best_share_pearson_r"] = _pearson([p["ml_share"] for p in best], [p["best_share"] for p in best])
            out[region]["best_share_graded_lights"] = sorted({p["light"] for p in best if graded[0] < p["best_share"] < graded[1]})
            out[region]["max_best_over_bound"] = max(p["best_over_bound"] for p in best)
    return out


#: The vision shares of the fixed weightings the cue-combination runs also evaluate (0.05 apart).
SHARES = tuple(k / 20 for k in range(21))


def cue_combination(args) -> None:
    from torchgf.plotting import gating as plots

    out = Path(args.out)
    sensor = sensor_overrides(args.sensor)  # checked before the first run
    points = []
    for signal in args.signals:
        for tactile in args.tactile:
            for light in args.light:
                for noise in args.ir_noise:
                    name = f"{signal}/{tactile}/light{light:g}_ir{noise:g}"
                    overrides = _stream_overrides(out, args.seed, [
                        *args.base, *sensor, f"{SIGNAL_KEY}={signal}", f"experiment.model.tactile={tactile}",
                        f"experiment.world.dark_illumination={light}", f"experiment.world.ir_noise_scale={noise}"])
                    m = run_once(out / name, [*overrides, f"experiment.share_sweep=[{','.join(f'{x:g}' for x in SHARES)}]"])
                    for place in REGIONS:
                        point = cue_point(m["gates"]["dark"][place], m["localisation_mse_by_region_m2"]["dark"][place],
                                          m["localisation_mse_by_share_m2"]["dark"][place])
                        if point is not None:
                            points.append({"signal": signal, "tactile": tactile, "light": light, "ir_noise": noise,
                                           "region": place, **point})
    summary = {f"{s}/{t}": cue_summary([p for p in points if p["signal"] == s and p["tactile"] == t])
               for s in args.signals for t in args.tactile}
    atomic_write_json(out / "cue_combination.json", {"points": points, "summary": summary, "seed": args.seed,
                                                     "sensor": args.sensor, "overrides": args.base}, allow_nan=True)
    for signal in args.signals:
        fig = plots.cue_combination([p for p in points if p["signal"] == signal], title=f"quality signal: {signal}")
        atomic_savefig(fig, out / f"cue_combination_{signal}.png", dpi=110)
    print(json.dumps(summary, indent=1))


def _nearest_obstacle(xy, half: float, object_center, object_size):
    """``(T,)`` long: the obstacle nearest to each position ``xy (T, 2)`` (m): 0..3 the boards at
    x = +half, y = +half, x = -half, y = -half, 4 the object (when it has a size)."""
    import torch

    x, y = xy[:, 0], xy[:, 1]
    d = [half - x, half - y, half + x, half + y]
    if object_size[0] > 0 and object_size[1] > 0:
        dx = ((x - object_center[0]).abs() - object_size[0] / 2).clamp_min(0)
        dy = ((y - object_center[1]).abs() - object_size[1] / 2).clamp_min(0)
        d.append(torch.hypot(dx, dy))
    return torch.stack(d, -1).argmin(-1)


def _agreement(a, b, n: int) -> dict:
    """Agreement of two labelings ``(T,)`` in ``0..n-1``: the share of equal labels (overall and
    for each label of ``a``), the share expected if they were independent, their mutual
    information and ``a``'s entropy (bits), and the counts ``[label of a][label of b]``."""
    import torch

    joint = torch.zeros(n, n, dtype=torch.float64)
    joint.index_put_((a, b), torch.ones(a.shape[0], dtype=torch.float64), accumulate=True)
    counts = joint.long().tolist()
    joint /= joint.sum()
    pa, pb = joint.sum(1), joint.sum(0)
    nz = joint > 0
    mi = float((joint[nz] * (joint[nz] / (pa[:, None] * pb[None])[nz]).log2()).sum())
    entropy = float(-(pa[pa > 0] * pa[pa > 0].log2()).sum())
    same_at = joint.diagonal() / pa.clamp_min(1e-300)
    return {"same": float(joint.diagonal().sum()), "same_by_chance": float((pa * pb).sum()),
            "same_by_label": [float(v) if p > 0 else None for v, p in zip(same_at, pa)], "counts": counts,
            "mutual_information_bits": mi, "entropy_bits": entropy,
            "share_at": [float(v) for v in pa], "share_matched": [float(v) for v in pb]}


def _board_error(decoded, true, at) -> dict:
    """The mean error (m) of ``decoded`` ``(T, 2)`` at the steps ``at`` a board (labels 0..3 of
    :func:`_nearest_obstacle`), split into its component normal to that board and along it."""
    board = at < 4
    d = (decoded - true).abs()[board]
    normal_is_x = (at[board] % 2) == 0  # boards 0 and 2 lie at x = +-half
    normal = d[:, 0].where(normal_is_x, d[:, 1])
    along = d[:, 1].where(normal_is_x, d[:, 0])
    return {"steps": int(board.sum()), "normal": _mean(normal), "along": _mean(along)}


def _label_centroids(true, labels, n: int):
    """``(T, 2)``: for each step the mean of ``true`` over the steps with its label, the best
    constant answer per label (in squared error) of a code that knows the label and nothing more."""
    import torch

    sums = torch.zeros(n, 2, dtype=true.dtype).index_add_(0, labels, true)
    counts = torch.bincount(labels, minlength=n).clamp_min(1).to(true.dtype)
    return (sums / counts[:, None])[labels]


def _mean(x) -> float | None:
    return float(x.mean()) if x.numel() else None


def _explored_model(args):
    """``(cfg, model, stream)``: the seed's sensed stream (recorded first where ``--out`` has no
    recording yet) and the model after its exploration, with the tactile coding ``--tactile``
    (what a study of the codes needs: they do not depend on the gates)."""
    from omegaconf import OmegaConf

    from torchgf.experiments.gating_light_dark import explore, make_model, sensed_stream

    out = Path(args.out)
    overrides = _stream_overrides(out, args.seed, list(args.base))
    if "experiment.record" in overrides[-1]:
        run_once(out / "record", overrides)  # the seed's recording (and its sensed cache) first
        overrides = _stream_overrides(out, args.seed, list(args.base))
    cfg = OmegaConf.to_object(_compose([*overrides, f"experiment.model.tactile={args.tactile}"]).experiment)
    model = make_model(cfg)
    stream = sensed_stream(cfg, model, args.seed)
    explore(cfg, model, stream["explore"])
    return cfg, model, stream


def readout_set(visual, tactile, shares, threshold: float) -> list[dict]:
    """For each vision share ``s``, the read-out set of eq. (5)'s gated sum ``s V + (1 - s) T``
    (``(B, N)`` terms): the median over steps of the cells at or above ``threshold`` of the
    code's peak (``passing``), of those the cells at or above ``threshold`` of touch's own peak
    (``touch_driven``)."""
    import torch

    touch_set = tactile >= threshold * tactile.amax(1, keepdim=True)
    rows = []
    for s in shares:
        code = s * visual + (1 - s) * tactile
        passing = code >= threshold * code.amax(1, keepdim=True)
        rows.append({"share": float(s), "passing": float(passing.float().sum(1).median()),
                     "touch_driven": float((passing & touch_set).float().sum(1).median()),
                     "code": code})
    return rows


def read_out(args) -> None:
    import torch

    from torchgf.experiments.gating_light_dark import _batched_step

    out = Path(args.out)
    with torch.no_grad():
        _, model, stream = _explored_model(args)
        phase = stream[args.condition]
        step = _batched_step(model, phase)
        border = phase["ir"].amax(-1) > 0
        mask = border if args.region == "border" else ~border
        visual, tactile = step.visual_term[mask], step.tactile_term[mask]
        true = phase["pose"][mask, :2].to(visual.device)
        thr = model.code_threshold
        result = {"seed": args.seed, "tactile": args.tactile, "condition": args.condition, "region": args.region,
                  "steps": int(mask.sum()), "cells": int(visual.shape[1]), "threshold": thr, "overrides": list(args.base),
                  "visual_peak_median": float(visual.amax(1).median()),
                  "tactile_peak_median": float(tactile.amax(1).median()),
                  "visual_cells_above_threshold_median": float((visual >= thr * visual.amax(1, keepdim=True)).float().sum(1).median()),
                  "tactile_cells_above_threshold_median": float((tactile >= thr * tactile.amax(1, keepdim=True)).float().sum(1).median()),
                  "shares": []}
        for row in readout_set(visual, tactile, args.shares, thr):
            err = (model.decode(row.pop("code")) - true).norm(dim=-1)
            result["shares"].append({**row, "mean_error_m": float(err.mean()), "rms_error_m": float(err.square().mean().sqrt())})
    atomic_write_json(out / "read_out.json", result)
    print(json.dumps(result, indent=1))


def touch_aliasing(args) -> None:
    import torch

    from torchgf.experiments.sensed_stream import CHUNK
    from torchgf.functional.place_cells import idiothetic_place_rate, place_code_spread, population_vector

    out = Path(args.out)
    result = {"seed": args.seed, "tactile": args.tactile}
    with torch.no_grad():
        cfg, model, stream = _explored_model(args)
        w = cfg.world
        half, centres = w.arena_size / 2, model.place_cells.active_centres
        n_obstacles = 5 if w.object_size[0] > 0 and w.object_size[1] > 0 else 4
        matched_obstacle = _nearest_obstacle(centres, half, w.object_center, w.object_size)
        pi_centres = model.path_integration.active_centres
        for cond in ("light", "dark"):
            phase = stream[cond]
            border = phase["ir"].amax(-1) > 0
            keys = ("features", "proximity", "brightness")
            heading = phase["odometry"][:, 2]
            outs = [model.step(*(phase[k][i:i + CHUNK] for k in keys), heading=heading[i:i + CHUNK])
                    for i in range(0, border.shape[0], CHUNK)]
            steps = type(outs[0])(*(torch.cat(x) for x in zip(*outs)))
            tactile_rates = model.tactile_cells(model.tactile_input(phase["proximity"], heading))
            winner = tactile_rates[border].argmax(-1)
            at = _nearest_obstacle(phase["pose"][border, :2], half, w.object_center, w.object_size)
            spread = {}
            for name, gates in (("touch_only", (0.0, 1.0)), ("vision_only", (1.0, 0.0))):
                code = model.place_code(steps, torch.tensor(gates))[border]
                spread[name] = float(place_code_spread(code, centres, threshold=model.code_threshold)[0].mean())
            pi_code = model.path_integration(phase["odometry"][border, :2])
            spread["idiothetic"] = float(place_code_spread(pi_code, pi_centres, threshold=model.code_threshold)[0].mean())
            spread["all_place_cells"] = float(place_code_spread(centres.new_ones(1, centres.shape[0]), centres)[0][0])
            true = phase["pose"][border, :2]
            touch = model.place_code(steps, torch.tensor((0.0, 1.0)))[border]
            self_motion = idiothetic_place_rate(phase["odometry"][border, :2], centres, model.path_integration.sigma)
            decoded = {"touch_only": model.decode(touch), "centre_guess": pi_centres.mean(0).expand_as(true),
                       "path_integration": population_vector(self_motion, centres, threshold=model.code_threshold),
                       "touch_times_path_integration": population_vector(touch * self_motion, centres,
                                                                         threshold=model.code_threshold),
                       "obstacle_centroid": _label_centroids(true, at, n_obstacles)}
            result[cond] = {"border_steps": int(border.sum()),
                            "obstacle_at_vs_best_matching_tactile_cell": _agreement(at, matched_obstacle[winner], n_obstacles),
                            "code_spread_m": spread,
                            "border_error_m": {k: float((v - true).norm(dim=-1).mean()) for k, v in decoded.items()},
                            "touch_only_error_at_boards_m": _board_error(decoded["touch_only"], true, at),
                            "obstacle_at_vs_best_matching_tactile_cell_times_path_integration": _agreement(
                                at, matched_obstacle[(tactile_rates[border] * self_motion).argmax(-1)], n_obstacles),
                            "error_m_best_matching_tactile_cell": float(
                                (centres[winner] - phase["pose"][border, :2]).norm(dim=-1).mean())}
    name = "touch_aliasing.json" if args.tactile == "egocentric" else f"touch_aliasing_{args.tactile}.json"
    atomic_write_json(out / name, result)
    print(json.dumps(result, indent=1))


def ceilings_table(result: dict) -> str:
    """The median errors (m) of :func:`~torchgf.experiments.gating_ceilings.localisation_ceilings`
    as a Markdown table: one row per stage, columns light/dark x all/open/border."""
    from torchgf.experiments.gating_ceilings import STAGES

    cols = [(c, r) for c in CONDITIONS for r in ("all", *REGIONS)]
    lines = ["| stage | pathway | " + " | ".join(f"{c}, {r}" for c, r in cols) + " |",
             "|---|---|" + "---|" * len(cols)]
    for name, pathway in STAGES:
        cells = []
        for c, r in cols:
            v = result["errors_m"][c][r][name]["median"]
            cells.append("-" if v is None else f"{v:.3f}")
        lines.append(f"| {name} | {pathway} | " + " | ".join(cells) + " |")
    n = {f"{c}, {r}": result["errors_m"][c][r]["centre_guess"]["n"] for c, r in cols}
    lines.append("")
    lines.append(f"Test poses per column: {n}.")
    return "\n".join(lines) + "\n"


def ceilings(args) -> None:
    from omegaconf import OmegaConf

    from torchgf.experiments.gating_ceilings import localisation_ceilings

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = OmegaConf.to_object(_compose([*args.base, f"seed={args.seed}"]).experiment)
    result = localisation_ceilings(cfg, args.seed, step=args.grid_step, n_headings=args.headings)
    result["overrides"] = list(args.base)
    atomic_write_json(out / "ceilings.json", result)
    table = ceilings_table(result)
    (out / "ceilings.md").write_text(table)
    print(table)
    print(json.dumps({"cells": result["cells"], "view_distance": result["view_distance"]}, indent=1))


#: The vision stages the light sweep tabulates: the model's vision-only read-out and its ceilings.
SWEEP_STAGES = ("place_visual_pv", "gabor", "raw_image", "centre_guess")


def sensor_overrides(setting: str) -> list[str]:
    """The config overrides of a light-sweep sensor setting: ``fixed`` (none: the configured
    camera) or ``agc:CAP`` (an automatic gain capped at ``CAP`` >= 1, ``inf`` uncapped)."""
    if setting == "fixed":
        return []
    kind, _, cap = setting.partition(":")
    try:
        value = float(cap)
    except ValueError:
        value = float("nan")
    if kind != "agc" or not value >= 1.0:
        raise SystemExit(f"--sensors: each setting is 'fixed' or 'agc:CAP' with CAP >= 1 or inf, got {setting!r}")
    return [f"experiment.world.camera_sensor.max_auto_gain={'inf' if math.isinf(value) else value}"]


def light_sweep_table(results: dict) -> str:
    """``results[setting]`` (:func:`~torchgf.experiments.gating_ceilings.light_sweep` plus
    ``wall_s``) as a Markdown table: the median errors (m, whole arena) of :data:`SWEEP_STAGES`,
    the pixel SNR and the mean image, one column per light level."""
    first = next(iter(results.values()))
    levels = [f"{light:g}" for light in first["lights"]]
    lines = ["| sensor | row | " + " | ".join(f"{float(x) * 100:g} %" for x in levels) + " |",
             "|---|---|" + "---|" * len(levels)]
    for setting, r in results.items():
        for stage in SWEEP_STAGES:
            lines.append(f"| {setting} | {stage} | " + " | ".join(
                f"{r['errors_m'][x]['all'][stage]['median']:.3f}" for x in levels) + " |")
        lines.append(f"| {setting} | pixel SNR | " + " | ".join(f"{r['sensor'][x]['pixel_snr']:.1f}" for x in levels) + " |")
        lines.append(f"| {setting} | mean image | " + " | ".join(f"{r['sensor'][x]['image_mean']:.3f}" for x in levels) + " |")
    lines.append("")
    lines.append("Wall time per setting (s): " + ", ".join(f"{k} {r['wall_s']:.0f}" for k, r in results.items())
                 + f"; test poses: {first['n_test_poses']}.")
    return "\n".join(lines) + "\n"


def light_sweep(args) -> None:
    import time

    from omegaconf import OmegaConf

    from torchgf.experiments.gating_ceilings import light_sweep as sweep

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    overrides = {s: sensor_overrides(s) for s in args.sensors}  # every setting checked before the first run
    results = {}
    for setting, extra in overrides.items():
        cfg = OmegaConf.to_object(_compose([*args.base, *extra, f"seed={args.seed}"]).experiment)
        start = time.perf_counter()
        r = sweep(cfg, args.seed, args.lights, step=args.grid_step, n_headings=args.headings)
        r["wall_s"] = time.perf_counter() - start
        r["overrides"] = [*args.base, *extra]
        results[setting] = r
        print(f"{setting}: {r['wall_s']:.0f} s", flush=True)
        atomic_write_json(out / "light_sweep.json", results)
    table = light_sweep_table(results)
    (out / "light_sweep.md").write_text(table)
    print(table)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="study", required=True)
    for name in ("seeds", "cue-combination", "touch-aliasing", "ceilings", "light-sweep", "read-out"):
        p = sub.add_parser(name)
        p.add_argument("--out", required=True)
        p.add_argument("--debug", action="store_true", help="the debug config (short phases)")
        p.add_argument("--override", action="append", default=[], help="key=value for every run")
    sub.choices["seeds"].add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    sub.choices["seeds"].add_argument("--signals", nargs="+", default=["place_code", "path_integration"])
    sub.choices["seeds"].add_argument("--tactile", nargs="+", choices=("egocentric", "allocentric"),
                                      default=["egocentric", "allocentric"],
                                      help="the model's tactile codings (experiment.model.tactile)")
    sub.choices["seeds"].add_argument("--sequential", action="store_true",
                                      help="run the seeds one after the other (no batch), for comparison")
    cc = sub.choices["cue-combination"]
    cc.add_argument("--seed", type=int, default=0)
    cc.add_argument("--light", type=float, nargs="+", default=[1.0, 0.5, 0.2, 0.1, 0.05],
                    help="the dark condition's light levels (fractions of full light; the light-sweep's)")
    cc.add_argument("--ir-noise", type=float, nargs="+", default=[1.0], help="IR noise scales")
    cc.add_argument("--sensor", default="agc:8",
                    help="the camera sensor setting, as in light-sweep: fixed, or agc:CAP (default agc:8)")
    cc.add_argument("--tactile", nargs="+", choices=("egocentric", "allocentric"), default=["egocentric", "allocentric"],
                    help="the model's tactile codings (experiment.model.tactile)")
    cc.add_argument("--signals", nargs="+", default=["path_integration", "place_code"],
                    help="the quality signals (experiment.model.quality)")
    sub.choices["touch-aliasing"].add_argument("--seed", type=int, default=0)
    sub.choices["touch-aliasing"].add_argument("--tactile", choices=("egocentric", "allocentric"), default="egocentric",
                                               help="the model's tactile coding (experiment.model.tactile)")
    ro = sub.choices["read-out"]
    ro.add_argument("--seed", type=int, default=0)
    ro.add_argument("--tactile", choices=("egocentric", "allocentric"), default="allocentric",
                    help="the model's tactile coding (experiment.model.tactile)")
    ro.add_argument("--condition", choices=CONDITIONS, default="dark")
    ro.add_argument("--region", choices=REGIONS, default="border")
    ro.add_argument("--shares", type=float, nargs="+", default=[0.0, 0.01, 0.02, 0.05, 0.1, 0.5, 1.0],
                    help="vision shares s of the fixed weightings (s, 1 - s)")
    ce = sub.choices["ceilings"]
    ce.add_argument("--seed", type=int, default=0)
    ce.add_argument("--grid-step", type=float, default=0.05, help="test grid spacing (m)")
    ce.add_argument("--headings", type=int, default=8, help="test headings per grid position")
    ls = sub.choices["light-sweep"]
    ls.add_argument("--seed", type=int, default=0)
    ls.add_argument("--lights", type=float, nargs="+", default=[1.0, 0.5, 0.2, 0.1, 0.05],
                    help="light levels (fractions of full light)")
    ls.add_argument("--sensors", nargs="+", default=["fixed", "agc:8", "agc:inf"],
                    help="camera sensor settings: fixed, or agc:CAP (automatic gain capped at CAP, inf: none)")
    ls.add_argument("--grid-step", type=float, default=0.05, help="test grid spacing (m)")
    ls.add_argument("--headings", type=int, default=8, help="test headings per grid position")
    args = parser.parse_args(argv)
    args.base = (["debug=gating_light_dark"] if args.debug else []) + list(args.override)
    {"seeds": seeds, "cue-combination": cue_combination, "touch-aliasing": touch_aliasing,
     "ceilings": ceilings, "light-sweep": light_sweep, "read-out": read_out}[args.study](args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
