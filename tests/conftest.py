"""Shared fixtures: the devices and dtypes every module test runs on, and one tolerance table.

As in kornia's test suite, a test that takes ``device`` runs once per device this machine has:
the CPU always, CUDA and MPS where they exist. The accelerator cases are therefore the same tests
with another device, not a separate harness. ``pytest --device cpu`` (or ``cuda``, ``mps``, ``all``)
narrows or widens the set; the default is every device found here.

``tolerance(dtype)`` gives the ``rtol``/``atol`` pair used to compare two computations of the same
value in that dtype (a module against its functional form, a fast path against a reference).
"""

from __future__ import annotations

import os

from pathlib import Path

import pytest
import torch
from hypothesis import settings

# Under CI (CI=true) the property tests draw the same examples every run, so that a landing does
# not depend on the draw; elsewhere they draw afresh (`--hypothesis-seed=N` replays a draw).
settings.register_profile("ci", derandomize=True)
if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
    settings.load_profile("ci")

# rtol, atol for comparing two implementations of the same value in a dtype. float32 sums of a
# few thousand terms differ by a few ulps times sqrt(n); 1e-5 covers the layers' sizes in tests.
TOLERANCES: dict[torch.dtype, dict[str, float]] = {
    torch.float16: {"rtol": 1e-2, "atol": 1e-2},
    torch.bfloat16: {"rtol": 2e-2, "atol": 2e-2},
    torch.float32: {"rtol": 1e-5, "atol": 1e-5},
    torch.float64: {"rtol": 1e-10, "atol": 1e-10},
}


def tolerance(dtype: torch.dtype) -> dict[str, float]:
    """``rtol``/``atol`` for ``torch.testing.assert_close`` in ``dtype``."""
    return TOLERANCES[dtype]


def available_devices() -> list[str]:
    devices = ["cpu"]
    if torch.cuda.is_available():
        devices.append("cuda")
    if getattr(torch.backends, "mps", None) is not None and torch.backends.mps.is_available():
        devices.append("mps")
    return devices


def pytest_addoption(parser):
    parser.addoption("--device", default="found",
                     help="devices for the `device` fixture: cpu, cuda, mps, all, or found (every device here)")
    parser.addoption("--dtype", default="float32,float64",
                     help="comma-separated dtypes for the `dtype` fixture")


def _parametrized_directly(metafunc, name: str) -> bool:
    return any(name in (m.args[0] if isinstance(m.args[0], (list, tuple)) else [a.strip() for a in m.args[0].split(",")])
               for m in metafunc.definition.iter_markers("parametrize"))


def pytest_generate_tests(metafunc):
    if "device" in metafunc.fixturenames and not _parametrized_directly(metafunc, "device"):
        choice = metafunc.config.getoption("--device")
        found = available_devices()
        if choice == "found":
            devices = found
        elif choice == "all":
            devices = ["cpu", "cuda", "mps"]
        else:
            devices = [d.strip() for d in choice.split(",")]
        params = [pytest.param(d, marks=pytest.mark.skipif(d not in found, reason=f"no {d} device here")) for d in devices]
        metafunc.parametrize("device_name", params)
    if "dtype" in metafunc.fixturenames and not _parametrized_directly(metafunc, "dtype"):
        names = [d.strip() for d in metafunc.config.getoption("--dtype").split(",")]
        metafunc.parametrize("dtype_name", names)


@pytest.fixture
def device(device_name) -> torch.device:
    return torch.device(device_name)


@pytest.fixture
def dtype(dtype_name) -> torch.dtype:
    dtype = getattr(torch, dtype_name, None)
    if not isinstance(dtype, torch.dtype):
        raise pytest.UsageError(f"--dtype: {dtype_name!r} is not a torch dtype")
    return dtype


SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


@pytest.fixture(scope="module")
def scripts_on_path():
    """``scripts/`` on ``sys.path`` for a test module that imports a script's helpers (skipped
    where scripts/ is not shipped, as with an installed wheel)."""
    if not SCRIPTS.is_dir():
        pytest.skip("scripts/ is not shipped with an installed wheel")
    with pytest.MonkeyPatch.context() as mp:
        mp.syspath_prepend(str(SCRIPTS))
        yield SCRIPTS
