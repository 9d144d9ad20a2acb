"""Sphinx configuration. The API reference (``api/``) is generated here, at every build, from each
torchgf subpackage's ``__all__`` (subpackages discovered with pkgutil), so it follows the layout."""

from __future__ import annotations

import importlib
import inspect
import os
import pkgutil
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
# The gallery's and autodoc's imports run headless and leave the user's cache alone.
os.environ.setdefault("MPLBACKEND", "Agg")

import torchgf  # noqa: E402

project = "torchgf"
author = "the torchgf developers"
copyright = "the torchgf developers"
release = version = torchgf.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "**.ipynb_checkpoints", "sg_execution_times.rst"]
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3

html_theme = "furo"
html_title = f"torchgf {release}"

autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_inherit_docstrings = False  # gymnasium's and torch's docstrings are not ours to document
autodoc_default_options = {"members": True, "show-inheritance": True}
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True  # "Attributes:" as field lists: no second description of a member

sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",  # every plot_*.py is executed by the build
    "abort_on_example_error": True,
    "download_all_examples": False,
    "write_computation_times": True,
    "reference_url": {},
}

# ---------------------------------------------------------------- the API reference, generated

API = HERE / "api"


def _public_packages() -> list[str]:
    """torchgf's subpackages (not its private ones), parents before children."""
    names = [m.name for m in pkgutil.walk_packages(torchgf.__path__, "torchgf.")
             if m.ispkg and not any(part.startswith("_") for part in m.name.split("."))]
    return sorted(names, key=lambda n: (n.count("."), n))


def _submodules(package) -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules(package.__path__, package.__name__ + ".")
                  if not m.name.rsplit(".", 1)[1].startswith("_") and not m.ispkg)


def _directive(obj) -> str | None:
    if inspect.ismodule(obj):
        return None
    if inspect.isclass(obj):
        return "autoclass"
    if callable(obj):  # functions, and wrapped ones (functools.lru_cache)
        return "autofunction"
    return "autodata"


def _names(package) -> list[tuple[str, str]]:
    """``(home, name)`` pairs to document for ``package``: its ``__all__``, or, for a package without
    one, each submodule's ``__all__`` (or the public functions and classes it defines)."""
    if hasattr(package, "__all__"):
        return [(package.__name__, name) for name in package.__all__]
    pairs = []
    for module_name in _submodules(package):
        module = importlib.import_module(module_name)
        names = getattr(module, "__all__", None)
        if names is None:
            names = [n for n, v in vars(module).items() if not n.startswith("_")
                     and (inspect.isfunction(v) or inspect.isclass(v)) and v.__module__ == module_name]
        pairs += [(module_name, n) for n in names]
    return pairs


def _write_api() -> None:
    API.mkdir(exist_ok=True)
    for stale in API.glob("*.rst"):
        stale.unlink()
    documented: dict[int, str] = {}  # id(object) -> where it is documented: each object once
    pages = []
    for package_name in _public_packages():
        package = importlib.import_module(package_name)
        summary = (inspect.getdoc(package) or "").split("\n\n")[0].replace("\n", " ")
        lines = [package_name, "=" * len(package_name), "",
                 f".. automodule:: {package_name}", "   :no-members:", ""]
        rows, bodies = [], []
        for home, name in _names(package):
            obj = getattr(importlib.import_module(home), name)
            directive = _directive(obj)
            target = f"{home}.{name}"
            if directive is None:  # a submodule exported by name: it has its own page or section
                rows.append(f"   * - ``{name}``\n     - the module :mod:`{obj.__name__}`")
                continue
            if id(obj) in documented and directive != "autodata":
                rows.append(f"   * - ``{name}``\n     - :obj:`{documented[id(obj)]}`")
                continue
            documented.setdefault(id(obj), target)
            rows.append(f"   * - :obj:`{target}`\n     - {_one_line(obj, directive)}")
            bodies += _body(directive, home, name, obj)
        if rows:
            lines += [".. list-table::", "   :widths: 30 70", ""] + rows + [""] + bodies
        (API / f"{package_name}.rst").write_text("\n".join(lines) + "\n")
        pages.append(package_name)
    index = ["API reference", "=============", "",
             "Every name in each subpackage's ``__all__``, generated from the docstrings at build time.", "",
             ".. toctree::", "   :maxdepth: 1", ""] + [f"   {p}" for p in pages]
    (API / "index.rst").write_text("\n".join(index) + "\n")


def _body(directive: str, home: str, name: str, obj) -> list[str]:
    """The directive documenting ``home.name``. A constant gets autodoc where a ``#:`` comment
    documents it in ``home``'s source, else its type and value (autodoc would show its type's
    docstring, e.g. dict's)."""
    if directive != "autodata":
        return [f".. {directive}:: {home}.{name}", ""]
    from sphinx.pycode import ModuleAnalyzer

    if ("", name) in ModuleAnalyzer.for_module(home).find_attr_docs():
        return [f".. autodata:: {home}.{name}", ""]
    value = repr(obj).replace("`", "'")
    value = value if len(value) <= 200 else value[:197] + "..."
    return [f".. py:data:: {home}.{name}", f"   :type: {type(obj).__name__}", "", f"   ``{value}``", ""]


def _one_line(obj, directive: str) -> str:
    if directive == "autodata":
        return type(obj).__name__
    doc = inspect.getdoc(obj) or ""
    first = doc.split("\n\n")[0].replace("\n", " ").strip()
    return first.replace("|", "\\|") if first else ""


_write_api()
