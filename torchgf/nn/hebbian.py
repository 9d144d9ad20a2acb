"""Hebbian synapses of Strösslin et al. 2002: the learning rule of eq. (2), the weighted-mean rate
of eq. (3), and a bank of sparse synapses onto a growing population of cells.

Eq. (2):  ``dw_ij = eta * r_i * (r_j - w_ij)``, with ``r_i`` the postsynaptic and ``r_j`` the
presynaptic rate; its fixed point is ``w_ij = r_j`` (for ``r_i > 0``). Modulated by a reward ``q``
(the gating network, section 3.3): ``dw_ij = eta * q * r_i * (r_j - w_ij)``.

Eq. (3):  ``r_i = sum_j w_ij r_j / sum_j w_ij``, the weighted mean of the presynaptic rates.

The cells of the model are created while the robot explores ("the most active sensory cells
establish connections to a newly created cell"), so every population grows. :class:`HebbianSynapses`
keeps such a population's synapses in buffers with a preallocated ``capacity`` that doubles when
full; ``state_dict``/``load_state_dict`` round-trip a grown population into a fresh module.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

import contextlib

from torchgf._checks import (MAX_CAPACITY, MAX_FAN_IN, check_finite, check_floating, check_number, check_size,
                             check_step_finite, check_tensor)
from torchgf.functional.hebbian import (_hebbian_update, hebbian_update, reward_modulated_hebbian_update,
                                       synaptic_weighted_mean, weighted_mean_rate)

__all__ = [
    "FusedWeightedMean",
    "GrowingBuffersMixin",
    "HebbianSynapses",
    "all_or_nothing",
    "hebbian_update",
    "reward_modulated_hebbian_update",
    "weighted_mean_rate",
]


def _deprecated(old: str, new: str) -> None:
    import warnings

    warnings.warn(f"{old} is deprecated and will be removed in the next release; use {new}", DeprecationWarning,
                  stacklevel=3)


@contextlib.contextmanager
def all_or_nothing(banks, inputs: tuple = ()):
    """Cell creations and learning steps on several synapse ``banks`` as one: if any of them
    raises (a step refused for a non-finite weight, a bad shape), every bank is put back as it was
    before the block (its cells, synapses and weights), and a non-finite tensor among ``inputs``
    (``(name, tensor)`` pairs, looked at only then) is named in a ``ValueError``."""
    # a new cell writes rows past the old count (of the same buffers, or of grown copies, which
    # leave the old ones as they were); only the old rows' weights can move, so only they are copied
    saved = [(bank, bank._n, bank._n_pre, [getattr(bank, name) for name in bank._growing],
              bank.weight[: bank._n].clone()) for bank in banks]
    try:
        yield
    except Exception:
        with torch.no_grad():
            for bank, n, n_pre, buffers, weight in saved:
                for name, buf in zip(bank._growing, buffers):
                    buf[n:].zero_()
                    setattr(bank, name, buf)
                bank.weight[:n].copy_(weight)
                bank.n_active.fill_(n)
                bank._n, bank._n_pre = n, n_pre
        for name, t in inputs:
            if isinstance(t, Tensor):
                check_finite(t, name)
        raise


def check_steps_finite(steps, rule: str, lr: float, inputs: tuple = ()) -> None:
    """:func:`~torchgf._checks.check_step_finite` of several banks' new weights with one host sync."""
    steps = [s for s in steps if s is not None]
    if steps and not bool(torch.isfinite(torch.cat([s.reshape(-1) for s in steps])).all()):
        for s in steps:
            check_step_finite(s, rule, lr, inputs)


def _grow_rows(t: Tensor, rows: int, fill: float | bool | int = 0) -> Tensor:
    """``t`` with its first dimension extended to ``rows`` (new rows filled with ``fill``)."""
    out = torch.full((rows, *t.shape[1:]), fill, dtype=t.dtype, device=t.device)
    out[: t.shape[0]] = t
    return out


class GrowingBuffersMixin:
    """Helpers for a Module whose buffers named in ``_growing`` grow along their first dimension.

    ``_load_from_state_dict`` resizes those buffers to the loaded shapes first, so a grown
    population loads into a module built with a smaller capacity; ``_after_load`` refreshes caches.
    """

    _growing: tuple[str, ...] = ()
    _n = 0  # the number of cells created (the buffer ``n_active`` holds it for state_dict)

    @property
    def n_cells(self) -> int:
        """The number of cells created so far."""
        return self._n

    def _grow_buffers(self, rows: int) -> None:
        for name in self._growing:
            buf = getattr(self, name)
            fill = False if buf.dtype == torch.bool else 0
            setattr(self, name, _grow_rows(buf, rows, fill))

    def _load_from_state_dict(self, state_dict, prefix, local_metadata, strict, missing_keys, unexpected_keys,
                              error_msgs):
        count = state_dict.get(prefix + "n_active")
        if count is not None:  # a count the stored rows cannot hold would index past them
            rows = min((state_dict[prefix + g].shape[0] for g in self._growing if prefix + g in state_dict),
                       default=None)
            n = int(count) if count.numel() == 1 else None
            if n is None or n < 0 or (rows is not None and n > rows):
                error_msgs.append(f"{prefix}n_active: expected a count in [0, {rows}] (the stored rows), got "
                                  f"{count.tolist()}")
                return
        for name in self._growing:
            key = prefix + name
            if key in state_dict:
                incoming = state_dict[key]
                buf = getattr(self, name)
                if incoming.shape != buf.shape:
                    if incoming.shape[1:] != buf.shape[1:]:
                        error_msgs.append(f"{key}: the loaded shape {tuple(incoming.shape)} differs from this "
                                          f"module's {tuple(buf.shape)} beyond the number of cells")
                        continue
                    setattr(self, name, torch.empty(incoming.shape, dtype=buf.dtype, device=buf.device))
        super()._load_from_state_dict(state_dict, prefix, local_metadata, strict, missing_keys, unexpected_keys,
                                      error_msgs)
        self._after_load()

    def _after_load(self) -> None:  # pragma: no cover - overridden
        pass


class HebbianSynapses(GrowingBuffersMixin, nn.Module):
    r"""Sparse synapses from a presynaptic population onto a growing population of cells.

    Every postsynaptic cell is created by :meth:`connect`, which links it to the (at most)
    ``fan_in`` most active presynaptic cells of that moment with weights equal to their rates (the
    fixed point of eq. 2). :meth:`weighted_mean` is eq. (3); :meth:`learn_` applies eq. (2).

    Args:
        fan_in: K, the most synapses per cell.
        capacity: rows preallocated; the buffers double when a new cell does not fit.
        min_rate: only presynaptic cells with a rate above this are connected.

    Shape:
        - pre_rates: ``(B, M)``, the rates of the M presynaptic cells.
        - weighted_mean: ``(B, N)``, N = :attr:`n_cells`.

    Attributes:
        pre_index: buffer ``(capacity, K)`` long, the presynaptic cell of each synapse.
        weight: buffer ``(capacity, K)``, the synaptic weights ``w_ij`` (0 on unused slots).
        mask: buffer ``(capacity, K)`` bool, which slots hold a synapse.
        n_active: buffer ``()`` long, the number of cells created.
    """

    _growing = ("pre_index", "weight", "mask")

    def __init__(self, fan_in: int, capacity: int = 64, *, min_rate: float = 0.0, device=None, dtype=None) -> None:
        super().__init__()
        check_size(fan_in, "fan_in", MAX_FAN_IN)
        check_size(capacity, "capacity", MAX_CAPACITY)
        self.fan_in = int(fan_in)
        self.min_rate = check_number(min_rate, "min_rate")
        factory = {"device": device}
        self.register_buffer("pre_index", torch.zeros(capacity, fan_in, dtype=torch.long, **factory))
        self.register_buffer("weight", torch.zeros(capacity, fan_in, dtype=dtype, **factory))
        self.register_buffer("mask", torch.zeros(capacity, fan_in, dtype=torch.bool, **factory))
        self.register_buffer("n_active", torch.zeros((), dtype=torch.long, **factory))
        self._n = 0
        self._n_pre = 0  # one more than the highest presynaptic index in use

    @property
    def capacity(self) -> int:
        return self.weight.shape[0]

    @property
    def n_presynaptic(self) -> int:
        """The fewest presynaptic cells a read-out needs (one more than the highest index in use)."""
        return self._n_pre

    def _after_load(self) -> None:
        self._n = int(self.n_active)
        used = self.pre_index[: self._n][self.mask[: self._n]]
        self._n_pre = int(used.max()) + 1 if used.numel() else 0

    def reset_state(self) -> None:
        """Forget every cell (the buffers keep their capacity)."""
        self.pre_index.zero_()
        self.weight.zero_()
        self.mask.zero_()
        self.n_active.zero_()
        self._n = 0
        self._n_pre = 0

    @torch.no_grad()
    def connect(self, pre_rates: Tensor) -> int | list[int]:
        """Create a cell linked to the most active presynaptic cells; return its index.

        Args:
            pre_rates: ``(M,)`` the presynaptic rates now (M >= 1), or ``(S, M)``: S cells at once,
                exactly as S calls would make them (returns the list of their indices).
        """
        check_tensor(pre_rates, "pre_rates", ndim=(1, 2), dims="(M,) or (S, M)")
        if pre_rates.device != self.weight.device:
            raise ValueError(f"pre_rates is on {pre_rates.device} but the synapses are on {self.weight.device}; move one of them")
        check_floating(pre_rates, "pre_rates")
        check_finite(pre_rates, "pre_rates")
        if pre_rates.shape[-1] == 0:
            raise ValueError("pre_rates is empty: there is no presynaptic cell to connect to")
        rows = pre_rates[None] if pre_rates.ndim == 1 else pre_rates
        k = min(self.fan_in, rows.shape[1])
        rates, index = torch.topk(rows, k)  # (S, k), each row sorted: the kept synapses are a prefix
        keep = rates > self.min_rate
        keep[:, 0] |= ~keep.any(1)  # nothing above min_rate: connect to the single most active cell
        first, needed = self._n, self._n + rows.shape[0]
        if needed > self.capacity:
            capacity = self.capacity
            while capacity < needed:
                capacity *= 2
            self._grow_buffers(capacity)
        new = slice(first, needed)
        self.pre_index[new].zero_()
        self.weight[new].zero_()
        self.mask[new].zero_()
        self.pre_index[new, :k] = torch.where(keep, index, 0)
        self.weight[new, :k] = torch.where(keep, rates.to(self.weight.dtype), 0.0)
        self.mask[new, :k] = keep
        self._n_pre = max(self._n_pre, int(index[keep].max()) + 1)
        self._n = needed
        self.n_active.fill_(self._n)
        return first if pre_rates.ndim == 1 else list(range(first, needed))

    def check_pre(self, pre_rates: Tensor, name: str = "pre_rates") -> None:
        """Shape, dtype and device of presynaptic rates ``(B, M)`` (no value is read: no host sync)."""
        check_tensor(pre_rates, name, ndim=2, dims="(B, M)")
        if pre_rates.device != self.weight.device:
            raise ValueError(f"{name} is on {pre_rates.device} but the synapses are on {self.weight.device}; move one of them")
        check_floating(pre_rates, name)
        if pre_rates.shape[1] < self._n_pre:
            raise ValueError(f"{name} must have at least {self._n_pre} presynaptic cells (the synapses reach "
                             f"cell {self._n_pre - 1}), got shape {tuple(pre_rates.shape)}")

    def check_rows(self, pre_rates: Tensor, post_rates: Tensor, lr: float, name: str = "pre_rates") -> float:
        """What a learning step checks before it computes: the learning rate (returned as a float),
        ``(B, M)`` presynaptic rates this bank can read and ``(B, N)`` postsynaptic rates (shapes,
        dtypes and devices: no host sync; the values are judged by the step's result,
        :func:`~torchgf._checks.check_step_finite`)."""
        self.check_pre(pre_rates, name)
        return self._check_post(post_rates, pre_rates.shape[0], lr)

    def _check_post(self, post_rates: Tensor, batch: int, lr: float) -> float:
        lr = check_number(lr, "lr", low=0.0)
        n = self._n
        check_tensor(post_rates, "post_rates", ndim=2, dims=f"({batch}, {n})")
        if post_rates.shape != (batch, n):
            raise ValueError(f"post_rates must have shape ({batch}, {n}), got {tuple(post_rates.shape)}")
        if post_rates.device != self.weight.device:
            raise ValueError(f"post_rates is on {post_rates.device} but the synapses are on {self.weight.device}")
        check_floating(post_rates, "post_rates")
        return lr

    def gather(self, pre_rates: Tensor) -> Tensor:
        """The presynaptic rate at every synapse: ``(B, M)`` -> ``(B, N, K)`` (0 weight on unused slots)."""
        self.check_pre(pre_rates)
        return self._gather(pre_rates)

    def _gather(self, pre_rates: Tensor) -> Tensor:
        n = self._n
        return pre_rates.index_select(1, self.pre_index[:n].reshape(-1)).view(pre_rates.shape[0], n, self.fan_in)

    def weighted_mean(self, pre_rates: Tensor) -> Tensor:
        """Eq. (3) for every cell: ``(B, M)`` -> ``(B, N)`` (0 for a cell whose weights sum to 0)."""
        self.check_pre(pre_rates)
        return weighted_mean_rate(pre_rates, self.pre_index[: self._n], self.weight[: self._n])

    def gathered_mean(self, gathered: Tensor) -> Tensor:
        """Eq. (3) from :meth:`gather`'s ``(B, N, K)`` output: ``(B, N)``, what :meth:`weighted_mean`
        gives for the same rates (a learning step gathers once for the rate and the rule)."""
        return synaptic_weighted_mean(gathered, self.weight[: self._n])

    @torch.no_grad()
    def learn_(self, pre_rates: Tensor, post_rates: Tensor, lr: float, *, gathered: Tensor | None = None) -> None:
        """Apply eq. (2) in place, averaged over the batch; a step that would leave a non-finite
        weight (a non-finite rate, or an overflowing ``lr``) is refused before any weight moves.

        Args:
            pre_rates: ``(B, M)`` presynaptic rates.
            post_rates: ``(B, N)`` postsynaptic rates.
            lr: the learning rate ``eta`` (finite, >= 0).
            gathered: ``self.gather(pre_rates)`` when the caller has it already.
        """
        new = self._step(pre_rates, post_rates, lr, gathered)
        if new is not None:
            check_step_finite(new, "HebbianSynapses.learn_ (eq. 2)", lr, (("pre_rates", pre_rates), ("post_rates", post_rates)))
            self._write(new)

    def _step(self, pre_rates: Tensor, post_rates: Tensor, lr: float, gathered: Tensor | None = None) -> Tensor | None:
        """:meth:`learn_`'s weights after the step ``(N, K)``, computed and not written (None: no cell)."""
        n = self._n
        if n == 0:
            check_number(lr, "lr", low=0.0)
            return None
        if gathered is None:
            lr = self.check_rows(pre_rates, post_rates, lr)
            pre = self._gather(pre_rates)  # (B, N, K)
        else:  # the rates were checked by the gather that made it
            lr = self._check_post(post_rates, pre_rates.shape[0], lr)
            pre = gathered
            if pre.shape != (pre_rates.shape[0], n, self.fan_in):
                raise ValueError(f"gathered must have shape ({pre_rates.shape[0]}, {n}, {self.fan_in}), got "
                                 f"{tuple(pre.shape)}")
        w = self.weight[:n]
        dw = _hebbian_update(w, pre, post_rates.to(w.dtype)).mul_(self.mask[:n])
        return torch.add(w, dw, alpha=lr / pre_rates.shape[0])

    def _write(self, new: Tensor) -> None:
        self.weight[: new.shape[0]].copy_(new)

    @torch.no_grad()
    def learn_sequence_(self, pre_rates: Tensor, post_rates: Tensor, lr: float, *, name: str = "pre_rates") -> None:
        """Eq. (2) for each row of ``(T, M)`` presynaptic and ``(T, N)`` postsynaptic rates in turn:
        what T calls of :meth:`learn_` with one row each do, bit for bit, with the rows checked
        once and the rates at the synapses gathered once for all of them. A sequence that would
        leave a non-finite weight is refused before any weight moves (``name`` names the
        presynaptic rates in the error)."""
        new = self._sequence(pre_rates, post_rates, lr, name)
        if new is not None:
            check_step_finite(new, "HebbianSynapses.learn_sequence_ (eq. 2)", lr,
                              ((name, pre_rates), ("post_rates", post_rates)))
            self._write(new)

    def _sequence(self, pre_rates: Tensor, post_rates: Tensor, lr: float, name: str) -> Tensor | None:
        n = self._n
        lr = self.check_rows(pre_rates, post_rates, lr, name)
        if n == 0:
            return None
        mask = self.mask[:n]
        pre, post = self._gather(pre_rates), post_rates.to(self.weight.dtype)
        new = self.weight[:n].clone()
        for t in range(pre.shape[0]):
            new.add_(_hebbian_update(new, pre[t:t + 1], post[t:t + 1]).mul_(mask), alpha=lr)
        return new

    def learn_rows_(self, pre_rates: Tensor, post_rates: Tensor, lr: float) -> None:
        """Deprecated alias of :meth:`learn_sequence_`."""
        _deprecated("HebbianSynapses.learn_rows_", "HebbianSynapses.learn_sequence_")
        self.learn_sequence_(pre_rates, post_rates, lr)

    def extra_repr(self) -> str:
        return f"fan_in={self.fan_in}, n_cells={self._n}, capacity={self.capacity}, min_rate={self.min_rate}"


class FusedWeightedMean:
    r"""Eq. (3) of several :class:`HebbianSynapses` banks in one gather.

    The banks read presynaptic populations that are concatenated, in the order given by
    ``sources`` (bank ``b`` reads population ``sources[b]``); one ``index_select`` over the
    concatenated rates and one weighted sum give every bank's rates. The combined index and
    weights are rebuilt whenever a bank's weights or a population's size change.

    Args:
        banks: the synapse banks.
        sources: for each bank, the index of the presynaptic population it reads.

    Shape:
        - ``__call__(pre_rates)``: a list of ``(B, M_p)`` rates, one per population -> a list of
          ``(B, N_b)`` rates, one per bank.
    """

    def __init__(self, banks: list[HebbianSynapses], sources: list[int]) -> None:
        if len(banks) != len(sources) or not banks:
            raise ValueError(f"need one source per bank, got {len(banks)} banks and {len(sources)} sources")
        self.banks = list(banks)
        self.sources = [int(s) for s in sources]
        self._key = None

    def _build(self, sizes: list[int]) -> None:
        offsets = [0]
        for m in sizes[:-1]:
            offsets.append(offsets[-1] + m)
        k = max(b.fan_in for b in self.banks)
        index, weight = [], []
        for bank, src in zip(self.banks, self.sources):
            n, pad = bank.n_cells, k - bank.fan_in
            idx = bank.pre_index[:n] + offsets[src]
            w = bank.weight[:n]
            if pad:
                idx = torch.nn.functional.pad(idx, (0, pad))
                w = torch.nn.functional.pad(w, (0, pad))
            index.append(idx)
            weight.append(w)
        self._index = torch.cat(index)
        self._weight = torch.cat(weight)
        self._rows = [b.n_cells for b in self.banks]

    def __call__(self, pre_rates: list[Tensor]) -> list[Tensor]:
        for bank, src in zip(self.banks, self.sources):
            bank.check_pre(pre_rates[src], f"pre_rates[{src}]")
        sizes = [p.shape[1] for p in pre_rates]
        key = (tuple(sizes), tuple((b.n_cells, b.weight.data_ptr(), b.weight._version) for b in self.banks))
        if key != self._key:
            self._build(sizes)
            self._key = key
        pre = torch.cat(pre_rates, dim=1) if len(pre_rates) > 1 else pre_rates[0]
        return list(weighted_mean_rate(pre, self._index, self._weight).split(self._rows, dim=1))
