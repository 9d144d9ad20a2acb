"""Subpackages whose dependencies are heavy (pybullet, pytorch-kinematics) export their names
lazily, so that ``import torchgf.sim`` or ``torchgf.robots`` imports nothing until a name is used."""

from __future__ import annotations

import importlib
from typing import Callable


def lazy_exports(package: str, modules: dict[str, str]) -> tuple[Callable[[str], object], list[str]]:
    """``(__getattr__, __all__)`` for ``package``, whose ``modules`` maps each submodule's name to the
    space-separated names it exports; ``__getattr__`` imports that submodule on first use."""
    home = {name: f"{package}.{module}" for module, names in modules.items() for name in names.split()}

    def __getattr__(name: str):
        if name in home:
            return getattr(importlib.import_module(home[name]), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__, list(home)
