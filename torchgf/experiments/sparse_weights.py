"""A learned weight tensor stored as what was learned: the entries above a stated fraction of its
largest magnitude, as flat indices and values (pure encode/decode functions, no I/O).

The body schema's HE is a 19 200 x 100 x 96 float32 tensor (737 MB) of which 77.6 % is exactly
zero and 96.8 % below 1e-6 of the maximum: most pixels and taxels never learn. The format:

``{"format": FORMAT, "shape": [d0, ...], "order": [p0, ...], "dtype": "float32", "threshold": t,
"scale": s, "index": (K,) int32 (int64 past 2**31 - 1 entries), "value": (K,) dtype}``

- ``scale`` is ``max |w|``, ``threshold`` the fraction of it below which an entry is dropped:
  an entry is kept where ``|w| > threshold * scale`` (``threshold = 0``: every non-zero entry,
  lossless but for the sign of zeros);
- ``order`` is the permutation of the dimensions that lays the tensor out as it lies in memory
  (``w.permute(order)`` is contiguous), and ``index`` counts entries in that layout (sorted,
  ascending), so decoding gives a tensor with the original strides (the body schema's weight is
  stored pixel-fastest, see :class:`torchgf.nn.GainField`), and encoding reads memory in order.

:func:`encode_state_dict` encodes the large floating tensors of a state_dict (nested dicts
included) and keeps the rest; :func:`decode_state_dict` gives back a dense state_dict that
``load_state_dict`` takes. Both files load with ``torch.load(..., weights_only=True)``.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

__all__ = ["FORMAT", "RELATIVE_THRESHOLD", "MIN_NUMEL", "encode_tensor", "decode_tensor", "is_encoded",
           "encode_state_dict", "decode_state_dict"]

FORMAT = "torchgf-thresholded-sparse/1"
#: The default fraction of the largest magnitude below which an entry is not stored (see
#: :func:`torchgf.experiments.body_schema_store.save_body_schema` for how it was chosen).
RELATIVE_THRESHOLD = 1e-6
#: Tensors with fewer entries are stored dense (a bias, the motor centres: nothing to gain).
MIN_NUMEL = 1 << 16
_DTYPES = {"float16": torch.float16, "bfloat16": torch.bfloat16, "float32": torch.float32, "float64": torch.float64}
_KEYS = {"format", "shape", "order", "dtype", "threshold", "scale", "index", "value"}


def _memory_order(t: Tensor) -> list[int]:
    """The permutation that makes ``t.permute(order)`` contiguous (the identity if none does)."""
    order = sorted(range(t.dim()), key=lambda d: (-t.stride(d), d))
    return order if t.permute(order).is_contiguous() else list(range(t.dim()))


def encode_tensor(t: Tensor, threshold: float = RELATIVE_THRESHOLD) -> dict:
    """``t`` (a floating tensor, finite) as the record of the module's format: its entries with
    ``|w| > threshold * max |w|``."""
    if not isinstance(t, Tensor) or not t.is_floating_point():
        raise TypeError(f"t must be a floating-point tensor, got {type(t).__name__} "
                        f"{getattr(t, 'dtype', '')}")
    if isinstance(threshold, bool) or not isinstance(threshold, (int, float)) or not 0.0 <= threshold < 1.0:
        raise ValueError(f"threshold must be a fraction in [0, 1) of the largest magnitude, got {threshold!r}")
    t = t.detach()
    order = _memory_order(t)
    flat = t.permute(order).contiguous().view(-1)  # a view when t is laid out as order says
    # max |w| from the extremes, and |w| > cut as two comparisons: no |w| tensor of t's size
    low, high = (float(v) for v in torch.aminmax(flat)) if flat.numel() else (0.0, 0.0)
    if not (math.isfinite(low) and math.isfinite(high)):  # aminmax propagates NaN
        raise ValueError("t holds a non-finite entry: a learned weight must be finite to be stored")
    scale = max(abs(low), abs(high))
    cut = threshold * scale
    keep = (flat > cut) | (flat < -cut) if threshold > 0 else flat != 0
    index = keep.nonzero().view(-1)
    index_dtype = torch.int32 if flat.numel() <= torch.iinfo(torch.int32).max else torch.int64
    dtype = str(t.dtype).removeprefix("torch.")
    return {"format": FORMAT, "shape": list(t.shape), "order": order, "dtype": dtype, "threshold": float(threshold),
            "scale": scale, "index": index.to(index_dtype).cpu(), "value": flat[index].cpu()}


def is_encoded(obj) -> bool:
    """Whether ``obj`` is a record of this module's format."""
    return isinstance(obj, dict) and obj.get("format") == FORMAT


def decode_tensor(record: dict, device: torch.device | str | None = None) -> Tensor:
    """The dense tensor of ``record`` (dropped entries 0), with the strides it was encoded with;
    a record that is not of this format, or inconsistent, is refused (ValueError)."""
    if not is_encoded(record) or set(record) != _KEYS:
        raise ValueError(f"not a {FORMAT} record (keys {sorted(record) if isinstance(record, dict) else type(record)})")
    shape, order, dtype = record["shape"], record["order"], _DTYPES.get(record["dtype"])
    index, value = record["index"], record["value"]
    if dtype is None:
        raise ValueError(f"{FORMAT}: dtype must be one of {sorted(_DTYPES)}, got {record['dtype']!r}")
    if not (isinstance(shape, list) and all(isinstance(d, int) and d >= 0 for d in shape)
            and sorted(order) == list(range(len(shape)))):
        raise ValueError(f"{FORMAT}: shape {shape!r} and order {order!r} must be sizes and a permutation of their dims")
    numel = math.prod(shape)
    if not (isinstance(index, Tensor) and isinstance(value, Tensor) and index.dim() == 1 and value.shape == index.shape
            and index.dtype in (torch.int32, torch.int64) and value.dtype == dtype):
        raise ValueError(f"{FORMAT}: index and value must be 1-D tensors of one length, int32/int64 and {dtype}")
    if index.numel() and (int(index[0]) < 0 or int(index[-1]) >= numel or not bool((index[1:] > index[:-1]).all())):
        raise ValueError(f"{FORMAT}: the indices must be ascending and within [0, {numel})")
    if not bool(torch.isfinite(value).all()):
        raise ValueError(f"{FORMAT}: a stored value is not finite")
    permuted = [shape[d] for d in order]
    flat = torch.zeros(numel, dtype=dtype, device=device)
    flat[index.to(device=flat.device, dtype=torch.int64)] = value.to(flat.device)
    inverse = sorted(range(len(order)), key=order.__getitem__)
    return flat.view(permuted).permute(inverse)


def encode_state_dict(state: dict, threshold: float = RELATIVE_THRESHOLD, min_numel: int = MIN_NUMEL) -> dict:
    """``state`` with every floating tensor of at least ``min_numel`` entries encoded (nested
    dicts, such as a module's ``_extra_state``, walked; everything else kept as it is)."""
    out = {}
    for key, value in state.items():
        if isinstance(value, dict):
            out[key] = encode_state_dict(value, threshold, min_numel)
        elif isinstance(value, Tensor) and value.is_floating_point() and value.numel() >= min_numel:
            out[key] = encode_tensor(value, threshold)
        else:
            out[key] = value
    return out


def decode_state_dict(state: dict, device: torch.device | str | None = None) -> dict:
    """The dense state_dict of an :func:`encode_state_dict` (a dense one passes unchanged)."""
    out = {}
    for key, value in state.items():
        if is_encoded(value):
            out[key] = decode_tensor(value, device)
        elif isinstance(value, dict):
            out[key] = decode_state_dict(value, device)
        else:
            out[key] = value
    return out
