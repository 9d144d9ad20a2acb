"""What both environments share: checking an action at the boundary, the seed of a rebuilt world,
the human-mode display window.

An action is checked where it enters (:func:`check_action`): its shape, its finiteness and its
range, with an error naming the argument, the expected and the actual value. These are numpy
checks on a handful of numbers (no device, no host synchronisation).
"""

from __future__ import annotations

import functools
import math
import os
import sys

import numpy as np
import torch

__all__ = ["check_action", "check_int_argument", "check_number_argument", "world_seed", "HumanWindow",
           "display_available", "render_modes_here", "one_torch_thread", "ClosesWorld", "MAX_RENDER_SIDE",
           "check_world_kwargs", "check_reset_options"]

#: The largest image side an environment renders, px: a 4096 x 4096 RGBA frame is 64 MB, and
#: PyBullet's TinyRenderer takes seconds for it (a side of 20 000 ran the machine out of memory).
MAX_RENDER_SIDE = 4096


def check_int_argument(value, name: str, *, low: int, high: int) -> int:
    """``value`` as an int in ``[low, high]``: a TypeError naming ``name`` for anything but an
    integer (None, a str, a float such as 2.5 or 2.0, complex, bool), a ValueError for one
    outside the range (the limit named)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an int in [{low}, {high}], got {type(value).__name__} {value!r}")
    if not low <= value <= high:
        raise ValueError(f"{name} must be an int in [{low}, {high}], got {value!r}")
    return int(value)


def check_number_argument(value, name: str, *, low: float, high: float, unit: str = "") -> float:
    """``value`` as a float in ``(low, high]``: a TypeError naming ``name`` for anything but a
    real number (None, a str, complex, bool), a ValueError for NaN, inf or one outside the range."""
    unit = f" {unit}" if unit else ""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a real number in ({low}, {high}]{unit}, got {type(value).__name__} {value!r}")
    if not (math.isfinite(value) and low < value <= high):
        raise ValueError(f"{name} must be a finite number in ({low}, {high}]{unit}, got {value!r}")
    return float(value)


def check_world_kwargs(world_kwargs, world: str) -> dict:
    """A copy of ``world_kwargs`` (a dict of ``world``'s settings, or None): refused when it is
    not a dict, or when it holds ``seed``, which an environment takes from ``reset(seed=...)``."""
    if world_kwargs is not None and not isinstance(world_kwargs, dict):
        raise TypeError(f"world_kwargs must be a dict of {world} settings or None, got "
                        f"{type(world_kwargs).__name__} {world_kwargs!r}")
    world_kwargs = dict(world_kwargs or {})
    if "seed" in world_kwargs:
        raise ValueError("world_kwargs must not hold 'seed': seed the environment with reset(seed=...)")
    return world_kwargs


def check_reset_options(options, known: set[str]) -> dict:
    """A copy of ``reset``'s ``options`` (a dict or None), refused when it names an option
    outside ``known``."""
    options = dict(options or {})
    unknown = set(options) - known
    if unknown:
        raise ValueError(f"unknown reset options {sorted(unknown)}; known: {sorted(known)}")
    return options


def one_torch_thread(method):
    """Run an environment's method with one torch thread, restoring the caller's count after.

    It touches torch's process-wide thread count (restored on the way out, so the caller sees no
    change) because the worlds' tensors are tiny (a few joints, 8 IR readings, a 64 x 48 frame),
    so a thread pool only adds waiting, and because a forked ``AsyncVectorEnv`` worker inherits
    its parent's OpenMP pool in a state where its first multi-threaded op never returns. The
    measurements behind both are on the benchmarks results page.
    """

    @functools.wraps(method)
    def wrapper(*args, **kwargs):
        threads = torch.get_num_threads()
        if threads == 1:
            return method(*args, **kwargs)
        torch.set_num_threads(1)
        try:
            return method(*args, **kwargs)
        finally:
            torch.set_num_threads(threads)

    return wrapper


def check_action(action, space) -> np.ndarray:
    """``action`` as a float64 array of ``space``'s shape, or a ValueError/TypeError naming what
    was expected (real numbers, the shape, finite values, ``[low, high]``) and what came.

    Args:
        action: array-like, ``space.shape``.
        space: a ``gymnasium.spaces.Box``.
    """
    try:
        a = np.asarray(action)
    except (TypeError, ValueError) as error:  # ragged nesting
        raise TypeError(f"action must be an array of {space.shape} real numbers, got {action!r}") from error
    if a.dtype.kind not in "iuf":  # complex (its imaginary part would be dropped), str, bool, object, None
        raise TypeError(f"action must be an array of {space.shape} real numbers (int or float), got dtype "
                        f"{a.dtype} ({action!r})")
    a = a.astype(np.float64)
    if a.shape != space.shape:
        raise ValueError(f"action must have shape {space.shape}, got shape {a.shape} ({action!r})")
    if not np.isfinite(a).all():
        raise ValueError(f"action must be finite, got {a.tolist()}")
    low, high = space.low.astype(np.float64), space.high.astype(np.float64)
    if (a < low).any() or (a > high).any():
        raise ValueError(f"action must lie in the action space [{low.tolist()}, {high.tolist()}], got {a.tolist()}")
    return a


def world_seed(np_random: np.random.Generator) -> int:
    """The seed of a world rebuilt at a seeded reset, drawn from the environment's generator, so
    that ``reset(seed=s)`` fixes every noise stream of the world (a 31-bit int: torch and numpy
    both take it)."""
    return int(np_random.integers(0, 2**31 - 1))


def display_available() -> bool:
    """Whether a window can be opened: on Linux and the BSDs an X or Wayland display must be
    named (``DISPLAY``/``WAYLAND_DISPLAY``); macOS and Windows always have one."""
    if sys.platform.startswith(("linux", "freebsd", "openbsd", "netbsd")):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def render_modes_here(modes: list[str]) -> list[str]:
    """``modes`` without ``"human"`` where no display exists: an instance's
    ``metadata["render_modes"]``, the modes that work on this machine (``gymnasium.make`` checks
    the class's list, so ``render_mode="human"`` still reaches the environment and is refused
    there with the reason)."""
    return [m for m in modes if m != "human" or display_available()]


def _interactive_backends() -> set[str]:
    try:  # matplotlib >= 3.9
        from matplotlib.backends import BackendFilter, backend_registry

        return {b.lower() for b in backend_registry.list_builtin(BackendFilter.INTERACTIVE)}
    except ImportError:  # pragma: no cover - older matplotlib
        from matplotlib import rcsetup

        return {b.lower() for b in rcsetup.interactive_bk}


class HumanWindow:
    """A matplotlib window that shows RGB frames (``render_mode="human"``).

    Built before the world, so that a machine without a display refuses at once (RuntimeError,
    no window system touched, nothing to hang on) instead of failing at the first frame.

    Args:
        title: the window's title.
        fps: frames per second to pace the display at (``metadata["render_fps"]``).
    """

    def __init__(self, title: str, fps: float) -> None:
        if not display_available():
            raise RuntimeError(
                "render_mode='human' needs a display, and none is set (DISPLAY and WAYLAND_DISPLAY are empty); "
                "use render_mode='rgb_array' and show the frames yourself"
            )
        import matplotlib.pyplot as plt

        backend = plt.get_backend().lower()
        if backend not in _interactive_backends():
            raise RuntimeError(
                f"render_mode='human' needs an interactive matplotlib backend, but the backend is {backend!r}; "
                "set MPLBACKEND (e.g. TkAgg or QtAgg) or use render_mode='rgb_array'"
            )
        self._plt = plt
        self.title = title
        self.pause_s = 1.0 / float(fps)
        self._figure = None
        self._image = None

    def show(self, frame: np.ndarray) -> None:
        """Show ``frame`` ``(H, W, 3)`` uint8 (or ``(H, W)`` grey)."""
        plt = self._plt
        if self._figure is None or not plt.fignum_exists(self._figure.number):
            self._figure = plt.figure(self.title)
            axes = self._figure.add_subplot(1, 1, 1)
            axes.set_axis_off()
            self._image = axes.imshow(frame, cmap="gray" if frame.ndim == 2 else None, vmin=0, vmax=255)
            plt.show(block=False)
        else:
            self._image.set_data(frame)
        plt.pause(self.pause_s)

    def close(self) -> None:
        if self._figure is not None:
            self._plt.close(self._figure)
            self._figure = None


class ClosesWorld:
    """The ``close()`` both environments share: release the world's PyBullet client and the
    human-mode window (idempotent), and the named refusals of a call after ``close()`` or a step
    before the first ``reset()`` (:meth:`_check_open`). Mixed in before ``gymnasium.Env``."""

    world = None
    _window = None
    _closed = False
    _was_reset = False

    def _check_open(self, method: str, *, needs_reset: bool = False) -> None:
        """Refuse ``method`` after ``close()`` (RuntimeError) and, with ``needs_reset``, before the
        first ``reset()``."""
        if self._closed:
            raise RuntimeError(f"{type(self).__name__}.{method}() after close(): the environment's PyBullet "
                               "client is released; build a new environment")
        if needs_reset and not self._was_reset:
            raise RuntimeError(f"{type(self).__name__}.{method}() before reset(): call reset() first")

    @one_torch_thread
    def close(self) -> None:
        """Release the PyBullet client and the window (idempotent)."""
        if self.world is not None:
            self.world.close()
            self.world = None
        if self._window is not None:
            self._window.close()
        self._closed = True
