"""The subpackages with heavy dependencies export their names lazily: importing them imports
neither pybullet nor pytorch-kinematics, and every exported name resolves to its module's object."""

import subprocess
import sys

import pytest


def test_sim_and_robots_import_nothing_heavy_until_a_name_is_used():
    code = (
        "import sys, torchgf, torchgf.sim, torchgf.robots\n"
        "heavy = [m for m in ('pybullet', 'pytorch_kinematics', 'yourdfpy') if m in sys.modules]\n"
        "print(heavy)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[]"


@pytest.mark.parametrize("package", ["torchgf.sim", "torchgf.robots"])
def test_every_exported_name_resolves_to_its_module(package):
    import importlib

    pkg = importlib.import_module(package)
    assert len(set(pkg.__all__)) == len(pkg.__all__)
    for name in pkg.__all__:
        obj = getattr(pkg, name)
        assert obj.__name__ == name and obj.__module__.startswith(package + ".")
    with pytest.raises(AttributeError, match=f"module '{package}' has no attribute 'NoSuchThing'"):
        getattr(pkg, "NoSuchThing")
