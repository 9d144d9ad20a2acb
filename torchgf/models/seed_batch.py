"""S seeds of :class:`~torchgf.models.SpatialLearningModel` run as one, with a leading seed dimension.

A Strösslin step is some 60 small tensor operations (a few microseconds each: dispatch, not
arithmetic), so S seeds run one after the other pay S times the dispatch.
:class:`~torchgf.models.SeedBatch` holds one model per seed and runs the two loops that step one
row at a time, exploration (:meth:`~torchgf.models.SeedBatch.explore_sequence`) and gate learning
(:meth:`~torchgf.models.SeedBatch.learn_sequence_`), as one loop over time whose every operation
covers all seeds:

- each seed's growing synapse banks (the place cells' and the superior colliculus') are views of
  one ``(S, capacity, K)`` storage for the length of the exploration, preallocated to the largest
  seed's capacity; each seed keeps its own cell count, the rows past it are zero and masked (their
  weights are 0, so eq. 3 gives them rate 0 and eq. 2 does not move them);
- the rare events that change a population's size (a new location, a new SC cell) run per seed
  through that seed's own model, writing into the shared storage;
- each seed keeps its own random stream (its ``torch.Generator``): the exploratory noise of a seed
  is drawn from its generator exactly as its single-seed run draws it.

Each seed's model after a batched call holds what the same calls of the single-seed methods
leave: the same cells, and weights equal up to the float order of the batched reductions (the
place-code read-out's ``(2, N) @ (N, 4)`` product over padded rows: equal in every case measured).
"""

from __future__ import annotations

from typing import Optional, Sequence

import torch
from torch import Tensor

from torchgf._checks import check_stream, check_tensor
from torchgf.functional import place_cells as F
from torchgf.functional.hebbian import synaptic_weighted_mean
from torchgf.models.spatial_exploration import EXPLORE_ROWS
from torchgf.models.spatial_learning import SpatialLearningModel, StepOutput

__all__ = ["SeedBatch"]

#: The most normal draws taken as one tensor: a CPU generator fills a tensor of fewer than 16
#: elements with its scalar sampler, one value after the other, so 7 steps' (1, 2) noise drawn as
#: one (7, 2) tensor is the same numbers (16 or more take the vectorised sampler, which gives others).
_NOISE_VALUES = 15

#: Settings that must agree across the seeds of one batch (one shared loop runs them).
_SHARED = (
    ("quality", lambda m: m.quality), ("code_threshold", lambda m: m.code_threshold),
    ("combination", lambda m: m.combination),
    ("gate_baseline", lambda m: m.unperturbed_baseline), ("place_lr", lambda m: m.place_cells.lr),
    ("place_fan_in", lambda m: (m.place_cells.visual.fan_in, m.place_cells.tactile.fan_in)),
    ("sc", lambda m: (m.colliculus.lr, m.colliculus.multimodal.k, m.colliculus.visual_threshold,
                      m.colliculus.tactile_threshold, m.colliculus.novelty_threshold,
                      m.colliculus.unimodal_visual.synapses.fan_in, m.colliculus.multimodal.visual.fan_in)),
    ("gating", lambda m: (m.gating.gain, m.gating.lr, m.gating.exploration_std, m.gating.max_gate, m.gating.post,
                          m.gating.baseline_rate, m.gating.decay, m.gating.min_weight, m.gating.max_weight, m.gating.n_inputs,
                          m.gating.n_outputs)),
    ("place_sigma", lambda m: m.path_integration.sigma), ("n_features", lambda m: m.view_cells.n_inputs),
    ("device and dtype", lambda m: (m.gating.weight.device, m.gating.weight.dtype)),
)


class _StackedBanks:
    """One :class:`~torchgf.nn.hebbian.HebbianSynapses` bank per seed whose buffers are views of
    ``(S, capacity, K)`` storage (:meth:`bind`); a bank that grew past the storage (its buffers
    replaced by larger ones) is noticed by :meth:`refresh` and the storage rebuilt."""

    names = ("pre_index", "weight", "mask")

    def __init__(self, banks: list) -> None:
        self.banks = banks
        self.bind()

    def bind(self) -> None:
        cap = max(b.capacity for b in self.banks)
        for name in self.names:
            first = getattr(self.banks[0], name)
            storage = first.new_zeros((len(self.banks), cap, *first.shape[1:]))
            for s, bank in enumerate(self.banks):
                buf = getattr(bank, name)
                storage[s, : buf.shape[0]] = buf
                setattr(bank, name, storage[s])
            setattr(self, name, storage)
        self._ptrs = [b.weight.data_ptr() for b in self.banks]

    def refresh(self) -> None:
        if any(b.weight.data_ptr() != p for b, p in zip(self.banks, self._ptrs)):
            self.bind()  # copies every bank's rows, the grown one's from its new buffers

    def unbind(self) -> None:
        """Each bank its own buffers again (a view would keep, and ``state_dict`` save, the whole storage)."""
        for bank in self.banks:
            for name in self.names:
                setattr(bank, name, getattr(bank, name).clone())

    def counts(self) -> list[int]:
        return [b.n_cells for b in self.banks]

    def gather(self, rates: Tensor) -> Tensor:
        """``(S, M)`` presynaptic rates -> ``(S, capacity, K)`` at every synapse (rows past a seed's count: its cell 0)."""
        s, cap, k = self.pre_index.shape
        return rates.gather(1, self.pre_index.view(s, cap * k)).view(s, cap, k)


def _weighted_mean(gathered: Tensor, weight: Tensor) -> Tensor:
    """Eq. (3) with a leading seed dim: ``(S, N, K)`` rates at the synapses and weights -> ``(S, N)``
    (:func:`~torchgf.functional.hebbian.synaptic_weighted_mean` is elementwise over the leading dims)."""
    return synaptic_weighted_mean(gathered, weight)


def _hebbian_new(weight: Tensor, gathered: Tensor, post: Tensor, mask: Tensor, lr: float) -> Tensor:
    """One row's eq. (2) step as :class:`~torchgf.nn.hebbian.HebbianSynapses` takes it (a batch of
    one: its sum over the batch is the row itself), for every seed."""
    return torch.add(weight, (post[..., None] * (gathered - weight)).mul_(mask), alpha=lr)


def _pad(rows: Sequence[Tensor], width: int) -> Tensor:
    """``(T, N_s)`` per seed -> ``(S, T, width)``, zeros past each seed's ``N_s``."""
    out = rows[0].new_zeros((len(rows), rows[0].shape[0], width))
    for s, r in enumerate(rows):
        out[s, :, : r.shape[1]] = r
    return out


class SeedBatch:
    """S :class:`~torchgf.models.SpatialLearningModel` (one per seed, built with the same settings)
    whose exploration and gate learning run as one loop with a leading seed dimension.

    The models stay ordinary single-seed models: sensing, :meth:`~torchgf.models.SpatialLearningModel.step`,
    calibration and evaluation use each model directly; :meth:`explore_sequence` and
    :meth:`learn_sequence_` take one stream per seed and leave each model as its single-seed call
    would (the module's docstring says how far the floats agree).

    Args:
        models: the seeds' models, all with the same settings (their reward constants may differ:
            each seed calibrates its own).
    """

    def __init__(self, models: Sequence[SpatialLearningModel]) -> None:
        models = list(models)
        if not models:
            raise ValueError("SeedBatch needs at least one model")
        for i, m in enumerate(models):
            if not isinstance(m, SpatialLearningModel):
                raise TypeError(f"models[{i}] must be a SpatialLearningModel, got {type(m).__name__}")
            if m.tactile != "egocentric":  # its exploration reads the tactile cells from the proximity
                raise ValueError(f"SeedBatch runs the paper's egocentric tactile cells only; models[{i}] has "
                                 f"tactile={m.tactile!r}: run its seeds one at a time")
        for name, get in _SHARED:
            values = [get(m) for m in models]
            if any(v != values[0] for v in values[1:]):
                raise ValueError(f"the models of a SeedBatch must share their {name} settings, got {values}")
        if len({id(m) for m in models}) != len(models):
            raise ValueError("the models of a SeedBatch must be distinct objects (one per seed)")
        self.models = models

    def __len__(self) -> int:
        return len(self.models)

    # -- phase 1 ----------------------------------------------------------------------------------
    @torch.no_grad()
    def explore_sequence(self, streams: Sequence[dict]) -> None:
        """:meth:`~torchgf.models.SpatialLearningModel.explore_sequence` for every seed, one stream
        each, as one loop.

        Args:
            streams: per seed a dict with the arguments of
                :meth:`~torchgf.models.SpatialLearningModel.explore_sequence` by name (``features``, ``proximity``,
                ``brightness``, ``position``, ``new_location``, ``snapshot_features``,
                ``snapshot_proximity``); all streams have the same number of steps T.

        Between the steps where some seed reaches a new location, each seed's sensory cells and
        idiothetic code do not change: their rates are computed per seed for each of its own
        stretches (as the single-seed method does), the allothetic synapses of all seeds learn row
        by row in one ``(S, N, K)`` update, and the superior colliculus of all seeds explores step
        by step in one update (a seed that creates SC cells at a step takes that step through its
        own model). Each stream is checked once, here; a non-finite weight is looked for once per
        stretch and raises ``FloatingPointError`` (the stretch's weights are then already written).
        """
        streams = self._check_explore(streams)
        models = self.models
        n_seeds, t_steps = len(models), streams[0]["features"].shape[0]
        place = _StackedBanks([m.place_cells.visual for m in models] + [m.place_cells.tactile for m in models])
        sc = [_StackedBanks([getattr(getattr(m.colliculus, pop), bank) for m in models])
              for pop, bank in (("unimodal_visual", "synapses"), ("unimodal_tactile", "synapses"),
                                ("multimodal", "visual"), ("multimodal", "tactile"))]
        try:
            self._explore(streams, t_steps, n_seeds, place, sc)
        finally:
            for stack in (place, *sc):
                stack.unbind()

    def _check_explore(self, streams: Sequence[dict]) -> list[dict]:
        streams = list(streams)
        if len(streams) != len(self.models):
            raise ValueError(f"need one stream per seed ({len(self.models)}), got {len(streams)}")
        keys = ("features", "proximity", "brightness", "position", "new_location", "snapshot_features",
                "snapshot_proximity")
        d, t_steps = self.models[0].view_cells.n_inputs, None
        out = []
        for i, st in enumerate(streams):
            missing = [k for k in keys if k not in st]
            if missing:
                raise ValueError(f"streams[{i}] lacks {', '.join(missing)}")
            f, nl = st["features"], st["new_location"]
            check_tensor(f, f"streams[{i}].features", ndim=2, last=d, dims=f"(T, {d})")
            if t_steps is None:
                t_steps = f.shape[0]
            if f.shape[0] != t_steps:
                raise ValueError(f"every stream must have the same number of steps ({t_steps}), "
                                 f"streams[{i}] has {f.shape[0]}")
            check_tensor(nl, f"streams[{i}].new_location", ndim=1)
            if nl.dtype != torch.bool:
                raise TypeError(f"streams[{i}].new_location must be a bool tensor, got {nl.dtype}")
            n_snap = st["snapshot_features"].shape[0] if st["snapshot_features"].ndim == 2 else -1
            check_stream(**{f"streams[{i}].{k}": (st[k], shape) for k, shape in (
                ("features", (t_steps, d)), ("proximity", (t_steps, 8)), ("brightness", (t_steps,)),
                ("position", (t_steps, 2)), ("new_location", (t_steps,)), ("snapshot_features", (n_snap, d)),
                ("snapshot_proximity", (n_snap, 8)))})
            starts = nl.nonzero().flatten().tolist()
            if starts and n_snap % len(starts):
                raise ValueError(f"streams[{i}]: {n_snap} snapshots do not split evenly over the {len(starts)} "
                                 f"new locations")
            out.append({**{k: st[k] for k in keys}, "starts": starts,
                        "per_place": n_snap // len(starts) if starts else 0,
                        "bright": st["brightness"].tolist(), "strongest": st["proximity"].amax(-1).tolist()})
        return out

    def _explore(self, streams, t_steps, n_seeds, place, sc) -> None:
        models = self.models
        chunks = set(range(0, t_steps, EXPLORE_ROWS))
        own = [sorted({0, t_steps, *st["starts"], *chunks}) for st in streams]  # each seed's own stretches
        bounds = sorted({b for o in own for b in o})
        col = models[0].colliculus
        lr_place, lr_sc, k_mm = models[0].place_cells.lr, col.lr, col.multimodal.k
        cached: list = [None] * n_seeds  # per seed: (first step, vc, tc, place pre-rates, teacher)
        snap, news = [0] * n_seeds, [set(st["starts"]) for st in streams]
        own_next = [dict(zip(o[:-1], o[1:])) for o in own]
        for a, b in zip(bounds[:-1], bounds[1:]):
            for s, (m, st) in enumerate(zip(models, streams)):
                if a in news[s]:
                    pp = st["per_place"]
                    m.create_place(st["snapshot_features"][snap[s]:snap[s] + pp],
                                   st["snapshot_proximity"][snap[s]:snap[s] + pp], st["position"][a])
                    snap[s] += pp
                if a in own_next[s]:  # a stretch of this seed's own begins: its rates for all of it
                    e = own_next[s][a]
                    vc = m.view_cells(st["features"][a:e])
                    tc = m.tactile_cells(st["proximity"][a:e])
                    # the idiothetic code over the place cells' centres teaches their synapses
                    teacher = F.idiothetic_place_rate(st["position"][a:e], m.place_cells.active_centres,
                                                      m.path_integration.sigma)
                    pre = torch.cat([m.place_cells.visual.gather(vc), m.place_cells.tactile.gather(tc)], 1)
                    cached[s] = (a, vc, tc, pre, torch.cat([teacher, teacher], 1))
            place.refresh()
            self._learn_place(place, cached, a, b, lr_place)
            self._explore_sc(sc, cached, streams, a, b, lr_sc, k_mm)

    def _learn_place(self, place: _StackedBanks, cached, a: int, b: int, lr: float) -> None:
        """The allothetic synapses (visual and tactile banks side by side) of every seed, rows ``a:b``."""
        n_seeds = len(self.models)
        counts = [m.place_cells.n_cells for m in self.models]
        n = max(counts)
        if n == 0:
            return
        k = place.weight.shape[-1]
        rows = b - a
        pre = place.weight.new_zeros((n_seeds, rows, 2 * n, k))
        post = place.weight.new_zeros((n_seeds, rows, 2 * n))
        for s, (first, _, _, p, t) in enumerate(cached):
            c = counts[s]
            p, t = p[a - first:b - first], t[a - first:b - first]
            pre[s, :, :c], pre[s, :, n:n + c] = p[:, :c], p[:, c:]
            post[s, :, :c], post[s, :, n:n + c] = t[:, :c], t[:, c:]
        visual, tactile = place.weight[:n_seeds], place.weight[n_seeds:]
        new = torch.cat([visual[:, :n], tactile[:, :n]], 1)
        mask = torch.cat([place.mask[:n_seeds, :n], place.mask[n_seeds:, :n]], 1)
        for t in range(rows):
            new.add_((post[:, t, :, None] * (pre[:, t] - new)).mul_(mask), alpha=lr)
        if not bool(torch.isfinite(new).all()):
            raise FloatingPointError(f"SeedBatch.explore_sequence (eq. 2 of the place cells): lr={lr:g} left "
                                     f"non-finite weights")
        visual[:, :n].copy_(new[:, :n])
        tactile[:, :n].copy_(new[:, n:])

    @staticmethod
    def _sc_rates(sc: list, vc: Tensor, tc: Tensor, k_mm: float) -> tuple:
        """The SC of every seed at one step: the rates at the UV, UT and MM synapses and the UV, UT
        (eq. 3) and MM (eq. 4) rates, each with the leading seed dim."""
        uv_b, ut_b, mv_b, mt_b = sc
        uv_g, ut_g = uv_b.gather(vc), ut_b.gather(tc)
        uv, ut = _weighted_mean(uv_g, uv_b.weight), _weighted_mean(ut_g, ut_b.weight)
        mv_g, mt_g = mv_b.gather(uv), mt_b.gather(ut)
        mm = (_weighted_mean(mv_g, mv_b.weight) * _weighted_mean(mt_g, mt_b.weight)).mul_(k_mm).tanh_()  # eq. (4)
        return uv_g, ut_g, uv, ut, mv_g, mt_g, mm

    def _explore_sc(self, sc: list, cached, streams, a: int, b: int, lr: float, k_mm: float) -> None:
        """:meth:`SuperiorColliculus.explore <torchgf.nn.superior_colliculus.SuperiorColliculus.explore>`
        of every seed at steps ``a:b``: one batched learning step per time step; a seed that creates
        cells at a step connects them through its own modules, and learns in the batched step."""
        models, n_seeds = self.models, len(self.models)
        col = models[0].colliculus
        rows = b - a
        vcs = [c[1][a - c[0]:b - c[0]] for c in cached]
        tcs = [c[2][a - c[0]:b - c[0]] for c in cached]
        vc = torch.zeros((n_seeds, rows, max(1, max(v.shape[1] for v in vcs))), dtype=vcs[0].dtype,
                         device=vcs[0].device)
        tc = torch.zeros((n_seeds, rows, max(1, max(t.shape[1] for t in tcs))), dtype=tcs[0].dtype,
                         device=tcs[0].device)
        for s in range(n_seeds):
            vc[s, :, : vcs[s].shape[1]] = vcs[s]
            tc[s, :, : tcs[s].shape[1]] = tcs[s]
        for i in range(rows):
            t = a + i
            n_mm = [m.colliculus.multimodal.n_cells for m in models]
            strong = [st["bright"][t] > col.visual_threshold and st["strongest"][t] > col.tactile_threshold
                      and vcs[s].shape[1] > 0 and tcs[s].shape[1] > 0 for s, st in enumerate(streams)]
            if not any(n_mm) and not any(strong):
                continue
            rates = self._sc_rates(sc, vc[:, i], tc[:, i], k_mm)
            if any(strong):  # new cells while no multimodal cell codes the situation (one host sync)
                below = (rates[-1].amax(-1) < col.novelty_threshold).tolist()
                create = [s for s in range(n_seeds) if strong[s] and (n_mm[s] == 0 or below[s])]
                for s in create:  # the seed's own modules connect its new cells (into the shared storage)
                    c = models[s].colliculus
                    c.unimodal_visual.create(vcs[s][i])
                    c.unimodal_tactile.create(tcs[s][i])
                    c.multimodal.create(c.unimodal_visual(vcs[s][i][None])[0], c.unimodal_tactile(tcs[s][i][None])[0])
                if create:
                    for stack in sc:
                        stack.refresh()
                    n_mm = [m.colliculus.multimodal.n_cells for m in models]
                    rates = self._sc_rates(sc, vc[:, i], tc[:, i], k_mm)  # with the new cells
            learn = [c > 0 for c in n_mm]
            if not any(learn):
                continue
            flag = None if all(learn) else torch.tensor(learn, device=vc.device)[:, None, None]
            uv_g, ut_g, uv, ut, mv_g, mt_g, mm = rates
            for bank, g, post in zip(sc, (uv_g, ut_g, mv_g, mt_g), (uv, ut, mm, mm)):
                new = _hebbian_new(bank.weight, g, post, bank.mask, lr)
                bank.weight.copy_(new if flag is None else torch.where(flag, new, bank.weight))
        if not all(bool(torch.isfinite(stack.weight).all()) for stack in sc):
            raise FloatingPointError(f"SeedBatch.explore_sequence (eq. 2 of the superior colliculus): lr={lr:g} "
                                     f"left non-finite weights")

    # -- phase 2 ----------------------------------------------------------------------------------
    @torch.no_grad()
    def learn_sequence_(self, outs: Sequence[StepOutput], generators: Sequence[Optional[torch.Generator]],
                        positions: Sequence[Optional[Tensor]] | None = None) -> list[tuple[Tensor, Tensor, Tensor]]:
        """:meth:`~torchgf.models.SpatialLearningModel.learn_sequence_` for every seed, one stream
        each, as one loop.

        Args:
            outs: per seed a :meth:`~torchgf.models.SpatialLearningModel.step` output over its stream ``(T, ...)``
                (the same T for every seed).
            generators: per seed the generator of its exploratory noise (each advances exactly as
                in the seed's single-seed call).
            positions: per seed the odometry ``(T, 2)`` (m); needed for ``quality="path_integration"``.
        Returns:
            per seed the stacked gates ``(T, 2)``, emitted gates ``(T, 2)`` and quality signals ``(T,)``.
        """
        models = self.models
        n_seeds = len(models)
        outs, generators = list(outs), list(generators)
        positions = [None] * n_seeds if positions is None else list(positions)
        if not (len(outs) == len(generators) == len(positions) == n_seeds):
            raise ValueError(f"need one output, generator and position stream per seed ({n_seeds}), got "
                             f"{len(outs)}, {len(generators)} and {len(positions)}")
        t_steps = outs[0].inputs.shape[0] if outs[0].inputs.ndim == 2 else -1
        m0 = models[0]
        net = m0.gating
        for s, (m, out, pos) in enumerate(zip(models, outs, positions)):
            if m.quality == "path_integration" and pos is None:
                raise ValueError(f"quality='path_integration' needs the odometry position (T, 2) of each sample "
                                 f"(positions[{s}])")
            n = m.place_cells.n_cells
            check_stream(**{f"outs[{s}].inputs": (out.inputs, (t_steps, net.n_inputs)),
                            f"outs[{s}].visual_term": (out.visual_term, (t_steps, n)),
                            f"outs[{s}].tactile_term": (out.tactile_term, (t_steps, n)),
                            f"positions[{s}]": (pos, (t_steps, 2))})
            for name, x in (("visual_term", out.visual_term), ("tactile_term", out.tactile_term),
                            ("inputs", out.inputs)):
                if x.dtype != net.weight.dtype or x.device != net.weight.device:
                    raise ValueError(f"outs[{s}].{name} must be {net.weight.dtype} on {net.weight.device}, got "
                                     f"{x.dtype} on {x.device}")
        if t_steps == 0:
            return [(o.gates[:0], o.gates[:0], o.gates.new_zeros(0)) for o in outs]
        return self._learn(outs, generators, positions, t_steps)

    def _learn(self, outs, generators, positions, t_steps):
        models, n_seeds = self.models, len(self.models)
        m0, net = models[0], models[0].gating
        dtype, dev = net.weight.dtype, net.weight.device
        counts = [m.place_cells.n_cells for m in models]
        n = max(counts)
        visual = _pad([o.visual_term for o in outs], n)  # (S, T, N)
        tactile = _pad([o.tactile_term for o in outs], n)
        inputs = torch.stack([o.inputs for o in outs])  # (S, T, 5)
        moments = visual.new_zeros((n_seeds, n, 4))
        fallback = visual.new_zeros((n_seeds, 1, 3))  # a silent code's mean: the centres' (single-seed: .mean(0))
        for s, m in enumerate(models):
            mo = m.place_cells.moments
            moments[s, : counts[s]] = mo
            fallback[s, 0] = mo[:, :3].mean(0)
        pi = m0.quality == "path_integration"
        if pi:
            # the idiothetic code's population vector at the odometry: what the allothetic code is rated against
            target = torch.stack([F.population_vector(m.path_integration(p.to(dev)), m.path_integration.active_centres,
                                                      threshold=m.code_threshold).to(dtype)
                                  for m, p in zip(models, positions)])
        else:
            consts = [m.reward.constants for m in models]

            def col(f):
                return torch.tensor([f(c) for c in consts], dtype=dtype, device=dev)[:, None]

            sigma_opt, size_coef, d_size = (col(lambda c: c["sigma_opt"]), col(lambda c: -0.5 / c["sigma_size"] ** 2),
                                            col(lambda c: c["d_size"]))
            act_opt, act_coef, d_act = (col(lambda c: c["act_opt"]), col(lambda c: -0.5 / c["sigma_act"] ** 2),
                                        col(lambda c: c["d_act"]))
        noise = torch.stack([self._noise(g, t_steps, net.n_outputs, dtype, dev) for g in generators])  # (S, T, 2)
        weight = torch.stack([m.gating.weight for m in models])  # (S, 2, 5)
        baseline_run = torch.stack([m.gating.reward_baseline for m in models])  # (S,)
        saved = weight.clone(), baseline_run.clone()
        unperturbed, k = m0.unperturbed_baseline, (2 if m0.unperturbed_baseline else 1)
        thr, sigma = m0.readout_threshold, m0.path_integration.sigma
        gain, max_gate, std, lr = net.gain, net.max_gate, net.exploration_std, net.lr
        fluct, rate_b, decay_form = net.post == "fluctuation", net.baseline_rate, net.decay
        gates_, emitted_, rewards_ = [], [], []
        for t in range(t_steps):
            x = inputs[:, t:t + 1]  # (S, 1, 5)
            gates = torch.bmm(x, weight.transpose(1, 2)).mul_(gain).clamp_(0.0, max_gate)  # (S, 1, 2)
            emitted = (gates + std * noise[:, t:t + 1]).clamp(0.0, max_gate)
            g = torch.cat([emitted, gates], 1) if unperturbed else emitted  # (S, k, 2)
            v, tt = visual[:, t:t + 1], tactile[:, t:t + 1]
            if unperturbed:
                v, tt = v.expand(n_seeds, 2, n), tt.expand(n_seeds, 2, n)
            code = torch.addcmul(tt * g[..., 1:], v, g[..., :1])  # (S, k, N)
            a = code.clamp_min(0)
            if thr > 0:
                a = a.sub_(thr * a.amax(-1, keepdim=True)).clamp_min_(0)
            sums = torch.bmm(a, moments)  # (S, k, 4)
            total = sums[..., 3:]
            mean = torch.where(total > 0, sums[..., :3] / total, fallback)
            position = mean[..., :2]
            if pi:
                q = (position - target[:, t:t + 1]).norm(dim=-1).div_(-sigma)  # (S, k)
            else:
                spread = mean[..., 2].sub(position.square().sum(-1)).clamp_min_(0).sqrt_()
                # the mean over each seed's own cells: a sum's rounding depends on its length, and a
                # seed's rows padded to the longest differ from its own run's (measured: 13 of 43 lengths)
                activity = torch.stack([code[j, :, :c].mean(-1) for j, c in enumerate(counts)])
                size = (spread - sigma_opt).square_().mul_(size_coef).exp_().sub_(d_size)
                q = size.mul_((activity - act_opt).square_().mul_(act_coef).exp_().sub_(d_act))
            reward = q[:, :1]  # (S, 1)
            if unperturbed:
                modulation = reward - q[:, 1:]
            elif rate_b > 0:
                modulation = reward - baseline_run[:, None]
            else:
                modulation = reward
            post = (emitted - gates if fluct else emitted) * modulation[..., None]  # (S, 1, 2)
            delta = torch.bmm(post.transpose(1, 2), x)
            if decay_form != "none":
                decay = post.abs() if decay_form == "bounded" else post
                delta = delta.sub_(decay.sum(1)[..., None] * weight)
            weight = torch.add(weight, delta, alpha=lr).clamp_(net.min_weight, net.max_weight)
            if not unperturbed and rate_b > 0:
                baseline_run = baseline_run.lerp(reward[:, 0], rate_b)
            gates_.append(gates[:, 0])
            emitted_.append(emitted[:, 0])
            rewards_.append(reward[:, 0])
        if not bool(torch.isfinite(weight).all()):
            weight, baseline_run = saved
            raise FloatingPointError(f"SeedBatch.learn_sequence_ (eq. 2 times the reward): the sequence at "
                                     f"lr={lr:g} would leave non-finite weights; it was refused: no weight was "
                                     f"changed (lower lr, or scale the rewards down)")
        gates_t, emitted_t, rewards_t = torch.stack(gates_, 1), torch.stack(emitted_, 1), torch.stack(rewards_, 1)
        for s, m in enumerate(models):
            m.gating.weight.copy_(weight[s])
            m.gating.reward_baseline.copy_(baseline_run[s])
            m.gating.n_updates.add_(t_steps)
        return [(gates_t[s], emitted_t[s], rewards_t[s]) for s in range(n_seeds)]

    @staticmethod
    def _noise(gen, t_steps: int, width: int, dtype, device) -> Tensor:
        """The ``(T, width)`` exploratory noise :meth:`GatingNetwork.explore
        <torchgf.nn.gating.GatingNetwork.explore>` draws from ``gen`` over T one-row steps."""
        rows = max(1, _NOISE_VALUES // width) if torch.device(device).type == "cpu" else 1
        parts = [torch.randn((min(rows, t_steps - i), width), generator=gen, device=device, dtype=dtype)
                 for i in range(0, t_steps, rows)]
        return torch.cat(parts)
