"""The EIT sheet's finite-element model, built once with pyeit and cached on disk.

The sheet is the skin sleeve cut open along its seam (at the back of the arm, ``phi = pi``) and
laid flat: a rectangle ``width x length`` m in sheet coordinates ``(x, y)``, ``x = radius * phi``
around the arm (``-width/2 .. width/2``, x = 0 at the front), ``y = s`` along it (shoulder end at
``-length/2``). ``electrodes`` point electrodes sit on its perimeter at equal arc-length spacing,
starting half a spacing counter-clockwise from the middle of the shoulder-end edge (so the layout
is symmetric under both of the sheet's mirror axes), numbered counter-clockwise.

:func:`build_sheet_model` meshes the sheet (pyeit's distmesh), computes the adjacent-drive /
adjacent-measurement protocol's reference voltages and Jacobian on the empty (unit-conductivity)
sheet, and the one-step Gauss-Newton reconstruction matrix (pyeit's ``JAC``, Kotre's
regularisation ``lambda * diag(J^T J)^p``). :func:`load_sheet_model` returns it from the cache
(``$XDG_CACHE_HOME/torchgf/eit`` or ``~/.cache/torchgf/eit``), keyed by
:func:`torchgf.artifacts.cache_key` of every setting that shapes it and the pyeit version; the
file is an artifact (its key and the SHA-256 of its content in its header), verified on load and
rebuilt (with one warning) if it is corrupt, altered, not finite or belongs to other settings.
pyeit is imported only here, and only to build.
"""

from __future__ import annotations

import functools
import json
import math
import os
import warnings
from pathlib import Path

import torch
from torch import Tensor

FORMAT_VERSION = 1
KIND = "eit_sheet"
FIELDS = ("nodes", "elements", "electrodes", "sensitivity", "reference_voltages", "reconstruction")


def _pyeit():
    try:
        import pyeit.eit.jac
        import pyeit.eit.protocol
        import pyeit.mesh
        import pyeit.mesh.shape
    except ImportError as error:
        raise ImportError(
            'the EIT skin needs pyeit to build its sheet model: pip install "torchgf[eit]"'
        ) from error
    return pyeit


def pyeit_version() -> str:
    """The installed pyeit's version (read from its metadata, without importing it)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("pyeit")
    except PackageNotFoundError as error:
        raise ImportError('the EIT skin needs pyeit to build its sheet model: pip install "torchgf[eit]"') from error


def electrode_positions(electrodes: int, width: float, length: float) -> Tensor:
    """``(electrodes, 2)`` float64 sheet coordinates (m) of equally spaced perimeter electrodes,
    counter-clockwise from half a spacing after the middle of the ``y = -length/2`` edge."""
    half_w, half_l = width / 2, length / 2
    spacing = 2 * (width + length) / electrodes
    points = []
    for k in range(electrodes):
        t = (k + 0.5) * spacing  # arc length from the middle of the bottom edge, counter-clockwise
        if t < half_w:
            points.append((t, -half_l))
        elif t < half_w + length:
            points.append((half_w, -half_l + (t - half_w)))
        elif t < half_w + length + width:
            points.append((half_w - (t - half_w - length), half_l))
        elif t < half_w + 2 * length + width:
            points.append((-half_w, half_l - (t - half_w - length - width)))
        else:
            points.append((-half_w + (t - 1.5 * width - 2 * length), -half_l))
    return torch.tensor(points, dtype=torch.float64)


def settings_key(width: float, length: float, electrodes: int, mesh_size: float, regularisation: float,
                 prior_exponent: float) -> str:
    """The settings that shape the sheet model, as canonical JSON (the cache file's key)."""
    return json.dumps({
        "format": FORMAT_VERSION, "pyeit": pyeit_version(), "width": float(width), "length": float(length),
        "electrodes": int(electrodes), "mesh_size": float(mesh_size), "regularisation": float(regularisation),
        "prior_exponent": float(prior_exponent), "protocol": "adjacent drive, adjacent measurement (std)",
    }, sort_keys=True)


def build_sheet_model(width: float, length: float, electrodes: int, mesh_size: float, regularisation: float,
                      prior_exponent: float) -> dict[str, Tensor]:
    """Mesh the sheet and compute its EIT model with pyeit (seconds to a minute).

    Returns float64/int64 tensors: ``nodes (n, 2)`` m; ``elements (E, 3)`` node indices, counter-
    clockwise; ``electrodes (n_el,)`` node indices; ``reference_voltages (M,)``, the empty sheet's
    M = n_el (n_el - 3) adjacent-drive / adjacent-measurement voltages (unit current, unit
    conductivity), in pyeit's order (drive k = (k, k+1), measurement pairs ``v[m+1] - v[m]``
    not touching a driven electrode); ``sensitivity (M, E)`` = dV/dsigma_e (the negative of
    pyeit's Jacobian, which carries the opposite sign); ``reconstruction (E, M)``, the one-step
    Gauss-Newton matrix mapping a voltage change to a conductivity change,
    ``(S^T S + lambda diag(S^T S)^p)^-1 S^T``.
    """
    pyeit = _pyeit()
    import numpy as np

    half_w, half_l = width / 2, length / 2
    corners = np.array([[-half_w, -half_l], [half_w, -half_l], [half_w, half_l], [-half_w, half_l]])
    fixed = np.vstack([electrode_positions(electrodes, width, length).numpy(), corners])
    shape = functools.partial(pyeit.mesh.shape.rectangle, p1=[-half_w, -half_l], p2=[half_w, half_l])
    mesh = pyeit.mesh.create(electrodes, fd=shape, h0=mesh_size, p_fix=fixed, bbox=[[-half_w, -half_l], [half_w, half_l]])
    # distmesh can leave a node that no triangle uses (a singular stiffness matrix): drop it
    used = np.unique(mesh.element)
    if len(used) < mesh.n_nodes:
        renumber = -np.ones(mesh.n_nodes, dtype=np.int64)
        renumber[used] = np.arange(len(used))
        if (renumber[mesh.el_pos] < 0).any():
            raise RuntimeError(f"the sheet's mesh (mesh_size={mesh_size} m) left an electrode outside every triangle")
        mesh = pyeit.mesh.PyEITMesh(element=renumber[mesh.element], node=mesh.node[used], el_pos=renumber[mesh.el_pos], ref_node=0)
    protocol = pyeit.eit.protocol.create(electrodes, dist_exc=1, step_meas=1, parser_meas="std")
    solver = pyeit.eit.jac.JAC(mesh, protocol)
    solver.setup(p=prior_exponent, lamb=regularisation, method="kotre", perm=1.0)
    return {
        "nodes": torch.from_numpy(np.ascontiguousarray(mesh.node[:, :2], dtype=np.float64)),
        "elements": torch.from_numpy(np.ascontiguousarray(mesh.element, dtype=np.int64)),
        "electrodes": torch.from_numpy(np.ascontiguousarray(mesh.el_pos, dtype=np.int64)),
        "sensitivity": -torch.from_numpy(np.real(solver.J).astype(np.float64)),
        "reference_voltages": torch.from_numpy(np.real(solver.v0).astype(np.float64)),
        "reconstruction": -torch.from_numpy(np.real(solver.H).astype(np.float64)),
    }


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/torchgf/eit``, or ``~/.cache/torchgf/eit``."""
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(root) / "torchgf" / "eit"


def cache_path(key: str, cache_dir: str | os.PathLike | None = None) -> Path:
    """The cache file of the settings ``key`` (:func:`settings_key`)."""
    from torchgf.artifacts import cache_file, cache_key

    return cache_file(cache_dir if cache_dir is not None else default_cache_dir(), cache_key(KIND, {"settings": key}),
                      prefix="sheet_")


def validate_sheet_model(data: object, key: str, electrodes: int) -> str | None:
    """Why ``data`` (a loaded cache file) is not the model for ``key``, or None if it is."""
    if not isinstance(data, dict):
        return f"it holds a {type(data).__name__}, not a dict"
    if data.get("key") != key:
        return "it was built for other settings"
    missing = [name for name in FIELDS if not isinstance(data.get(name), Tensor)]
    if missing:
        return f"it lacks {missing}"
    nodes, elements, el_pos = data["nodes"], data["elements"], data["electrodes"]
    sensitivity, v0, reconstruction = data["sensitivity"], data["reference_voltages"], data["reconstruction"]
    n_meas = electrodes * (electrodes - 3)
    n_elems = elements.shape[0] if elements.ndim == 2 else -1
    shapes_ok = (
        nodes.ndim == 2 and nodes.shape[1] == 2 and elements.ndim == 2 and elements.shape[1] == 3
        and el_pos.shape == (electrodes,) and sensitivity.shape == (n_meas, n_elems)
        and v0.shape == (n_meas,) and reconstruction.shape == (n_elems, n_meas)
    )
    if not shapes_ok:
        return "its arrays have inconsistent shapes"
    if elements.is_floating_point() or el_pos.is_floating_point():
        return "its indices are not integers"
    if elements.min() < 0 or elements.max() >= nodes.shape[0] or el_pos.min() < 0 or el_pos.max() >= nodes.shape[0]:
        return "its indices point outside the nodes"
    for name in ("nodes", "sensitivity", "reference_voltages", "reconstruction"):
        if not data[name].is_floating_point() or not bool(torch.isfinite(data[name]).all()):
            return f"its {name} are not finite floats"
    return None


def load_sheet_model(width: float, length: float, electrodes: int, mesh_size: float, regularisation: float,
                     prior_exponent: float, cache_dir: str | os.PathLike | None = None) -> dict[str, Tensor]:
    """The sheet model of :func:`build_sheet_model`, from the cache if a valid file is there, else
    built and written to it atomically (a corrupt or foreign file is rebuilt, with a warning)."""
    from torchgf.artifacts import ArtifactError, load_artifact, save_cached

    key = settings_key(width, length, electrodes, mesh_size, regularisation, prior_exponent)
    path = cache_path(key, cache_dir)
    artifact_key = path.stem.removeprefix("sheet_")
    if os.path.lexists(path):
        try:
            data = load_artifact(path, kind=KIND, key=artifact_key)[0]
            problem = validate_sheet_model(data, key, electrodes)
        except (ArtifactError, OSError) as error:  # truncated, foreign, altered, not finite, another key
            problem = str(error).removeprefix(str(path)).lstrip(": ")
        if problem is None:
            return {name: data[name] for name in FIELDS}
        warnings.warn(f"the EIT sheet cache {path} is unusable ({problem}); rebuilding it", RuntimeWarning, stacklevel=3)
    model = build_sheet_model(width, length, electrodes, mesh_size, regularisation, prior_exponent)
    # a read-only or missing home: the model is built, only not kept
    save_cached(path, {"key": key, **model}, kind=KIND, key=artifact_key,
                warn=lambda message: warnings.warn(f"{message} (the EIT sheet)", RuntimeWarning, stacklevel=4))
    return model


def triangle_areas(nodes: Tensor, elements: Tensor) -> Tensor:
    """``(E,)`` areas (m^2) of counter-clockwise triangles."""
    a, b, c = nodes[elements[:, 0]], nodes[elements[:, 1]], nodes[elements[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def quadrature_points(nodes: Tensor, elements: Tensor) -> Tensor:
    """``(E, 3, 2)``: each triangle's three-point quadrature rule (barycentric 2/3, 1/6, 1/6; exact
    for quadratics), where a contact's conductivity profile is averaged over the triangle."""
    corners = nodes[elements]  # (E, 3, 2)
    weights = torch.full((3, 3), 1.0 / 6.0, dtype=nodes.dtype) + torch.eye(3, dtype=nodes.dtype) * 0.5
    return torch.einsum("qk,ekd->eqd", weights, corners)


def cell_average_matrix(centres: Tensor, areas: Tensor, rows: int, columns: int, width: float, length: float) -> Tensor:
    """``(rows * columns, E)``: the area-weighted mean over the elements whose centre lies in each
    cell of a ``rows x columns`` grid on the sheet (rows along y, columns along x; cell
    ``t = row * columns + column``); a cell holding no element centre takes its nearest element."""
    row = ((centres[:, 1] + length / 2) / length * rows).floor().clamp(0, rows - 1).long()
    column = ((centres[:, 0] + width / 2) / width * columns).floor().clamp(0, columns - 1).long()
    cell = row * columns + column
    matrix = torch.zeros(rows * columns, centres.shape[0], dtype=areas.dtype)
    matrix[cell, torch.arange(centres.shape[0])] = areas
    for t in torch.nonzero(matrix.sum(1) == 0).flatten().tolist():
        r, c = divmod(t, columns)
        centre = torch.tensor([-width / 2 + (c + 0.5) * width / columns, -length / 2 + (r + 0.5) * length / rows], dtype=centres.dtype)
        matrix[t, int(((centres - centre) ** 2).sum(1).argmin())] = 1.0
    return matrix / matrix.sum(1, keepdim=True)


def union_bound(stds: Tensor, tau: float) -> float:
    """``sum_t P(N(0, std_t^2) > tau)``: a bound on the chance that any cell of a no-contact reading
    (cell t normal with mean 0 and ``stds[t]``) exceeds ``tau`` (exact for one cell)."""
    return sum(0.5 * math.erfc(tau / (math.sqrt(2.0) * float(s))) for s in stds if float(s) > 0)


def threshold_for_rate(stds: Tensor, rate: float) -> float:
    """The smallest ``tau`` with :func:`union_bound` ``<= rate``, by bisection; 0 if all stds are 0."""
    stds = [float(s) for s in stds if float(s) > 0]
    if not stds:
        return 0.0

    def exceed(tau: float) -> float:
        return union_bound(stds, tau)

    low, high = 0.0, 10.0 * max(stds)
    while exceed(high) > rate:
        high *= 2
    for _ in range(100):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if exceed(mid) > rate else (low, mid)
    return high
