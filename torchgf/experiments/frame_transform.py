"""``experiment=frame_transform``: the classic gain-field reference-frame transformation
(Pouget & Sejnowski 1997, on which Pugach et al. 2019 build).

A target's position on the retina r (target-in-eye) and the eye's position in the head e
(eye-in-head), each population-coded, are bound by a :class:`~torchgf.nn.GainField` whose output
is the population code of the target's position in the head, h = r + e (target-in-head). The
layer learns the mapping by SGD from random (r, e) pairs; the figure shows the decoded mapping,
its error, the learned weights of one output unit (the diagonal band r + e = h_k that makes the
transformation) and the learning curve.

Metrics: ``decoding_error_deg`` (mean, median, p95, max of |decoded h - true h| on a test set,
degrees), the same before learning, and the final training loss.

Config: ``experiment.layer`` (the GainField's arguments, e.g. ``experiment.layer.mode=factored
experiment.layer.rank=16``), ``experiment.population_code`` (the three codes' options) and
``experiment.optimizer`` (torch.optim.SGD's arguments) are generated from the constructors'
signatures; ``configs/experiment/frame_transform.yaml`` holds what the experiment changes. Resumes
from its per-epoch checkpoint (``resume=true``) to metrics byte-identical to an uninterrupted run.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from hydra_zen import builds, instantiate

from torchgf.experiments.checkpoint import Checkpoint
from torchgf.atomic_files import atomic_savefig
from torchgf.experiments.progress import progress
from torchgf.nn import GainField, PopulationCode

# Nodes generated from the constructors' signatures: every argument the run does not supply
# appears in the config with the constructor's default; the sizes, ranges and the device come
# from the experiment's own settings at run time.
GainFieldConfig = builds(GainField, populate_full_signature=True, zen_partial=True,
                         zen_exclude=("in1_features", "in2_features", "out_features", "device", "dtype"))
PopulationCodeConfig = builds(PopulationCode, populate_full_signature=True, zen_partial=True,
                              zen_exclude=("n_units", "low", "high", "sigma", "device", "dtype"))
SGDConfig = builds(torch.optim.SGD, populate_full_signature=True, zen_partial=True, zen_exclude=("params",))


@dataclass
class Config:
    name: str = "frame_transform"
    n_retina: int = 41  # units coding target-in-eye
    n_eye: int = 41  # units coding eye-in-head
    n_head: int = 81  # units coding target-in-head
    retina_range_deg: float = 40.0  # r in [-range, range]
    eye_range_deg: float = 40.0  # e in [-range, range]
    tuning_width: float = 1.0  # tuning sigma, in unit spacings
    layer: Any = field(default_factory=GainFieldConfig)  # the GainField (mode: full, sparse, factored, diagonal)
    population_code: Any = field(default_factory=PopulationCodeConfig)  # the three codes' shared options
    optimizer: Any = field(default_factory=SGDConfig)  # on the mean squared error per output unit
    n_train: int = 8192
    n_test: int = 2048
    epochs: int = 40
    batch_size: int = 64


def _codes(cfg: Config, device, dtype):
    code = instantiate(cfg.population_code)

    def make(n, half):
        spacing = 2 * half / (n - 1)
        return code(n, low=-half, high=half, sigma=cfg.tuning_width * spacing, device=device, dtype=dtype)

    head_half = cfg.retina_range_deg + cfg.eye_range_deg
    return make(cfg.n_retina, cfg.retina_range_deg), make(cfg.n_eye, cfg.eye_range_deg), make(cfg.n_head, head_half)


def _sample(n: int, cfg: Config, gen: torch.Generator, device, dtype):
    r = (torch.rand(n, generator=gen, dtype=dtype) * 2 - 1) * cfg.retina_range_deg
    e = (torch.rand(n, generator=gen, dtype=dtype) * 2 - 1) * cfg.eye_range_deg
    return r.to(device), e.to(device)


def decoding_errors(layer: GainField, retina: PopulationCode, eye: PopulationCode, head: PopulationCode, r, e) -> torch.Tensor:
    """|decoded target-in-head - (r + e)| in degrees, ``(N,)``."""
    with torch.no_grad():
        out = layer(retina(r), eye(e))
    return (head.decode(out.clamp_min(0.0)) - (r + e)).abs()


def _summary(err: torch.Tensor) -> dict:
    return {
        "mean": float(err.mean()),
        "median": float(err.median()),
        "p95": float(err.quantile(0.95)),
        "max": float(err.max()),
    }


def check(cfg: Config, run_dir: Path | None = None) -> None:
    """Refuse a bad config before the run starts: the sizes and ranges by name, and the layer, the
    codes and the optimizer built (the layer and codes on the ``meta`` device: no memory)."""
    from torchgf.experiments.config_checks import built, check_ints, check_numbers

    check_ints(cfg, ("n_train", "n_test", "epochs", "batch_size"))
    check_ints(cfg, ("n_retina", "n_eye", "n_head"), low=2)
    check_numbers(cfg, ("retina_range_deg", "eye_range_deg", "tuning_width"), low=0.0, low_open=True)
    meta = torch.device("meta")
    built("experiment.population_code", _codes, cfg, meta, torch.float32)
    built("experiment.layer", lambda: instantiate(cfg.layer)(cfg.n_retina, cfg.n_eye, cfg.n_head, device=meta,
                                                               dtype=torch.float32))
    built("experiment.optimizer", lambda: instantiate(cfg.optimizer)([torch.nn.Parameter(torch.zeros(1))]))


CHECKPOINT_ENTRIES = {"model": dict, "optimizer": dict, "generator": torch.Tensor, "losses": list}


def run(cfg: Config, run_dir: Path, *, seed: int, device: torch.device, checkpoint: Checkpoint | None = None) -> dict:
    if cfg.n_train < 1 or cfg.n_test < 1 or cfg.epochs < 1 or cfg.batch_size < 1:
        raise ValueError(f"n_train, n_test, epochs and batch_size must be >= 1, got {cfg.n_train}, {cfg.n_test}, {cfg.epochs}, {cfg.batch_size}")
    dtype = torch.float32
    gen = torch.Generator().manual_seed(seed)
    retina, eye, head = _codes(cfg, device, dtype)
    layer = instantiate(cfg.layer)(cfg.n_retina, cfg.n_eye, cfg.n_head, device=device, dtype=dtype)
    optimizer = instantiate(cfg.optimizer)(layer.parameters())
    lr = optimizer.param_groups[0]["lr"]

    r_train, e_train = _sample(cfg.n_train, cfg, gen, device, dtype)
    r_test, e_test = _sample(cfg.n_test, cfg, gen, device, dtype)
    x_train, y_train, d_train = retina(r_train), eye(e_train), head(r_train + e_train)
    err_before = decoding_errors(layer, retina, eye, head, r_test, e_test)

    losses: list[float] = []
    first_epoch = 0
    saved = checkpoint.load(total_steps=cfg.epochs, entries=CHECKPOINT_ENTRIES) if checkpoint is not None else None
    if saved is not None:
        checkpoint.restore(layer, saved, "model")
        checkpoint.restore(optimizer, saved, "optimizer")
        checkpoint.restore(gen, saved, "generator")
        losses, first_epoch = list(saved["losses"]), int(saved["step"])
    for epoch in progress(range(first_epoch, cfg.epochs), desc="frame_transform: epochs", initial=first_epoch, total=cfg.epochs):
        order = torch.randperm(cfg.n_train, generator=gen).to(device)
        total = 0.0
        for start in range(0, cfg.n_train, cfg.batch_size):
            idx = order[start:start + cfg.batch_size]
            loss = torch.nn.functional.mse_loss(layer(x_train[idx], y_train[idx]), d_train[idx])
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            total += loss.item() * idx.numel()
        losses.append(total / cfg.n_train)
        if not torch.isfinite(torch.tensor(losses[-1])):
            raise FloatingPointError(f"training diverged at epoch {len(losses)} (loss {losses[-1]}): lower experiment.optimizer.lr={lr}")
        if checkpoint is not None:
            checkpoint.maybe_save(epoch + 1, {"model": layer.state_dict(), "optimizer": optimizer.state_dict(),
                                              "generator": gen.get_state(), "losses": losses})

    err_after = decoding_errors(layer, retina, eye, head, r_test, e_test)

    from torchgf.plotting.frame_transform import plot_frame_transform

    grid = torch.linspace(-1, 1, 41, dtype=dtype)
    rg, eg = torch.meshgrid(grid * cfg.retina_range_deg, grid * cfg.eye_range_deg, indexing="ij")
    with torch.no_grad():
        decoded = head.decode(layer(retina(rg.flatten().to(device)), eye(eg.flatten().to(device))).clamp_min(0.0)).view(41, 41).cpu()
    unit = cfg.n_head // 2
    fig = plot_frame_transform(
        retina_deg=rg, eye_deg=eg, decoded_head_deg=decoded,
        unit_weights=layer.dense_weight()[unit].detach().cpu(), unit_preferred_deg=float(head.centers[unit]),
        retina_centers=retina.centers.cpu(), eye_centers=eye.centers.cpu(), losses=losses,
        error_before=err_before.cpu(), error_after=err_after.cpu(),
    )
    atomic_savefig(fig, run_dir / "frame_transform.png", dpi=110)

    return {
        "mode": cfg.layer.mode,
        "decoding_error_deg": _summary(err_after),
        "decoding_error_deg_before_learning": _summary(err_before),
        "head_unit_spacing_deg": float(head.spacing),
        "final_train_loss": losses[-1],
        "train_loss_by_epoch": losses,
    }


def summary(metrics: dict) -> dict:
    """The key metrics logged at the end of a run."""
    err, before = metrics["decoding_error_deg"], metrics["decoding_error_deg_before_learning"]
    return {"mode": metrics["mode"],
            "decoding error (deg): median, p95": f"{err['median']:.3g}, {err['p95']:.3g} "
                                                  f"(before learning {before['median']:.3g}, {before['p95']:.3g})",
            "head unit spacing (deg)": metrics["head_unit_spacing_deg"],
            "final train loss": metrics["final_train_loss"]}
