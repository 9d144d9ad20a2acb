"""JacoArm: forward kinematics of links and taxels against PyBullet's link states and ray casts,
and against the DH table; batching, gradients, devices and dtypes; the one-joint protocol."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from torchgf.resources import urdf_path
from torchgf.robots.jaco import (
    JOINT_NAMES,
    LINK_NAMES,
    SKIN_RADIUS,
    JacoArm,
    OneJointProtocol,
    dh_forward_kinematics,
    protocol_joint_positions,
    taxel_grid,
    taxel_surface_coordinates,
)
from torchgf.robots.urdf import URDFError


@pytest.fixture(scope="module")
def arm():
    return JacoArm(dtype=torch.float64)


@pytest.fixture(scope="module")
def bullet():
    """PyBullet (DIRECT) with the URDF loaded, and its joint/link indices by name."""
    import pybullet
    from pybullet_utils import bullet_client

    client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
    body = client.loadURDF(
        str(urdf_path("jaco2_skin.urdf")), useFixedBase=True,
        flags=pybullet.URDF_USE_INERTIA_FROM_FILE | pybullet.URDF_USE_IMPLICIT_CYLINDER,
    )
    joints, links = {}, {}
    for i in range(client.getNumJoints(body)):
        info = client.getJointInfo(body, i)
        joints[info[1].decode()] = i
        links[info[12].decode()] = i
    yield client, body, joints, links
    client.disconnect()


def _set(bullet, q):
    client, body, joints, _ = bullet
    for name, value in zip(JOINT_NAMES, q.tolist()):
        client.resetJointState(body, joints[name], value)


def _bullet_pose(bullet, link):
    client, body, _, links = bullet
    if link == "base":
        return np.eye(4)
    state = client.getLinkState(body, links[link], computeForwardKinematics=True)
    pose = np.eye(4)
    pose[:3, :3] = np.array(client.getMatrixFromQuaternion(state[5])).reshape(3, 3)
    pose[:3, 3] = state[4]
    return pose


@pytest.fixture(scope="module")
def configurations():
    g = torch.Generator().manual_seed(0)
    q = (torch.rand(8, 6, generator=g, dtype=torch.float64) * 2 - 1) * math.pi
    q[:, 1] = 0.8203 + torch.rand(8, generator=g, dtype=torch.float64) * (5.4629 - 0.8203)
    q[:, 2] = 0.3316 + torch.rand(8, generator=g, dtype=torch.float64) * (5.9516 - 0.3316)
    return q


class TestAgainstPyBullet:
    def test_every_link(self, arm, bullet, configurations):
        frames = arm.forward_kinematics(configurations)
        assert set(frames) == set(LINK_NAMES)
        for b, q in enumerate(configurations):
            _set(bullet, q)
            for link in LINK_NAMES:
                expected = _bullet_pose(bullet, link)
                got = frames[link][b].numpy()
                np.testing.assert_allclose(got[:3, 3], expected[:3, 3], atol=1e-4, err_msg=link)
                np.testing.assert_allclose(got[:3, :3], expected[:3, :3], atol=1e-4, err_msg=link)

    def test_float32_arm_agrees_too(self, bullet, configurations):
        arm32 = JacoArm()
        frames = arm32.forward_kinematics(configurations.float())
        for b, q in enumerate(configurations):
            _set(bullet, q)
            np.testing.assert_allclose(frames["end_effector"][b, :3, 3].numpy(), _bullet_pose(bullet, "end_effector")[:3, 3], atol=1e-4)

    def test_taxels_lie_on_the_simulated_sleeve(self, arm, bullet):
        """A ray cast along each taxel's normal toward the arm hits PyBullet's skin link at the
        taxel, where the surface has the taxel's normal."""
        client, body, _, links = bullet
        q_all = arm.protocol_joint_positions(torch.tensor([0.0, 30.0, 60.0, 100.0], dtype=torch.float64))
        positions, normals = arm.taxels(q_all)  # (in random poses the forearm may cover the sleeve)
        for b, q in enumerate(q_all):
            _set(bullet, q)
            starts = (positions[b] + 0.02 * normals[b]).tolist()
            ends = (positions[b] - 0.01 * normals[b]).tolist()
            for t, hit in enumerate(client.rayTestBatch(starts, ends)):
                assert hit[0] == body and hit[1] == links["skin"], (b, t)
                np.testing.assert_allclose(hit[3], positions[b, t].numpy(), atol=1e-4)
                # PyBullet's ray-cylinder normals are approximate (convex cast): within 2.6 degrees
                assert float(np.dot(hit[4], normals[b, t].numpy())) > 0.999

    def test_taxels_follow_the_simulated_skin_link(self, arm, bullet, configurations):
        positions = arm.taxel_positions(configurations)
        local = arm.taxel_local_positions.numpy()
        for b, q in enumerate(configurations):
            _set(bullet, q)
            pose = _bullet_pose(bullet, "skin")
            np.testing.assert_allclose(positions[b].numpy(), local @ pose[:3, :3].T + pose[:3, 3], atol=1e-4)


class TestAgainstDH:
    def test_end_effector(self, arm, configurations):
        frames = arm.forward_kinematics(configurations)
        dh = dh_forward_kinematics(configurations)
        # the DH table rounds the wrist links to 0.0741 m (the URDF's offsets: 0.07406 m)
        torch.testing.assert_close(frames["end_effector"][:, :3, 3], dh[:, -1, :3, 3], atol=2e-4, rtol=0)
        torch.testing.assert_close(frames["end_effector"][:, :3, :3], dh[:, -1, :3, :3], atol=2e-3, rtol=0)

    def test_joint_axes(self, arm, configurations):
        frames = arm.forward_kinematics(configurations)
        dh = dh_forward_kinematics(configurations)
        children = ("link_1", "link_2", "link_3", "link_4", "link_5", "hand")
        for i, link in enumerate(children):
            cosine = (frames[link][:, :3, 2] * dh[:, i, :3, 2]).sum(-1).abs()
            torch.testing.assert_close(cosine, torch.ones_like(cosine), atol=1e-6, rtol=0)

    def test_dh_shapes_and_errors(self):
        assert dh_forward_kinematics(torch.zeros(3, 6)).shape == (3, 7, 4, 4)
        with pytest.raises(ValueError, match=r"q must have shape \(B, 6\)"):
            dh_forward_kinematics(torch.zeros(6))


class TestModule:
    def test_shapes_and_batching(self, arm, configurations):
        frames = arm.forward_kinematics(configurations)
        assert all(v.shape == (8, 4, 4) for v in frames.values())
        one = arm.forward_kinematics(configurations[3:4])
        torch.testing.assert_close(one["hand"][0], frames["hand"][3])
        assert arm.taxel_positions(configurations).shape == (8, arm.num_taxels, 3)
        assert arm(configurations).shape == (8, 96, 3)
        normals = arm.taxel_normals(configurations)
        torch.testing.assert_close(normals.norm(dim=-1), torch.ones(8, 96, dtype=torch.float64))

    def test_gradients(self, arm, configurations):
        q = configurations[:2].clone().requires_grad_(True)
        assert torch.autograd.gradcheck(arm.taxel_positions, (q,))
        assert torch.autograd.gradcheck(lambda x: arm.forward_kinematics(x)["end_effector"], (q,))

    def test_to_dtype_moves_the_chain(self, configurations):
        arm32 = JacoArm()
        assert arm32.forward_kinematics(configurations.float())["hand"].dtype == torch.float32
        arm64 = arm32.to(torch.float64)
        assert arm64 is arm32 and arm64.dtype == torch.float64
        assert arm64.forward_kinematics(configurations)["hand"].dtype == torch.float64
        assert arm64.lower_limits.dtype == torch.float64 and arm64.taxel_local_positions.dtype == torch.float64
        arm64.float()
        assert arm64.taxel_positions(configurations.float()).dtype == torch.float32
        with pytest.raises(TypeError, match=r"q has dtype torch.float64 but the arm is torch.float32"):
            arm64.forward_kinematics(configurations)

    def test_state_dict_holds_the_buffers(self, arm):
        keys = set(arm.state_dict())
        assert {"lower_limits", "upper_limits", "taxel_local_positions", "taxel_local_normals"} <= keys

    def test_input_errors(self, arm):
        with pytest.raises(ValueError, match=r"q must have shape \(B, 6\), got shape \(6,\)"):
            arm.forward_kinematics(torch.zeros(6, dtype=torch.float64))
        with pytest.raises(ValueError, match=r"q holds non-finite"):
            arm.forward_kinematics(torch.full((1, 6), float("nan"), dtype=torch.float64))
        with pytest.raises(TypeError, match="q must be a torch.Tensor"):
            arm.forward_kinematics([[0.0] * 6])
        with pytest.raises(ValueError, match="link must be one of"):
            arm.link_pose(torch.zeros(1, 6, dtype=torch.float64), "elbow")

    def test_limits(self, arm):
        assert arm.lower_limits[1].item() == pytest.approx(0.8203) and arm.upper_limits[2].item() == pytest.approx(5.9516)
        assert math.isinf(arm.lower_limits[0].item())
        inside = torch.tensor([[0.0, 2.0, 2.0, 0.0, 0.0, 0.0], [0.0, 0.5, 2.0, 0.0, 0.0, 0.0]], dtype=torch.float64)
        assert arm.within_limits(inside).tolist() == [True, False]

    def test_a_urdf_without_the_skin(self):
        text = urdf_path("jaco2_skin.urdf").read_text()
        start, end = text.index('<joint name="skin_joint"'), text.index('<joint name="joint_3"')
        with pytest.raises(URDFError, match=r"missing required link\(s\) \['skin'\]"):
            JacoArm(text[:start] + text[end:].replace(text[text.index('<link name="skin">'):text.index("</link>", text.index('<link name="skin">')) + 7], ""))


class TestTaxelGrid:
    def test_default_grid(self, arm):
        assert (arm.taxel_rows, arm.taxel_columns, arm.num_taxels) == (8, 12, 96)
        s, phi = taxel_surface_coordinates(8, 12)
        # rows along the arm 40 mm apart, centred on the sleeve; columns 30 degrees apart, symmetric about the front
        torch.testing.assert_close(s.view(8, 12)[:, 0], torch.linspace(-0.14, 0.14, 8, dtype=torch.float64))
        torch.testing.assert_close(phi[:12], torch.linspace(-11 * math.pi / 12, 11 * math.pi / 12, 12, dtype=torch.float64))
        _, two = taxel_surface_coordinates(8, 2)  # 2 columns: the sleeve's two sides
        torch.testing.assert_close(two[:2], torch.tensor([-math.pi / 2, math.pi / 2], dtype=torch.float64))

    @pytest.mark.parametrize("rows, columns", [(1, 1), (4, 6), (10, 3)])
    def test_grid_on_the_sleeve(self, rows, columns):
        positions, normals = taxel_grid(rows, columns)
        assert positions.shape == (rows * columns, 3)
        torch.testing.assert_close(positions[:, :2].norm(dim=1), torch.full((rows * columns,), SKIN_RADIUS, dtype=torch.float64))
        torch.testing.assert_close(positions[:, :2] / SKIN_RADIUS, normals[:, :2])
        assert positions[:, 2].abs().max() < 0.16
        # symmetric about the front (phi = 0): the seam at the back
        _, phi = taxel_surface_coordinates(rows, columns)
        torch.testing.assert_close(phi.sum(), torch.tensor(0.0, dtype=torch.float64), atol=1e-9, rtol=0)

    def test_configurable_grid_in_the_arm(self):
        arm = JacoArm(taxel_rows=4, taxel_columns=6)
        assert arm.taxel_positions(arm.protocol_joint_positions(10.0)).shape == (1, 24, 3)

    def test_bad_grid(self):
        with pytest.raises(ValueError, match="positive integers rows x columns, got 0 x 2"):
            taxel_grid(0, 2)


class TestProtocol:
    def test_angles_move_the_upper_arm_in_the_vertical_plane(self, arm):
        q = arm.protocol_joint_positions(torch.tensor([0.0, 45.0, 90.0, 100.0], dtype=torch.float64))
        frames = arm.forward_kinematics(q)
        direction = frames["link_3"][:, :3, 3] - frames["link_2"][:, :3, 3]  # shoulder -> elbow
        direction = direction / direction.norm(dim=1, keepdim=True)
        elevation = torch.rad2deg(torch.atan2(direction[:, 2], direction[:, 0]))
        torch.testing.assert_close(elevation, torch.tensor([0.0, 45.0, 90.0, 100.0], dtype=torch.float64), atol=1e-4, rtol=0)
        torch.testing.assert_close(direction[:, 1], torch.zeros(4, dtype=torch.float64), atol=1e-6, rtol=0)
        assert bool(arm.within_limits(q).all())

    def test_only_the_moving_joint_changes(self, arm):
        q = arm.protocol_joint_positions([0.0, 100.0])
        changed = (q[0] != q[1]).nonzero().flatten().tolist()
        assert changed == [JOINT_NAMES.index(arm.protocol.moving_joint)]
        torch.testing.assert_close(torch.rad2deg(q[1, 1] - q[0, 1]), torch.tensor(100.0, dtype=torch.float64))

    @pytest.mark.parametrize("angle", [-1.0, 100.5, 180.0, float("nan")])
    def test_out_of_range(self, arm, angle):
        with pytest.raises(ValueError, match=r"angle_deg must be in \[0, 100\] degrees, got " + (r"nan" if math.isnan(angle) else f"{angle:g}")):
            arm.protocol_joint_positions(angle)

    def test_pure_function(self):
        q = protocol_joint_positions(50.0, OneJointProtocol(moving_joint="joint_3", zero_deg=60.0, sweep_deg=80.0), dtype=torch.float64)
        assert q.shape == (1, 6)
        assert math.degrees(q[0, 2].item()) == pytest.approx(110.0)
        with pytest.raises(ValueError, match=r"\[0, 80\] degrees, got 90"):
            protocol_joint_positions(90.0, OneJointProtocol(sweep_deg=80.0))

    def test_bad_protocols(self):
        with pytest.raises(ValueError, match="moving_joint must be one of"):
            OneJointProtocol(moving_joint="elbow")
        with pytest.raises(ValueError, match="leaves its limits"):
            JacoArm(protocol=OneJointProtocol(zero_deg=250.0))
