"""The JACO2 URDF and load_urdf: the numbers of the arm's public description, one clear error per
problem, and the URDF's own forward kinematics (yourdfpy's scene graph) against Kinova's DH table."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import torch

from torchgf.resources import urdf_path
from torchgf.robots.jaco import JOINT_NAMES, LINK_NAMES, SKIN_LENGTH, SKIN_RADIUS, dh_forward_kinematics
from torchgf.robots.urdf import URDFError, load_urdf

URDF_FILE = urdf_path("jaco2_skin.urdf")
TEXT = URDF_FILE.read_text()


@pytest.fixture(scope="module")
def model():
    return load_urdf(URDF_FILE)


class TestShippedURDF:
    def test_links_and_joints(self, model):
        assert set(LINK_NAMES) <= set(model.link_map)
        assert tuple(model.actuated_joint_names) == JOINT_NAMES
        assert model.base_link == "base"

    def test_joint_numbers_from_the_facts(self, model):
        j = model.joint_map
        assert j["joint_2"].type == "revolute" and j["joint_3"].type == "revolute"
        assert (j["joint_2"].limit.lower, j["joint_2"].limit.upper) == (0.8203, 5.4629)
        assert (j["joint_3"].limit.lower, j["joint_3"].limit.upper) == (0.3316, 5.9516)
        for name in ("joint_1", "joint_4", "joint_5", "joint_6"):
            assert j[name].type == "continuous"
        assert [j[n].limit.effort for n in JOINT_NAMES] == [40, 80, 40, 20, 20, 20]
        assert [j[n].limit.velocity for n in JOINT_NAMES] == [0.6283, 0.6283, 0.6283, 0.8378, 0.8378, 0.8378]
        for name in JOINT_NAMES:
            np.testing.assert_allclose(j[name].axis, [0, 0, 1])
        np.testing.assert_allclose(j["joint_2"].origin[:3, 3], [0, 0.0016, -0.11875])
        np.testing.assert_allclose(j["joint_4"].origin[:3, 3], [0, 0.2073, -0.0114])

    def test_masses(self, model):
        masses = {name: link.inertial.mass for name, link in model.link_map.items() if link.inertial is not None}
        arm = sum(v for k, v in masses.items() if k not in ("skin", "end_effector"))
        assert arm == pytest.approx(0.468 + 0.748 + 0.99 + 0.676 + 2 * 0.426 + 0.99)
        assert 4.6 < arm < 5.0  # "total about 4.8 kg"

    def test_skin_sleeve_geometry(self, model):
        """250 mm around (one wrap of the upper arm), 320 mm along link_2, centred on it."""
        cylinder = model.link_map["skin"].collisions[0].geometry.cylinder
        assert 2 * math.pi * cylinder.radius == pytest.approx(0.250, abs=1e-4)
        assert cylinder.length == pytest.approx(0.320)
        assert (cylinder.radius, cylinder.length) == pytest.approx((SKIN_RADIUS, SKIN_LENGTH), abs=1e-4)
        skin_joint = model.joint_map["skin_joint"]
        assert skin_joint.parent == "link_2" and skin_joint.type == "fixed"
        np.testing.assert_allclose(skin_joint.origin[:3, 3], [0, -0.205, 0])
        # the upper arm under the sleeve is thinner, so the sleeve is the visible surface
        arm_tube = model.link_map["link_2"].collisions[0].geometry.cylinder
        assert arm_tube.radius < cylinder.radius

    def test_text_and_path_load_alike(self, model):
        again = load_urdf(TEXT)
        assert again.link_map.keys() == model.link_map.keys()
        assert load_urdf(TEXT.encode()).joint_map.keys() == model.joint_map.keys()


@pytest.fixture(scope="module")
def configurations():
    """12 joint vectors within the limits, radians."""
    rng = np.random.default_rng(0)
    q = rng.uniform(-math.pi, math.pi, size=(12, 6))
    q[:, 1] = rng.uniform(0.8203, 5.4629, 12)
    q[:, 2] = rng.uniform(0.3316, 5.9516, 12)
    return q


class TestURDFAgainstDH:
    """yourdfpy's forward kinematics of the URDF (independent of pytorch-kinematics) against the
    Denavit-Hartenberg table: the end-effector pose, and every joint axis."""

    def test_end_effector_pose(self, model, configurations):
        dh = dh_forward_kinematics(torch.tensor(configurations))
        for q, frames in zip(configurations, dh):
            model.update_cfg(q)
            urdf_pose = model.get_transform("end_effector", "base")
            # the DH table rounds the wrist links to 0.0741 m (the URDF's offsets give 0.07406)
            np.testing.assert_allclose(urdf_pose[:3, 3], frames[-1, :3, 3].numpy(), atol=2e-4)
            np.testing.assert_allclose(urdf_pose[:3, :3], frames[-1, :3, :3].numpy(), atol=2e-3)

    def test_joint_axes_and_origins_on_the_dh_axes(self, model, configurations):
        child = {name: model.joint_map[name].child for name in JOINT_NAMES}
        dh = dh_forward_kinematics(torch.tensor(configurations))
        for q, frames in zip(configurations, dh):
            model.update_cfg(q)
            for i, name in enumerate(JOINT_NAMES):
                pose = model.get_transform(child[name], "base")
                axis, origin = pose[:3, 2], pose[:3, 3]
                dh_axis, dh_point = frames[i, :3, 2].numpy(), frames[i, :3, 3].numpy()
                assert abs(float(axis @ dh_axis)) == pytest.approx(1.0, abs=1e-6), name
                # the URDF joint origin lies on the DH axis line
                offset = origin - dh_point
                assert np.linalg.norm(offset - (offset @ dh_axis) * dh_axis) < 2e-4, name


def _break(old: str, new: str, count: int = 1) -> str:
    assert old in TEXT, old
    return TEXT.replace(old, new, count)


BAD_URDFS = {
    "malformed XML": (TEXT[: len(TEXT) // 2], r"malformed XML"),
    "a revolute joint without limit": (
        _break('<limit lower="0.8203" upper="5.4629" effort="80" velocity="0.6283"/>', ""),
        r"joint 'joint_2' \(revolute\) has no <limit>",
    ),
    "a limit without upper": (
        _break('lower="0.3316" upper="5.9516"', 'lower="0.3316"'),
        r"joint 'joint_3'.*needs both lower and upper",
    ),
    "lower above upper": (_break('lower="0.3316"', 'lower="6.5"'), r"joint 'joint_3' has lower limit 6.5 >= upper limit 5.9516"),
    "a missing child link": (_break('<child link="link_3"/>', '<child link="forearm"/>'), r"joint 'joint_3' names a missing child link 'forearm'"),
    "a missing parent link": (_break('<parent link="link_1"/>', '<parent link="shoulder"/>'), r"joint 'joint_2' names a missing parent link 'shoulder'"),
    "a link defined twice": (_break('<link name="link_5">', '<link name="link_4">'), r"link 'link_4' is defined twice"),
    "a non-numeric mass": (_break('<mass value="0.99"/>', '<mass value="heavy"/>'), r"mass of link 'link_2' has a non-numeric value='heavy'"),
    "an unknown joint type": (_break('type="continuous"', 'type="spherical"'), r"joint 'joint_1' has type 'spherical'"),
    "a bad origin": (_break('xyz="0 0 0.15675"', 'xyz="0 0.15675"'), r"origin of joint 'joint_1' needs xyz as 3 finite numbers"),
    "two roots": (
        re.sub(r'<joint name="joint_4".*?</joint>', "", TEXT, flags=re.S),
        r"2 root links \['base', 'link_4'\]",
    ),
    "a negative cylinder": (_break('<cylinder radius="0.03" length="0.21"/>', '<cylinder radius="-0.03" length="0.21"/>'), r"cylinder of link 'link_3' needs a positive radius"),
    "a missing mesh file": (
        _break('<geometry><cylinder radius="0.04" length="0.157"/></geometry>', '<geometry><mesh filename="base.stl"/></geometry>'),
        r"missing file .*base.stl",
    ),
    "a package:// mesh": (
        _break('<geometry><cylinder radius="0.04" length="0.157"/></geometry>', '<geometry><mesh filename="package://jaco/base.stl"/></geometry>'),
        r"refers to 'package://jaco/base.stl': a package:// URI cannot be resolved here",
    ),
    "a package:// mesh in text": (
        _break('<geometry><cylinder radius="0.04" length="0.157"/></geometry>', '<geometry><mesh filename="package://jaco/base.stl"/></geometry>'),
        r"a package:// URI cannot be resolved here",
    ),
    "a missing file:// mesh": (
        _break('<geometry><cylinder radius="0.04" length="0.157"/></geometry>', '<geometry><mesh filename="file:///nowhere/base.stl"/></geometry>'),
        r"refers to 'file:///nowhere/base.stl', which lies outside the URDF's folder",
    ),
    "not a robot": ("<world name='w'/>", r"root element must be <robot>"),
    "empty": ("   ", r"the URDF is empty"),
}


class TestErrors:
    @pytest.mark.parametrize("case", sorted(BAD_URDFS))
    def test_one_clear_error(self, case, tmp_path):
        text, message = BAD_URDFS[case]
        source = text
        if "mesh" in case and "text" not in case:  # a file, so that the mesh path is resolved beside it
            source = tmp_path / "arm.urdf"
            source.write_text(text)
        with pytest.raises(URDFError, match=message):
            load_urdf(source)

    def test_urdf_error_is_a_value_error(self):
        assert issubclass(URDFError, ValueError)

    def test_missing_file(self, tmp_path):
        with pytest.raises(URDFError, match=r"no URDF file at .*nothing.urdf"):
            load_urdf(tmp_path / "nothing.urdf")

    def test_required_names(self):
        with pytest.raises(URDFError, match=r"missing required link\(s\) \['elbow'\]"):
            load_urdf(TEXT, required_links=["base", "elbow"])
        with pytest.raises(URDFError, match=r"missing required joint\(s\) \['joint_7'\]"):
            load_urdf(TEXT, required_joints=["joint_7"])

    def test_wrong_type(self):
        with pytest.raises(TypeError, match="path_or_text"):
            load_urdf(42)


class TestMeshConfinement:
    """Absolute, ../ and file:// mesh paths outside the URDF's folder and torchgf's packaged
    resources are refused unless the caller allows their folder (issue 25, item 8)."""

    MESH = '<geometry><cylinder radius="0.04" length="0.157"/></geometry>'

    def _urdf(self, folder, filename):
        path = folder / "arm.urdf"
        path.write_text(_break(self.MESH, f'<geometry><mesh filename="{filename}"/></geometry>'))
        return path

    @pytest.fixture
    def layout(self, tmp_path):
        (tmp_path / "robot" / "meshes").mkdir(parents=True)
        (tmp_path / "robot" / "meshes" / "base.stl").write_text("solid s\nendsolid s\n")
        (tmp_path / "elsewhere").mkdir()
        (tmp_path / "elsewhere" / "base.stl").write_text("solid s\nendsolid s\n")
        return tmp_path

    @pytest.mark.parametrize("kind", ["absolute", "dotdot", "file_uri", "symlink"])
    def test_a_mesh_outside_is_refused_unless_allowed(self, layout, kind):
        outside = layout / "elsewhere" / "base.stl"
        robot = layout / "robot"
        if kind == "symlink":  # inside by name, outside once the link is followed
            (robot / "meshes" / "link.stl").symlink_to(outside)
        filename = {"absolute": str(outside), "dotdot": "../elsewhere/base.stl", "file_uri": f"file://{outside}",
                    "symlink": "meshes/link.stl"}[kind]
        urdf = self._urdf(robot, filename)
        with pytest.raises(URDFError, match="lies outside the URDF's folder and torchgf's packaged resources"):
            load_urdf(urdf)
        load_urdf(urdf, allowed_mesh_dirs=[layout / "elsewhere"])  # asked for: loaded

    def test_a_mesh_inside_is_loaded(self, layout):
        robot = layout / "robot"
        for filename in ("meshes/base.stl", str(robot / "meshes" / "base.stl"), f"file://{robot / 'meshes' / 'base.stl'}",
                         "meshes/../meshes/base.stl"):
            urdf = load_urdf(self._urdf(robot, filename))
            meshes = [g.geometry.mesh.filename for link in urdf.robot.links for g in link.visuals + link.collisions
                      if g.geometry.mesh is not None]
            assert filename in meshes  # loaded, the mesh kept as written

    def test_text_may_not_climb_out(self):
        with pytest.raises(URDFError, match=r"may not climb out of its folder"):
            load_urdf(_break(self.MESH, '<geometry><mesh filename="../../etc/base.stl"/></geometry>'))
        with pytest.raises(URDFError, match="lies outside"):
            load_urdf(_break(self.MESH, '<geometry><mesh filename="/etc/hostname"/></geometry>'))

    def test_the_allow_list_is_a_list_of_folders(self, layout):
        with pytest.raises(TypeError, match="allowed_mesh_dirs must be a list of folders"):
            load_urdf(self._urdf(layout / "robot", "meshes/base.stl"), allowed_mesh_dirs=str(layout))
        with pytest.raises(TypeError, match="allowed_mesh_dirs must hold folder paths"):
            load_urdf(self._urdf(layout / "robot", "meshes/base.stl"), allowed_mesh_dirs=[None])
