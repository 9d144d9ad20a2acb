"""Every experiment's debug run gives the same ``metrics.json`` bytes as the stored reference.

The reference hashes (``tests/golden/metrics_sha256.json``) were recorded from the debug configs at
seed 0 with one thread, before the package was re-laid out by idea: a move, a rename or a new check
that changes what a good run computes shows here as a changed hash. Float results are exact only on
the same kernels, so the hashes are stored per platform: the torch version, its CPU capability, the
machine, and the CPU's AVX-512 / AMX / VNNI extensions, on which MKL picks its kernels (two
AVX-512 Xeons with different extensions were seen to give different bytes from the same code, and
``MKL_CBWR`` alone changes them); on a platform with no stored entry the test is skipped and says
how to record one.
"""

from __future__ import annotations

import hashlib
import json
import platform
import subprocess
import sys
from pathlib import Path

import pytest
import torch

GOLDEN = Path(__file__).parent / "golden" / "metrics_sha256.json"
CLI = [sys.executable, "-m", "torchgf.cli"]


def _cpu_extensions() -> str:
    """The CPU's vector extensions MKL dispatches on, from ``/proc/cpuinfo`` ("" where there is none)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return ""
    flags = next((line.split(":", 1)[1].split() for line in text.splitlines() if line.startswith("flags")), [])
    return ",".join(sorted(f for f in set(flags) if f.startswith(("avx512", "amx")) or f in ("avx_vnni",)))


def platform_key() -> str:
    return f"torch-{torch.__version__}/{torch.backends.cpu.get_cpu_capability()}/{platform.machine()}/{_cpu_extensions()}"


def _stored() -> dict[str, str]:
    table = json.loads(GOLDEN.read_text())
    entry = table.get(platform_key())
    if entry is None:
        pytest.skip(f"no reference hashes for platform {platform_key()} (have: {sorted(table)}); record them "
                    "with `python tests/test_metrics_golden.py` on a commit whose metrics are trusted")
    return entry


def run_debug(name: str, run_dir: Path) -> bytes:
    proc = subprocess.run(CLI + [f"experiment={name}", f"debug={name}", "seed=0", "threads=1", f"hydra.run.dir={run_dir}"],
                          capture_output=True, text=True, timeout=600, cwd=run_dir.parent)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return (run_dir / "metrics.json").read_bytes()


EXPERIMENTS = json.loads(GOLDEN.read_text())["experiments"] if GOLDEN.is_file() else []


@pytest.mark.slow
@pytest.mark.parametrize("name", EXPERIMENTS)
def test_debug_metrics_match_the_stored_bytes(name, tmp_path):
    expected = _stored()[name]
    got = hashlib.sha256(run_debug(name, tmp_path / name)).hexdigest()
    assert got == expected, f"{name}: debug metrics.json changed (sha256 {got}, stored {expected})"


if __name__ == "__main__":  # record this platform's hashes from the current code
    import tempfile

    table = json.loads(GOLDEN.read_text())
    with tempfile.TemporaryDirectory() as tmp:
        table[platform_key()] = {name: hashlib.sha256(run_debug(name, Path(tmp) / name)).hexdigest()
                                 for name in table["experiments"]}
    GOLDEN.write_text(json.dumps(table, indent=1, sort_keys=True) + "\n")
    print(f"recorded {platform_key()}")
