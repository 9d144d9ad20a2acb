"""Gain-field layer benchmark: every torchgf mode against torch.nn.Bilinear and the dense GEMM.

For each case (in1 x in2 -> out) and batch B: the median milliseconds of a forward pass and of a
forward + backward pass (gradients of all parameters, set to None between iterations as in a
training loop), and the peak resident memory of the method (its parameters, inputs and the
pass itself, above the process's memory before they were made).

Inputs are what the paper feeds the layer: X a population code of in1 units (sigma = one unit
spacing) truncated at 3 sigma (7 non-zero units), Y a one-hot touch. The ``gemm`` row is a plain
``(B, in1*in2) @ (in1*in2, out)`` product with gradients for both operands through autograd.
``torchgf_diagonal`` needs in1 == in2: it multiplies two population codes of in1 units.

Two extra rows time the go-signal learning step (:class:`torchgf.nn.GoSignalSGD`, a forward pass
and the in-place delta-rule update, no autograd): ``torchgf_full_learn`` and
``torchgf_sparse_learn``; both their ``fwd_ms`` and ``fwd_bwd_ms`` time the whole step. The sparse autograd backward
has to return a dense ``(out, in1, in2)`` gradient (zero outside the touched slices), whose
allocation dominates it; the sparse learning step writes only the touched slices.

Two rows time the dense layer in a training loop that keeps its gradients
(``optimizer.zero_grad(set_to_none=False)``: the ``.grad`` tensors are zeroed, not freed):
``torchgf_full_kept_grad`` with the default layer (autograd returns a new weight gradient, which
is added into the kept one) and ``torchgf_full_in_place`` with ``accumulate_grad_in_place=True``
(the weight gradient's GEMM writes into the kept ``.grad``: no new 117 MiB tensor per step).
The other rows free the gradients between iterations (``set_to_none=True``, the default).
The fwd+bwd times of ``dense_floor``, ``torchgf_full``, ``torchgf_full_kept_grad`` and
``torchgf_full_in_place`` come from one interleaved run (one step of each in turn, medians per
method), so that a load that changes during the run weighs on their ratios alike.

``dense_floor`` is the least any dense method can do: the forward product and the weight
gradient's product, ``(B, in1*in2) @ (in1*in2, out)`` and ``(in1*in2, B) @ (B, out)``, written into
preallocated outputs without autograd (its ``fwd_bwd_ms`` times both products, ``fwd_ms`` the first).
The summary compares it with what 6x nn.Bilinear asks.

``peak_mb`` is the growth of the process's resident memory (VmHWM after, VmRSS before, the peak
reset in between): allocations served from memory the process already holds count as 0.
"""

from __future__ import annotations

import gc
import statistics
import time

import torch

from torchgf.nn import GainField, GoSignalSGD, PopulationCode

from ._timing import median_ms

columns = ["case", "batch", "method", "fwd_ms", "fwd_bwd_ms", "peak_mb", "weight_mb"]

CASES = [(100, 16, 19200), (100, 64, 4800)]
BATCHES = [1, 64, 512]
RANK = 64


def _rss_kb(field: str) -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    return 0


def _reset_peak() -> None:
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:  # pragma: no cover - not Linux
        pass


def _inputs(batch: int, in1: int, in2: int, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    code = PopulationCode(in1, low=0.0, high=1.0)
    x = code(torch.rand(batch, generator=generator))
    x = torch.where(x >= torch.exp(torch.tensor(-4.5)), x, torch.zeros_like(x))  # truncated at 3 sigma
    y = torch.zeros(batch, in2)
    y[torch.arange(batch), torch.randint(in2, (batch,), generator=generator)] = 1.0
    return x, y


def _step(fwd, params, *, learn: bool, keep_grad: bool):
    """One training-loop step of a method: zero or free the gradients, forward, backward."""
    def step():
        if learn:
            fwd()
            return
        for p in params:
            if keep_grad and p.grad is not None:
                p.grad.zero_()
            else:
                p.grad = None
        fwd().sum().backward()
    return step


def _measure(make, batch: int, repeats: int, learn: bool = False, keep_grad: bool = False) -> dict:
    """``make()`` -> (forward callable, parameters); times fwd and fwd+bwd, measures peak memory.
    ``keep_grad``: zero the gradients between iterations instead of freeing them."""
    gc.collect()
    base = _rss_kb("VmRSS")
    _reset_peak()
    fwd, params = make()

    def fwd_only():
        with torch.no_grad():
            fwd()

    fwd_bwd = _step(fwd, params, learn=learn, keep_grad=keep_grad)

    fwd_ms = median_ms(fwd_only, repeats=repeats)
    fwd_bwd_ms = median_ms(fwd_bwd, repeats=repeats)
    peak_mb = (_rss_kb("VmHWM") - base) / 1024
    weight_mb = sum(p.numel() * p.element_size() for p in params) / 2**20
    del fwd, params
    gc.collect()
    return {"fwd_ms": fwd_ms, "fwd_bwd_ms": fwd_bwd_ms, "peak_mb": max(peak_mb, 0.0), "weight_mb": weight_mb}


LOOP_METHODS = ("dense_floor", "torchgf_full", "torchgf_full_kept_grad", "torchgf_full_in_place")


def _interleaved_fwd_bwd_ms(makes: dict, repeats: int) -> dict[str, float]:
    """Median fwd+bwd ms of each method, timed one step of each in turn (after one warm-up each)."""
    steps = {}
    for name, make in makes.items():
        fwd, params = make()
        steps[name] = _step(fwd, params, learn=name == "dense_floor", keep_grad=name.endswith(("kept_grad", "in_place")))
        steps[name]()
    times: dict[str, list[float]] = {name: [] for name in steps}
    for _ in range(repeats):
        for name, step in steps.items():
            t0 = time.perf_counter()
            step()
            times[name].append((time.perf_counter() - t0) * 1e3)
    return {name: statistics.median(ts) for name, ts in times.items()}


def run(quick: bool = False) -> list[dict]:
    torch.manual_seed(0)
    generator = torch.Generator().manual_seed(0)
    records = []
    for in1, in2, out in CASES:
        case = f"{in1}x{in2}->{out}"
        for batch in BATCHES:
            repeats = 3 if quick else 10
            x, y = _inputs(batch, in1, in2, generator)
            x2, _ = _inputs(batch, in1, in1, generator)

            def make_mode(mode, a=x, b=y, n2=in2, in_place=False):
                layer = GainField(in1, n2, out, mode=mode, rank=RANK if mode == "factored" else None,
                                  accumulate_grad_in_place=in_place)
                return (lambda: layer(a, b)), list(layer.parameters())

            def make_learn(mode):
                layer = GainField(in1, in2, out, mode=mode)
                rule = GoSignalSGD(lr=0.01)
                target = torch.rand(batch, out, generator=generator)
                go = torch.ones(batch)
                return (lambda: rule.step(layer, x, y, target, go)), list(layer.parameters())

            def make_bilinear():
                ref = GainField(in1, in2, out)
                layer = torch.nn.Bilinear(in1, in2, out)
                with torch.no_grad():
                    layer.weight.copy_(ref.weight)
                    layer.bias.copy_(ref.bias)
                del ref
                return (lambda: layer(x, y)), list(layer.parameters())

            def make_gemm():
                a = torch.rand(batch, in1 * in2, requires_grad=True)
                w = torch.rand(in1 * in2, out, requires_grad=True)
                return (lambda: a @ w), [a, w]

            def make_floor():
                # the two products any dense fwd+bwd must compute (no input gradients), into
                # preallocated outputs: no autograd, no allocation, no bias, no outer product
                a = torch.rand(batch, in1 * in2)
                w = torch.rand(in1 * in2, out)
                g = torch.rand(batch, out)
                z, gw = torch.empty(batch, out), torch.empty(in1 * in2, out)

                def step():
                    torch.mm(a, w, out=z)
                    if torch.is_grad_enabled():
                        torch.mm(a.t(), g, out=gw)
                    return z
                return step, [a, w]

            methods = {
                "torchgf_full": lambda: make_mode("full"),
                "torchgf_full_kept_grad": lambda: make_mode("full"),
                "torchgf_full_in_place": lambda: make_mode("full", in_place=True),
                "torchgf_sparse": lambda: make_mode("sparse"),
                "torchgf_factored": lambda: make_mode("factored"),
                "torchgf_diagonal": lambda: make_mode("diagonal", x, x2, in1),
                "torchgf_full_learn": lambda: make_learn("full"),
                "torchgf_sparse_learn": lambda: make_learn("sparse"),
                "nn_bilinear": make_bilinear,
                "gemm": make_gemm,
                "dense_floor": make_floor,
            }
            for method, make in methods.items():
                if method == "nn_bilinear" and quick and batch > 64:
                    continue  # seconds per call; the full run measures it
                reps = max(1, repeats // 3) if method == "nn_bilinear" else repeats
                own_step = method.endswith("_learn") or method == "dense_floor"
                keep = method in ("torchgf_full_kept_grad", "torchgf_full_in_place")
                rec = {"case": case, "batch": batch, "method": method, **_measure(make, batch, reps, learn=own_step, keep_grad=keep)}
                records.append(rec)
                print(f"  {case:>14} B={batch:<4} {method:<17} fwd {rec['fwd_ms']:9.2f} ms  fwd+bwd {rec['fwd_bwd_ms']:9.2f} ms", flush=True)
            gc.collect()
            loop = _interleaved_fwd_bwd_ms({m: methods[m] for m in LOOP_METHODS}, repeats=2 * repeats)
            for rec in records:
                if (rec["case"], rec["batch"]) == (case, batch) and rec["method"] in loop:
                    rec["fwd_bwd_ms"] = loop[rec["method"]]
            print(f"  {case:>14} B={batch:<4} interleaved fwd+bwd: " + ", ".join(f"{m} {t:.1f} ms" for m, t in loop.items()), flush=True)
    return records


def summary(records: list[dict]) -> str:
    """The issue's targets, as ratios measured in this one process."""
    by = {(r["case"], r["batch"], r["method"]): r for r in records}
    lines = ["targets: full fwd+bwd >= 6x nn.Bilinear and <= 1.3x gemm (B=64, 512); in-place loop <= 1.3x the dense floor; "
             "sparse >= 5x gemm; factored weights >= 20x smaller"]
    for case in sorted({r["case"] for r in records}):
        for batch in sorted({r["batch"] for r in records}):
            full, gemm = by.get((case, batch, "torchgf_full")), by.get((case, batch, "gemm"))
            bil, sparse = by.get((case, batch, "nn_bilinear")), by.get((case, batch, "torchgf_sparse"))
            fac = by.get((case, batch, "torchgf_factored"))
            parts = [f"{case} B={batch}:"]
            floor = by.get((case, batch, "dense_floor"))
            if full and bil:
                parts.append(f"bilinear/full fwd+bwd {bil['fwd_bwd_ms'] / full['fwd_bwd_ms']:.1f}x")
            if floor and bil:
                parts.append(f"6x bilinear needs <= {bil['fwd_bwd_ms'] / 6:.0f} ms, the dense floor takes {floor['fwd_bwd_ms']:.0f} ms")
            if full and gemm:
                parts.append(f"full/gemm fwd+bwd {full['fwd_bwd_ms'] / gemm['fwd_bwd_ms']:.2f}")
            if floor:
                for name, label in (("torchgf_full", "full"), ("torchgf_full_kept_grad", "full kept grad"),
                                    ("torchgf_full_in_place", "full in place")):
                    rec = by.get((case, batch, name))
                    if rec:
                        parts.append(f"{label}/floor fwd+bwd {rec['fwd_bwd_ms'] / floor['fwd_bwd_ms']:.2f}")
            if sparse and gemm:
                parts.append(f"gemm/sparse fwd {gemm['fwd_ms'] / sparse['fwd_ms']:.1f}x fwd+bwd {gemm['fwd_bwd_ms'] / sparse['fwd_bwd_ms']:.1f}x")
            learn = by.get((case, batch, "torchgf_sparse_learn"))
            if learn and gemm:
                parts.append(f"gemm fwd+bwd / sparse learning step {gemm['fwd_bwd_ms'] / learn['fwd_bwd_ms']:.1f}x")
            if fac and full:
                parts.append(f"full/factored weights {full['weight_mb'] / fac['weight_mb']:.0f}x")
            lines.append("  " + ", ".join(parts))
    return "\n".join(lines)
