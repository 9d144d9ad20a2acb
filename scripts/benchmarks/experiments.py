"""Where an experiment's time goes: wall time, the share of each phase, and the sensor floor.

For Exp. 1 (``exp1_body_schema``), the multi-joint experiment (``multi_joint``) and
``gating_light_dark`` (their debug configs under ``--quick``, the default configs otherwise),
each run twice in a fresh process (``torchgf experiment=... seed=0 threads=1``): once plain, for
the wall time, and once under cProfile, for the shares. Measurement only: nothing is changed.

Phases, from the profile: each function's own time (cProfile's ``tottime``) goes to the phase
its file or name says; a function that says nothing (torch's and numpy's kernels, Python's
builtins, ``Module.__call__``) passes its time up to its callers, in the shares cProfile's
caller edges give:

- ``render``: PyBullet's ``getCameraImage``;
- ``imports``: module bodies (``<module>``) and importlib;
- ``plotting``: matplotlib, PIL and ``torchgf.plotting``;
- ``saving``: ``torch.save``/``torch.serialization``, zipfile, pickle, ``torchgf.atomic_files``;
- ``learning``: functions named ``learn*``, ``teaching*``, ``explore*``, ``create*`` and
  ``torchgf.nn``'s learning rules;
- ``readout``: functions named ``*readout*``, ``decode*``, ``*iou*``, ``body_schema``,
  ``denoise``, ``peripersonal*``, ``read_targets``, ``evaluate*``, ``localis*``;
- ``sensing``: the rest of ``torchgf.sim`` (skin, camera and sensor models, rays, physics),
  ``torchgf.vision`` and PyBullet's other calls;
- ``config``: Hydra and OmegaConf; ``other``: what is left.

The sensor floor is the frames the experiment rendered times a bare render's cost (the mean
``getCameraImage`` time in the profile: a C call, which cProfile does not slow; a call through a
``BulletClient`` is hidden from cProfile, and counts as its calling function's own time), plus
the skin's and the camera model's cost (``torchgf.sim``'s skin, camera, image-sensor and EIT modules).
cProfile slows Python code (about 1.3-2x here), so the shares are of the profiled run; the wall
time is the plain run's.

Records: ``{"experiment", "config", "wall_s", "profiled_s", "frames", "render_ms", "floor_s",
"wall_over_floor", "shares", "load_before", "load_after"}``.
"""

from __future__ import annotations

import functools
import inspect
import linecache
import os
import pstats
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from tokenize import TokenError

columns = ["experiment", "config", "wall_s", "profiled_s", "frames", "render_ms", "floor_s", "wall_over_floor",
           "load_before", "load_after"]

EXPERIMENTS = ("exp1_body_schema", "multi_joint", "gating_light_dark")
PHASES = ("render", "sensing", "learning", "readout", "plotting", "saving", "imports", "config", "other")
_LEARNING = ("learn", "teaching", "explore", "create")
_READOUT = ("readout", "decode", "iou", "body_schema", "denoise", "peripersonal", "read_targets", "evaluate", "localis")
_SENSOR_MODELS = ("torchgf/sim/jaco/skin", "torchgf/sim/camera", "torchgf/sim/image_sensor", "torchgf/sim/jaco/eit")


@functools.lru_cache(maxsize=None)
def _renders(func: tuple) -> bool:
    """Whether ``func`` is PyBullet's ``getCameraImage`` or a torchgf function that calls it
    (through a ``BulletClient``, whose ``functools.partial`` hides the C call from cProfile: its
    time is that function's own time)."""
    filename, line, name = func
    if name.endswith("getCameraImage>"):
        return True
    if "torchgf/" not in filename.replace("\\", "/") or line <= 0 or name.startswith("<"):
        return False
    try:
        block = inspect.getblock(linecache.getlines(filename)[line - 1:])
    except (IndexError, SyntaxError, inspect.EndOfBlock, TokenError):
        return False
    return any("getCameraImage(" in text for text in block)


def _own_phase(func: tuple) -> str | None:
    """The phase ``(file, line, name)`` says, or None where it says nothing."""
    filename, _, name = func
    path = filename.replace("\\", "/")
    if _renders(func):
        return "render"
    if name == "<module>" or "importlib" in path or path.startswith("<frozen"):
        return "imports"
    if "matplotlib" in path or "/PIL/" in path or "torchgf/plotting" in path:
        return "plotting"
    if "torch/serialization" in path or "zipfile" in path or "pickle" in name or "torchgf/atomic_files" in path:
        return "saving"
    if "hydra" in path or "omegaconf" in path:
        return "config"
    if "torchgf/" in path:
        lower = name.lower()
        if any(lower.startswith(k) or f"_{k}" in lower for k in _LEARNING):
            return "learning"
        if any(k in lower for k in _READOUT):
            return "readout"
        if "torchgf/sim/" in path or "torchgf/vision/" in path:
            return "sensing"
        if "torchgf/nn/hebbian" in path or "torchgf/nn/learning" in path:
            return "learning"
    if name.startswith("<built-in method pybullet."):
        return "sensing"
    return None


def _floor_phase(func: tuple) -> str | None:
    """``render``, ``sensor_model`` (the skin's and the camera's models) or None."""
    if _renders(func):
        return "render"
    if any(m in func[0].replace("\\", "/") for m in _SENSOR_MODELS):
        return "sensor_model"
    return None


def phase_seconds(stats: pstats.Stats, classify=None) -> dict[str, float]:
    """Seconds per phase: own time by ``classify`` (:func:`_own_phase`), the rest passed up the
    caller edges."""
    classify = classify or _own_phase
    table = stats.stats  # func -> (cc, nc, tt, ct, callers {caller: (cc, nc, tt, ct)})
    memo: dict[tuple, dict[str, float]] = {}

    def shares(func: tuple, depth: int = 0) -> dict[str, float]:
        if func in memo:
            return memo[func]
        phase = classify(func)
        if phase is not None or depth > 40 or func not in table:
            out = {phase or "other": 1.0}
        else:
            memo[func] = {"other": 1.0}  # a cycle reads as "other"
            callers = table[func][4]
            weights = {c: edge[3] for c, edge in callers.items() if edge[3] > 0}
            total = sum(weights.values())
            out = {}
            if total <= 0:
                out = {"other": 1.0}
            for caller, w in weights.items():
                for p, f in shares(caller, depth + 1).items():
                    out[p] = out.get(p, 0.0) + f * w / total
        memo[func] = out
        return out

    seconds: dict[str, float] = dict.fromkeys(PHASES, 0.0) if classify is _own_phase else {}
    for func, (_, _, tottime, _, _) in table.items():
        for p, f in shares(func).items():
            seconds[p] = seconds.get(p, 0.0) + tottime * f
    return seconds


def _frames(stats: pstats.Stats) -> tuple[int, float]:
    """The frames rendered and the seconds they took: calls of ``getCameraImage`` seen by the
    profiler plus calls of the torchgf functions that render through a hidden call."""
    frames, seconds = 0, 0.0
    for func, (_, ncalls, tottime, _, callers) in stats.stats.items():
        if not _renders(func):
            continue
        seconds += tottime
        if func[2].endswith("getCameraImage>"):  # calls from a rendering torchgf function are counted there
            frames += sum(edge[1] for caller, edge in callers.items() if not _renders(caller))
        else:
            frames += ncalls
    return frames, seconds


def _run(experiment: str, debug: bool, out: Path, profile: Path | None) -> float:
    cli = [sys.executable] + (["-m", "cProfile", "-o", str(profile)] if profile else []) + ["-m", "torchgf.cli"]
    args = [f"experiment={experiment}", "seed=0", "threads=1", f"hydra.run.dir={out}"]
    if debug:
        args.insert(1, f"debug={experiment}")
    if experiment in ("exp1_body_schema",):
        args.append(f"experiment.cache_dir={out.parent / 'cache'}")
    start = time.perf_counter()
    proc = subprocess.run(cli + args, capture_output=True, text=True, cwd=out.parent)
    if proc.returncode != 0:
        raise RuntimeError(f"{experiment}: the run failed: {proc.stderr[-2000:]}")
    return time.perf_counter() - start


def run(quick: bool = False) -> list[dict]:
    records = []
    with tempfile.TemporaryDirectory(prefix="torchgf-bench-experiments-") as tmp:
        tmp = Path(tmp)
        for experiment in EXPERIMENTS:
            load_before = os.getloadavg()[0]
            wall = _run(experiment, quick, tmp / f"{experiment}-plain", None)
            profile = tmp / f"{experiment}.prof"
            profiled = _run(experiment, quick, tmp / f"{experiment}-profiled", profile)
            stats = pstats.Stats(str(profile))
            seconds = phase_seconds(stats)
            total = sum(seconds.values())
            frames, render_s = _frames(stats)
            floor = render_s + phase_seconds(stats, _floor_phase).get("sensor_model", 0.0)
            records.append({"experiment": experiment, "config": "debug" if quick else "default", "wall_s": wall,
                            "profiled_s": profiled, "frames": frames,
                            "render_ms": 1e3 * render_s / frames if frames else None, "floor_s": floor,
                            "wall_over_floor": wall / floor if floor > 0 else None,
                            "shares": {p: s / total for p, s in seconds.items()},
                            "load_before": load_before, "load_after": os.getloadavg()[0]})
            print(f"  {experiment}: {wall:.1f} s", flush=True)
    return records


def summary(records: list[dict]) -> str:
    lines = [f"cores: {os.cpu_count()}; shares of the profiled run's time"]
    for r in records:
        shares = ", ".join(f"{p} {r['shares'][p]:.0%}" for p in PHASES if r["shares"].get(p, 0) >= 0.005)
        floor = f"{r['wall_over_floor']:.1f}x its sensor floor ({r['floor_s']:.1f} s: {r['frames']} frames at " \
                f"{r['render_ms']:.2f} ms + the skin and camera models)" if r["frames"] else \
            f"no frame seen rendered; sensor models {r['floor_s']:.1f} s"
        lines.append(f"{r['experiment']} ({r['config']}): {r['wall_s']:.1f} s wall at load {r['load_before']:.1f}, "
                     f"{floor}; {shares}")
    return "\n".join(lines)
