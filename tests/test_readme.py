"""The README is a front door: short, its two commands kept, and every Python example in it runs
against the real API (the body-schema example on a ``body_schema.pt`` written by a real run)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
import torch

README = Path(__file__).resolve().parents[1] / "README.md"
TEXT = README.read_text()
BLOCKS = re.findall(r"```python\n(.*?)```", TEXT, re.S)
PLACEHOLDER = '"outputs/2026-01-01/12-00-00/body_schema.pt"'


def block(needle: str) -> str:
    found = [b for b in BLOCKS if needle in b]
    assert len(found) == 1, f"expected one README example with {needle!r}, found {len(found)}"
    return found[0]


def run(code: str, name: str) -> dict:
    namespace: dict = {"__name__": f"readme_{name}"}
    exec(compile(code, f"README.md ({name})", "exec"), namespace)
    return namespace


def test_readme_is_a_front_door():
    assert len(TEXT.splitlines()) <= 200
    assert "make run" in TEXT and "make test" in TEXT  # .ci/run and the hooks grep for them
    assert not re.search(r"\bround \d|\bload (about )?\d|\bhost\b", TEXT, re.I)
    assert len(BLOCKS) == 3


def test_readme_gain_field_example_trains_a_network():
    torch.manual_seed(0)
    ns = run(block("GainField("), "gain_field")
    net = ns["net"]
    assert torch.isfinite(ns["loss"])
    # the loss reached the gain field: its weights got gradients
    assert all(p.grad is not None for p in net.bind.parameters())
    assert net(ns["angle"], ns["touch"]).shape == (32, 2)


@pytest.mark.slow
def test_readme_body_schema_example_loads_a_run(tmp_path):
    run_dir = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "torchgf.cli", "experiment=exp1_body_schema", "debug=exp1_body_schema",
                           "seed=0", "threads=1", f"hydra.run.dir={run_dir}"],
                          capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    code = block("body_schema.pt")
    assert PLACEHOLDER in code
    ns = run(code.replace(PLACEHOLDER, repr(str(run_dir / "body_schema.pt"))), "body_schema")
    assert ns["schema"].shape == (2, 120, 160)
    assert ns["schema"].sum() > 0  # the learned arm is somewhere in the view
    proximity = ns["reading"].proximity
    assert proximity.shape == (1,) and 0 <= float(proximity) <= 1


def test_readme_spatial_learning_example_decodes_its_own_places():
    ns = run(block("SpatialLearningModel("), "spatial_learning")
    assert ns["rates"].shape == (20, 20)  # one place cell per snapshot
    # each frame was a snapshot of its own place: the place code decodes to that place's odometry
    torch.testing.assert_close(ns["model"].decode(ns["rates"]), ns["positions"], atol=1e-4, rtol=0)
