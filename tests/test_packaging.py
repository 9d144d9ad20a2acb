"""The built wheel ships configs/ and urdf/ as package data, and its ``torchgf`` command works
from another directory in a fresh virtual environment (outside this source tree)."""

import json
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("dist")
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(ROOT)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    (path,) = out.glob("torchgf-*.whl")
    return path


def test_wheel_ships_configs_and_urdfs(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    assert "torchgf/configs/config.yaml" in names
    assert "torchgf/configs/experiment/frame_transform.yaml" in names
    assert "torchgf/configs/hydra/launcher/slurm.yaml" in names
    repo_urdfs = sorted(p.name for p in (ROOT / "urdf").glob("*.urdf"))
    assert repo_urdfs and all(f"torchgf/urdf/{n}" in names for n in repo_urdfs)
    assert not any(n.startswith(("tests/", "outputs/", "torchgf/outputs")) for n in names)


def test_installed_wheel_runs_from_another_directory(wheel, tmp_path):
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=False)
    py = env_dir / "bin" / "python"
    purelib = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             capture_output=True, text=True, check=True).stdout.strip()
    # the dependencies (torch, hydra, ...) come from this environment; torchgf itself only from the wheel
    Path(purelib, "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    proc = subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "-q", str(wheel)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    workdir = tmp_path / "elsewhere"
    workdir.mkdir()
    where = subprocess.run([str(py), "-c", "import torchgf, torchgf.resources as r; print(torchgf.__file__); print(r.config_dir())"],
                           capture_output=True, text=True, cwd=workdir, check=True).stdout.split()
    assert str(ROOT) not in where[0] and where[1].startswith(purelib)
    run = subprocess.run([str(env_dir / "bin" / "torchgf"), "experiment=frame_transform", "debug=frame_transform",
                          "experiment.epochs=1"], capture_output=True, text=True, cwd=workdir, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    (metrics,) = workdir.glob("outputs/*/*/metrics.json")
    assert json.loads(metrics.read_text())["experiment"] == "frame_transform"
