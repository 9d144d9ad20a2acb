"""Loading and validating a URDF: one clear error naming the problem.

:func:`load_urdf` reads a URDF file or text strictly (malformed XML is an error, not recovered),
checks its structure (every link and joint named once, every joint's parent and child links
present, one root, a tree, a ``<limit>`` with ``lower < upper`` on every revolute and prismatic
joint, effort and velocity on every limit, positive masses, mesh files that exist (no
``package://`` URIs), the links and joints the caller requires) and returns a :class:`yourdfpy.URDF`. Any problem raises
:class:`URDFError` (a ``ValueError``) whose message names the element at fault.

Mesh files are confined: an absolute, ``../`` or ``file://`` mesh path must lead (after links are
resolved) into the URDF's own folder or torchgf's packaged resources (:func:`torchgf.resources.urdf_dir`),
unless the caller names further folders in ``allowed_mesh_dirs``; a URDF from elsewhere cannot make
the simulator open any file on the machine.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Iterable

__all__ = ["URDFError", "load_urdf", "read_urdf_text"]

_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


class URDFError(ValueError):
    """A URDF that cannot be used: malformed XML, or a missing or inconsistent element."""


def read_urdf_text(path_or_text: str | Path | bytes) -> tuple[str, str]:
    """The URDF's text and a name for it in messages: ``(text, source)``.

    A ``Path``, or a ``str`` that does not start with ``<``, is a file path; a ``str`` or
    ``bytes`` starting with ``<`` (after white space) is the URDF text itself.
    """
    if isinstance(path_or_text, bytes):
        return path_or_text.decode("utf-8"), "<URDF text>"
    if isinstance(path_or_text, str) and not path_or_text.strip():
        return path_or_text, "<URDF text>"
    if isinstance(path_or_text, Path) or (isinstance(path_or_text, str) and not path_or_text.lstrip().startswith("<")):
        path = Path(path_or_text)
        if not path.is_file():
            raise URDFError(f"no URDF file at {str(path)!r}")
        return path.read_text(encoding="utf-8"), str(path)
    if isinstance(path_or_text, str):
        return path_or_text, "<URDF text>"
    raise TypeError(f"path_or_text must be a path (str or Path) or the URDF text (str or bytes), got {type(path_or_text).__name__}")


def _float(element, attribute: str, where: str, source: str) -> float | None:
    raw = element.get(attribute)
    if raw is None:
        return None
    try:
        value = float(raw)
    except ValueError:
        raise URDFError(f"{source}: {where} has a non-numeric {attribute}={raw!r}") from None
    if not math.isfinite(value):
        raise URDFError(f"{source}: {where} has a non-finite {attribute}={raw!r}")
    return value


def _vector(element, attribute: str, where: str, source: str) -> None:
    raw = element.get(attribute)
    if raw is None:
        return
    parts = raw.split()
    try:
        values = [float(v) for v in parts]
    except ValueError:
        raise URDFError(f"{source}: {where} has a non-numeric {attribute}={raw!r}") from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise URDFError(f"{source}: {where} needs {attribute} as 3 finite numbers, got {raw!r}")


def _packaged_dirs() -> list[Path]:
    try:
        from torchgf.resources import urdf_dir

        return [urdf_dir()]
    except FileNotFoundError:  # an incomplete installation: no packaged folder to allow
        return []


def _check_mesh(filename: str, where: str, source: str, base_dir: Path | None,
                allowed: tuple[Path, ...] = ()) -> None:
    """A mesh is a file path (relative to the URDF's folder) or a ``file://`` URI to an existing
    file inside the URDF's folder, torchgf's packaged resources or an ``allowed`` folder;
    ``package://`` and other URIs are refused, since pytorch-kinematics cannot resolve them
    (it asserts later, far from the URDF)."""
    given = filename
    if "://" in filename:
        scheme, _, rest = filename.partition("://")
        if scheme != "file":
            raise URDFError(f"{source}: {where} refers to {filename!r}: a {scheme}:// URI cannot be resolved here "
                            f"(no ROS package path); give the mesh as a path relative to the URDF")
        filename = rest
        if not Path(filename).is_absolute():
            raise URDFError(f"{source}: {where} refers to {'file://' + filename!r}: a file:// URI needs an absolute path")
    if base_dir is None and not Path(filename).is_absolute():
        if ".." in Path(filename).parts:
            raise URDFError(f"{source}: {where} refers to {filename!r}: a relative mesh path in URDF text may not "
                            "climb out of its folder (..)")
        return  # URDF text: a relative mesh path has no folder to be checked against
    mesh_path = Path(filename) if Path(filename).is_absolute() else base_dir / filename
    resolved = mesh_path.resolve()
    roots = [r.resolve() for r in ((base_dir,) if base_dir is not None else ()) + tuple(_packaged_dirs()) + tuple(allowed)]
    if not any(resolved.is_relative_to(root) for root in roots):
        raise URDFError(f"{source}: {where} refers to {given!r}, which lies outside the URDF's folder and "
                        f"torchgf's packaged resources: pass allowed_mesh_dirs=[...] to load meshes from elsewhere")
    if not mesh_path.is_file():
        raise URDFError(f"{source}: {where} refers to a missing file {str(mesh_path)!r}")


def _unique_name(element, seen, source: str) -> str:
    """The ``name`` of a <link> or <joint>, which must be given and not be in ``seen`` yet."""
    name = element.get("name")
    if not name:
        raise URDFError(f"{source}: a <{element.tag}> has no name")
    if name in seen:
        raise URDFError(f"{source}: {element.tag} {name!r} is defined twice")
    return name


def _check_structure(root, source: str, base_dir: Path | None, allowed: tuple[Path, ...] = ()) -> None:
    if root.tag != "robot":
        raise URDFError(f"{source}: the root element must be <robot>, got <{root.tag}>")
    if not root.get("name"):
        raise URDFError(f"{source}: the <robot> element has no name")
    links: dict[str, object] = {}
    for link in root.findall("link"):
        name = _unique_name(link, links, source)
        links[name] = link
        inertial = link.find("inertial")
        if inertial is not None:
            mass = inertial.find("mass")
            value = None if mass is None else _float(mass, "value", f"the mass of link {name!r}", source)
            if value is None:
                raise URDFError(f"{source}: link {name!r} has an <inertial> without <mass value=...>")
            if value < 0:
                raise URDFError(f"{source}: link {name!r} has a negative mass {value}")
        for kind in ("visual", "collision"):
            for element in link.findall(kind):
                geometry = element.find("geometry")
                if geometry is None or len(geometry) == 0:
                    raise URDFError(f"{source}: a <{kind}> of link {name!r} has no <geometry>")
                shape = geometry[0]
                where = f"the {kind} {shape.tag} of link {name!r}"
                if shape.tag == "cylinder":
                    for attribute in ("radius", "length"):
                        value = _float(shape, attribute, where, source)
                        if value is None or value <= 0:
                            raise URDFError(f"{source}: {where} needs a positive {attribute}, got {shape.get(attribute)!r}")
                elif shape.tag == "sphere":
                    value = _float(shape, "radius", where, source)
                    if value is None or value <= 0:
                        raise URDFError(f"{source}: {where} needs a positive radius, got {shape.get('radius')!r}")
                elif shape.tag == "box":
                    _vector(shape, "size", where, source)
                    if shape.get("size") is None:
                        raise URDFError(f"{source}: {where} has no size")
                elif shape.tag == "mesh":
                    filename = shape.get("filename")
                    if not filename:
                        raise URDFError(f"{source}: {where} has no filename")
                    _check_mesh(filename, where, source, base_dir, allowed)
                else:
                    raise URDFError(f"{source}: {where}: unknown geometry <{shape.tag}>")
                origin = element.find("origin")
                if origin is not None:
                    _vector(origin, "xyz", f"the {kind} origin of link {name!r}", source)
                    _vector(origin, "rpy", f"the {kind} origin of link {name!r}", source)
    if not links:
        raise URDFError(f"{source}: the robot has no <link>")

    joints: set[str] = set()
    parent_of: dict[str, str] = {}
    for joint in root.findall("joint"):
        name = _unique_name(joint, joints, source)
        joints.add(name)
        kind = joint.get("type")
        if kind not in _JOINT_TYPES:
            raise URDFError(f"{source}: joint {name!r} has type {kind!r}; expected one of {list(_JOINT_TYPES)}")
        ends = {}
        for end in ("parent", "child"):
            element = joint.find(end)
            link_name = None if element is None else element.get("link")
            if not link_name:
                raise URDFError(f"{source}: joint {name!r} has no <{end} link=...>")
            if link_name not in links:
                raise URDFError(f"{source}: joint {name!r} names a missing {end} link {link_name!r}")
            ends[end] = link_name
        if ends["child"] in parent_of:
            raise URDFError(f"{source}: link {ends['child']!r} is the child of two joints ({parent_of[ends['child']]!r} and {name!r})")
        parent_of[ends["child"]] = name
        origin = joint.find("origin")
        if origin is not None:
            _vector(origin, "xyz", f"the origin of joint {name!r}", source)
            _vector(origin, "rpy", f"the origin of joint {name!r}", source)
        axis = joint.find("axis")
        if axis is not None:
            _vector(axis, "xyz", f"the axis of joint {name!r}", source)
            values = [float(v) for v in axis.get("xyz", "1 0 0").split()]
            if math.hypot(*values) < 1e-12:
                raise URDFError(f"{source}: joint {name!r} has a zero axis")
        limit = joint.find("limit")
        if kind in ("revolute", "prismatic"):
            if limit is None:
                raise URDFError(f"{source}: joint {name!r} ({kind}) has no <limit>")
            lower = _float(limit, "lower", f"the limit of joint {name!r}", source)
            upper = _float(limit, "upper", f"the limit of joint {name!r}", source)
            if lower is None or upper is None:
                raise URDFError(f"{source}: the <limit> of joint {name!r} ({kind}) needs both lower and upper")
            if not lower < upper:
                raise URDFError(f"{source}: joint {name!r} has lower limit {lower} >= upper limit {upper}")
        if limit is not None:
            for attribute in ("effort", "velocity"):
                value = _float(limit, attribute, f"the limit of joint {name!r}", source)
                if value is None:
                    raise URDFError(f"{source}: the <limit> of joint {name!r} has no {attribute}")
                if value < 0:
                    raise URDFError(f"{source}: joint {name!r} has a negative {attribute} limit {value}")

    roots = [name for name in links if name not in parent_of]
    if len(roots) != 1:
        if not roots:
            raise URDFError(f"{source}: the joints form a cycle: no link is without a parent")
        raise URDFError(f"{source}: the robot has {len(roots)} root links {roots}; links must be joined into one tree")
    # every link reachable from the root (no cycles elsewhere)
    children: dict[str, list[str]] = {}
    for joint in root.findall("joint"):
        children.setdefault(joint.find("parent").get("link"), []).append(joint.find("child").get("link"))
    seen, stack = set(), [roots[0]]
    while stack:
        link = stack.pop()
        seen.add(link)
        stack.extend(c for c in children.get(link, []) if c not in seen)
    unreachable = sorted(set(links) - seen)
    if unreachable:
        raise URDFError(f"{source}: links {unreachable} are not connected to the root {roots[0]!r} (a cycle?)")


def load_urdf(
    path_or_text: str | Path | bytes,
    *,
    required_links: Iterable[str] = (),
    required_joints: Iterable[str] = (),
    allowed_mesh_dirs: Iterable[str | Path] | None = None,
):
    """Load a URDF with yourdfpy and validate it.

    Args:
        path_or_text: a file path, or the URDF text (``str``/``bytes`` starting with ``<``).
        required_links, required_joints: names that must be present (e.g. the links a robot
            class relies on); a missing one is an error naming it.
        allowed_mesh_dirs: folders, beyond the URDF's own and torchgf's packaged resources, that
            mesh files may lie in (None: no others).

    Returns:
        a ``yourdfpy.URDF`` (scene graph built, meshes not loaded), for ``link_fk`` and friends.

    Raises:
        URDFError: malformed XML, a missing file, a structural problem, a missing required name;
            the message names the source and the element at fault.
    """
    from lxml import etree
    import yourdfpy

    if allowed_mesh_dirs is None:
        allowed: tuple[Path, ...] = ()
    else:
        if isinstance(allowed_mesh_dirs, (str, Path)):
            raise TypeError(f"allowed_mesh_dirs must be a list of folders, got the single {type(allowed_mesh_dirs).__name__} "
                            f"{str(allowed_mesh_dirs)!r}: pass [{str(allowed_mesh_dirs)!r}]")
        allowed = tuple(Path(d).expanduser() for d in allowed_mesh_dirs if isinstance(d, (str, Path)))
        if len(allowed) != len(list(allowed_mesh_dirs)):
            raise TypeError(f"allowed_mesh_dirs must hold folder paths (str or Path), got {list(allowed_mesh_dirs)!r}")
    text, source = read_urdf_text(path_or_text)
    base_dir = None if source == "<URDF text>" else Path(source).resolve().parent
    if not text.strip():
        raise URDFError(f"{source}: the URDF is empty")
    try:
        root = etree.fromstring(text.encode("utf-8"), parser=etree.XMLParser(remove_blank_text=True, remove_comments=True))
    except etree.XMLSyntaxError as error:
        raise URDFError(f"{source}: malformed XML: {error}") from None
    _check_structure(root, source, base_dir, allowed)

    link_names = {link.get("name") for link in root.findall("link")}
    joint_names = {joint.get("name") for joint in root.findall("joint")}
    missing_links = [name for name in required_links if name not in link_names]
    if missing_links:
        raise URDFError(f"{source}: missing required link(s) {missing_links}; the URDF has {sorted(link_names)}")
    missing_joints = [name for name in required_joints if name not in joint_names]
    if missing_joints:
        raise URDFError(f"{source}: missing required joint(s) {missing_joints}; the URDF has {sorted(joint_names)}")

    try:
        robot = yourdfpy.URDF._parse_robot(xml_element=root)
        urdf = yourdfpy.URDF(robot=robot, build_scene_graph=True, load_meshes=False, mesh_dir=str(base_dir or ""))
    except Exception as error:  # yourdfpy's own parse errors, named
        raise URDFError(f"{source}: yourdfpy could not read the URDF: {error}") from error
    errors: list = []
    if not urdf.validate(validation_fn=lambda found: errors.extend(found) or not found):
        raise URDFError(f"{source}: {'; '.join(str(e) for e in errors)}")
    return urdf
