"""The worlds' settings checked where they enter (numbers: :func:`torchgf._checks.check_number`),
and the named errors of a world used out of order."""

from __future__ import annotations

import numbers

__all__ = ["MAX_IMAGE_SIDE", "MAX_TAXELS", "ArgumentTypeError", "WorldStateError", "check_bool", "check_int", "check_pair"]


#: The largest image side (px) of a camera or world: PyBullet hands an image back as a sequence of 4
#: numbers per pixel (about 130 MB at 2048 x 2048), and the models' weights grow with the pixels.
MAX_IMAGE_SIDE = 2048
#: The most taxels on one sleeve: the skin's per-taxel tensors and the body schema's weights
#: (taxels x pixels) grow with them.
MAX_TAXELS = 65536


class ArgumentTypeError(TypeError, ValueError):
    """An argument of the wrong type (None, a string, a complex number, 2.5 for an integer): a
    ``TypeError``, and a ``ValueError`` for callers that catch a bad setting as one."""


class WorldStateError(RuntimeError):
    """A world used after :meth:`close` or before :meth:`reset`."""


def check_int(name: str, value, low: int, high: int | None = None, why: str = "") -> int:
    """``value`` as an int in ``[low, high]``; a non-integer is refused naming its type, a value
    past ``high`` naming the limit and ``why`` (its reason: what the limit keeps bounded)."""
    integral = isinstance(value, numbers.Integral) or (isinstance(value, float) and value.is_integer())
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not integral:
        kind = "" if isinstance(value, numbers.Real) and not isinstance(value, bool) else f" ({type(value).__name__})"
        raise ArgumentTypeError(f"{name} must be an integer >= {low}, got {value!r}{kind}")
    if value < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    if high is not None and value > high:
        raise ValueError(f"{name} must be an integer <= {high}{f' ({why})' if why else ''}, got {value!r}")
    return int(value)


def check_bool(name: str, value) -> bool:
    """``value`` if it is a bool (numpy's included), else refused naming its type."""
    if not isinstance(value, bool) and type(value).__name__ != "bool_":
        raise ArgumentTypeError(f"{name} must be True or False, got {value!r} ({type(value).__name__})")
    return bool(value)


def check_pair(name: str, value) -> tuple:
    """``value`` as a 2-tuple (a list, tuple or other sequence of two items), else refused by name."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or not hasattr(value, "__getitem__"):
        raise ArgumentTypeError(f"{name} must be a pair (x, y), got {value!r} ({type(value).__name__})")
    if len(value) != 2:
        raise ValueError(f"{name} must be a pair (x, y), got {len(value)} values: {value!r}")
    return (value[0], value[1])
