"""Subpackages whose dependencies are heavy (pybullet, pytorch-kinematics) export their names
lazily, so that ``import torchgf.sim`` or ``torchgf.robots`` imports nothing until a name is used."""

from __future__ import annotations

import importlib
from typing import Callable


def lazy_exports(package: str, exports: dict[str, str]) -> Callable[[str], object]:
    """A module ``__getattr__`` that imports ``exports[name]`` (a module path) on first use."""

    def __getattr__(name: str):
        if name in exports:
            return getattr(importlib.import_module(exports[name]), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__
