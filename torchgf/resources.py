"""Where the package's data lives: ``configs/`` and ``urdf/``.

In a source checkout (or an editable install) they are the top-level folders beside the package;
in a built wheel they are shipped inside the package as ``torchgf/configs`` and ``torchgf/urdf``.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent


def _find(name: str) -> Path:
    for candidate in (_PACKAGE_DIR / name, _PACKAGE_DIR.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        f"torchgf's '{name}' folder was found neither in the package ({_PACKAGE_DIR / name}) nor "
        f"beside it ({_PACKAGE_DIR.parent / name}); the installation is incomplete"
    )


def config_dir() -> Path:
    """The folder holding the Hydra configs (``config.yaml`` and its groups)."""
    return _find("configs")


def urdf_dir() -> Path:
    """The folder holding the robots' URDF files."""
    return _find("urdf")


def urdf_path(name: str) -> Path:
    """The path of one of the shipped URDFs, e.g. ``urdf_path("jaco2_skin.urdf")``."""
    path = urdf_dir() / name
    if not path.is_file():
        available = sorted(p.name for p in urdf_dir().glob("*.urdf"))
        raise FileNotFoundError(f"no URDF named {name!r} in {urdf_dir()}; available: {available}")
    return path
