"""The checks torchgf makes where an argument enters: one clear error naming the argument, the
expected and the actual value.

Every function takes the value first and its name second, ``check_x(value, name, ...)``, as
``check_tensor(x, "x")`` reads. Two kinds:

- **structure** (cheap, no host sync; what a building block checks at its public entry):
  :func:`check_tensor`, :func:`check_floating`, :func:`check_same_device`;
- **values** (where data enters: constructors, sensors, the worlds, the models' sense/step/sequence
  entry points, learning rules that write stored weights): :func:`check_number`, :func:`check_int`,
  :func:`check_bool`, :func:`check_pair`, :func:`check_finite` and :func:`check_stream` (these read
  tensors on the host).

Imports only torch.
"""

from __future__ import annotations

import math
import numbers

import torch
from torch import Tensor

__all__ = ["MAX_CAMERA_SIDE", "MAX_CAPACITY", "MAX_CODE_UNITS", "MAX_FAN_IN", "MAX_FEATURES", "MAX_GAIN_FIELD_WEIGHTS",
           "MAX_IMAGE_SIDE", "MAX_TAXELS", "ArgumentTypeError", "WorldStateError", "check_bool", "check_finite",
           "check_floating", "check_int", "check_number", "check_pair", "check_same_device", "check_size",
           "check_step_finite", "check_stream", "check_tensor"]


class ArgumentTypeError(TypeError, ValueError):
    """An argument of the wrong type (None, a str, a complex, a bool or 2.5 where a number or an int
    belongs). A ``TypeError``, and a ``ValueError`` too: what these checks raised for every bad
    number before, so that code catching that keeps working."""


def check_number(value: object, name: str, *, low: float | None = None, high: float | None = None,
                 low_open: bool = False, high_open: bool = False) -> float:
    """``value`` as a float: a real number (not a bool), finite, in ``[low, high]`` (open ends with
    ``low_open``/``high_open``).

    Raises :class:`ArgumentTypeError` for a value that is not a real number (None, a str, a complex, a bool) and
    ``ValueError`` for a non-finite or out-of-range one, each naming ``name``, the expected and the
    actual value. (``not lr > 0`` alone lets inf through; NaN fails every comparison, so it is
    named here.)
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ArgumentTypeError(f"{name} must be a finite number, got {value!r} (a {type(value).__name__}, "
                                "not a real int or float)")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if (low is not None and (value < low or (low_open and value == low))) or \
            (high is not None and (value > high or (high_open and value == high))):
        lo = "-inf" if low is None else f"{low:g}"
        hi = "inf" if high is None else f"{high:g}"
        interval = f"{'(' if low_open or low is None else '['}{lo}, {hi}{')' if high_open or high is None else ']'}"
        raise ValueError(f"{name} must lie in {interval}, got {value!r}")
    return float(value)


def check_int(value: object, name: str, *, low: int | None = None, high: int | None = None, why: str = "") -> int:
    """``value`` as an int: an integer (a Python or NumPy int, not a bool and not a float such as
    2.5 or 3.0) in ``[low, high]``.

    :class:`ArgumentTypeError` for a value that is not an integer, ``ValueError`` for one out of range, each
    naming ``name``, the range and the value; ``why`` (e.g. ``"(memory)"``) follows the range in
    the message, the reason for a bound.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ArgumentTypeError(f"{name} must be an int, got {value!r} (a {type(value).__name__})")
    value = int(value)
    if (low is not None and value < low) or (high is not None and value > high):
        if high is None:
            expected = f">= {low}"
        elif low is None:
            expected = f"<= {high}"
        else:
            expected = f"in [{low}, {high}]"
        raise ValueError(f"{name} must be an int {expected}{' ' + why if why else ''}, got {value}")
    return value


def check_tensor(x: object, name: str, *, ndim: int | tuple[int, ...] | None = None, last: int | None = None,
                 dims: str = "") -> None:
    """``x`` is a tensor with ``ndim`` dimensions (one of them, for a tuple) and last size ``last``;
    ``dims`` names the expected shape in the message (``"(B, N)"``)."""
    if not isinstance(x, Tensor):
        raise TypeError(f"{name} must be a torch.Tensor, got {type(x).__name__}")
    if ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else ndim
        if x.ndim not in allowed:
            raise ValueError(f"{name} must have shape {dims or f'{ndim} dims'}, got shape {tuple(x.shape)}")
    if last is not None and x.shape[-1] != last:
        raise ValueError(f"{name} must have shape {dims or f'(..., {last})'}, got shape {tuple(x.shape)}")


def check_floating(x: Tensor, name: str) -> None:
    """``x`` has a floating-point dtype."""
    if not x.is_floating_point():
        raise TypeError(f"{name} must be a floating-point tensor, got dtype {x.dtype}")


def check_same_device(a: Tensor, name_a: str, b: Tensor, name_b: str) -> None:
    """``a`` and ``b`` are on one device."""
    if a.device != b.device:
        raise ValueError(f"{name_a} is on {a.device} but {name_b} is on {b.device}; move them to one device")


def _all_finite(x: Tensor) -> bool:
    """Whether every entry of ``x`` is finite (one host sync): a real floating tensor's are where
    its minimum and maximum are (``torch.aminmax`` propagates NaN), read in one pass with no
    temporary; ``torch.isfinite(x).all()``, two passes through a bool tensor, is many times slower
    on CPU (docs/results/benchmarks.md). Other tensors go through ``isfinite``."""
    if not x.is_floating_point() or x.numel() == 0:
        return bool(torch.isfinite(x).all())
    low, high = torch.aminmax(x)
    return bool(torch.isfinite(low) & torch.isfinite(high))


def check_finite(x: Tensor, name: str) -> None:
    """``ValueError`` if ``x`` holds NaN or inf (a host sync; skipped while tracing for torch.compile)."""
    if torch.compiler.is_compiling() or not x.is_floating_point() or x.device.type == "meta":
        return  # traced, integral, or data-less (meta) tensors hold no NaN to look for
    if not _all_finite(x):
        n_nan = int(torch.isnan(x).sum())
        n_inf = int(torch.isinf(x).sum())
        raise ValueError(f"{name} holds non-finite values ({n_nan} NaN, {n_inf} inf) of {x.numel()}")


def check_stream(**named: tuple[Tensor | None, tuple[int, ...]]) -> None:
    """A stream entering a sequence method, checked once: each ``name=(tensor, shape)`` must be a
    tensor of exactly ``shape`` (``-1`` matches any size), then hold finite values; ``None``
    tensors are skipped. All shapes are checked before any value (a host sync each)."""
    for name, (x, shape) in named.items():
        if x is None:
            continue
        check_tensor(x, name, ndim=len(shape), dims=str(shape).replace("-1", "T"))
        if any(want not in (-1, got) for want, got in zip(shape, x.shape)):
            raise ValueError(f"{name} must have shape {str(shape).replace('-1', 'T')}, got shape {tuple(x.shape)}")
    for name, (x, _) in named.items():
        if x is not None:
            check_finite(x, name)


def check_step_finite(new_weight: Tensor, rule: str, lr: float, inputs: tuple = ()) -> None:
    """The weights a learning step is about to write, refused before any weight moves if one is
    not finite (one host sync).

    The inputs named in ``inputs`` (``(name, tensor)`` pairs; ``None`` skipped) are looked at only
    on that failure, so that the error names a non-finite input (``ValueError``) before it blames
    the step; otherwise a ``FloatingPointError`` names the ``rule`` and its learning rate ``lr``.
    """
    if torch.compiler.is_compiling() or new_weight.device.type == "meta" or _all_finite(new_weight):
        return
    for name, t in inputs:
        if isinstance(t, Tensor):
            check_finite(t, name)
    bad = int((~torch.isfinite(new_weight)).sum())
    raise FloatingPointError(f"{rule}: the step at lr={lr:g} would leave {bad} of {new_weight.numel()} weights "
                             f"non-finite; it was refused: no weight was changed (lower lr, or scale the inputs down)")


# -- upper limits on sizes, each with the memory it bounds ------------------------------------------
#: The longest side of an image or a field (px): a 4096 x 4096 float32 field is 64 MiB per sample
#: (a body schema's gain field has one output per pixel); 20000 x 20000 ran out of memory.
MAX_IMAGE_SIDE = 4096
#: The most units of a population code: ``encode`` writes ``B x N`` floats (a batch of 1024
#: values at 65536 units is 256 MiB in float32).
MAX_CODE_UNITS = 65536
#: The most cells a growing population preallocates (``capacity``): its synapse buffers are
#: ``capacity x fan_in`` x 13 bytes (262144 x 256 is 872 MiB).
MAX_CAPACITY = 262144
#: The most synapses one cell has (``fan_in``): its read-out gathers ``B x N x fan_in`` rates.
MAX_FAN_IN = 256
#: The most inputs a sensory cell stores (``n_inputs``): its buffer is ``capacity x n_inputs``.
MAX_FEATURES = 1 << 20
#: The most weights a dense gain-field layer holds (``in1 x in2 x out``): 2**30 float32 are 4 GiB.
MAX_GAIN_FIELD_WEIGHTS = 1 << 30


def check_size(value: object, name: str, high: int, *, low: int = 1, unit: str = "") -> int:
    """:func:`check_int` for a size with an upper limit that keeps memory bounded: the message
    names the limit and why (``unit``, e.g. ``"px"``)."""
    return check_int(value, name, low=low, high=high, why=f"({unit + ', ' if unit else ''}the limit keeps memory bounded)")


#: The largest image side (px) a simulated camera renders: PyBullet hands an image back as a
#: sequence of 4 numbers per pixel (about 130 MB at 2048 x 2048), and the models' weights grow
#: with the pixels.
MAX_CAMERA_SIDE = 2048
#: The most taxels on one sleeve: the skin's per-taxel tensors and the body schema's weights
#: (taxels x pixels) grow with them.
MAX_TAXELS = 65536


class WorldStateError(RuntimeError):
    """A world used after its ``close()`` or before its ``reset()``."""


def check_bool(value: object, name: str) -> bool:
    """``value`` if it is a bool (numpy's included), else :class:`ArgumentTypeError` naming its type."""
    if not isinstance(value, bool) and type(value).__name__ != "bool_":
        raise ArgumentTypeError(f"{name} must be True or False, got {value!r} (a {type(value).__name__})")
    return bool(value)


def check_pair(value: object, name: str) -> tuple:
    """``value`` as a 2-tuple (a list, tuple or other sequence of two items), else refused by name."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or not hasattr(value, "__getitem__"):
        raise ArgumentTypeError(f"{name} must be a pair (x, y), got {value!r} (a {type(value).__name__})")
    if len(value) != 2:
        raise ValueError(f"{name} must be a pair (x, y), got {len(value)} values: {value!r}")
    return (value[0], value[1])
