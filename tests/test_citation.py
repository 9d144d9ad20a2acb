"""CITATION.cff is valid CFF 1.2.0 (checked by cffconvert, the format's reference validator) and
names the software and both papers it implements; its version is the package's."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import torchgf

ROOT = Path(__file__).resolve().parents[1]
CFF = ROOT / "CITATION.cff"


def cffconvert(*args: str) -> subprocess.CompletedProcess:
    pytest.importorskip("cffconvert")  # in the dev extra
    code = "import sys; from cffconvert.cli.cli import cli; sys.exit(cli())"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=120)


def test_citation_file_is_valid_cff():
    proc = cffconvert("--validate", "-i", str(CFF))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "valid" in proc.stdout


def test_validator_refuses_a_broken_citation_file(tmp_path):
    broken = tmp_path / "CITATION.cff"
    # ours without its authors, which CFF requires: the check this file passes can fail
    text = CFF.read_text()
    assert "authors:\n  - name:" in text
    broken.write_text(text.replace("authors:\n  - name:", "maintainers:\n  - name:", 1))
    assert cffconvert("--validate", "-i", str(broken)).returncode != 0


def test_citation_names_the_version_and_both_papers():
    yaml = pytest.importorskip("yaml")
    cff = yaml.safe_load(CFF.read_text())
    assert str(cff["version"]) == torchgf.__version__
    titles = [ref["title"] for ref in cff["references"]]
    assert any("Body Schema" in t for t in titles) and any("Spatial Learning" in t for t in titles)
