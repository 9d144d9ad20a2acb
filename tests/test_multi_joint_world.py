"""The three-joint planar JACO (robots/jaco_planar.py) and its world (sim/jaco/multi_joint_world.py),
against independent references: the DH table, PyBullet's own kinematics and collision
detection, the renderer's segmentation mask and the camera's projection."""

from __future__ import annotations

import math

import pytest
import torch

from torchgf.robots.jaco import dh_forward_kinematics
from torchgf.robots.jaco_planar import PLANAR_JOINT_RANGES_DEG, PlanarJacoArm, planar_joint_positions, wrist_out_of_plane_mm
from torchgf.vision.color import locate_target_in_window

pytest.importorskip("pybullet")


@pytest.fixture(scope="module")
def world():
    from torchgf.sim.jaco.multi_joint_world import MultiJointWorld

    with MultiJointWorld() as w:
        yield w


def random_angles(n: int, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    low = torch.tensor([r[0] for r in PLANAR_JOINT_RANGES_DEG], dtype=torch.float64)
    high = torch.tensor([r[1] for r in PLANAR_JOINT_RANGES_DEG], dtype=torch.float64)
    return low + torch.rand(n, 3, generator=g, dtype=torch.float64) * (high - low)


class TestPlanarArm:
    def test_end_effector_matches_the_dh_table(self, world):
        angles = random_angles(32)
        frames = world.arm.frames(angles)
        dh = dh_forward_kinematics(planar_joint_positions(angles))[:, 6]
        # the DH table rounds the wrist links to 0.0741 m (the URDF's offsets: 0.07406 m)
        torch.testing.assert_close(frames["end_effector"][:, :3, 3], dh[:, :3, 3], rtol=0, atol=2e-4)
        torch.testing.assert_close(frames["end_effector"][:, :3, :3], dh[:, :3, :3], rtol=0, atol=2e-3)

    def test_part_frames_match_pybullet(self, world):
        client = world.client
        for angles in random_angles(5, seed=1):
            world.set_pose(angles)
            for name, link in world.part_links.items():
                state = client.getLinkState(world.arm_id, link, computeForwardKinematics=True)
                rotation = torch.tensor(client.getMatrixFromQuaternion(state[5]), dtype=torch.float64).reshape(3, 3)
                pose = world.part_pose(name)
                torch.testing.assert_close(pose[:3, 3], torch.tensor(state[4], dtype=torch.float64), rtol=0, atol=1e-6)
                torch.testing.assert_close(pose[:3, :3], rotation, rtol=0, atol=1e-6)

    def test_upper_arm_is_the_urdf_skin_link(self, world):
        angles = random_angles(4, seed=2)
        torch.testing.assert_close(world.arm.part_poses(angles)["upper_arm"], world.arm.arm.skin_pose(world.arm.joint_positions(angles)),
                                   rtol=0, atol=1e-7)

    def test_shoulder_and_elbow_stay_in_the_plane_and_the_wrist_leaves_it_little(self, world):
        angles = random_angles(64, seed=3)
        angles[:, 2] = 0.0
        frames = world.arm.frames(angles)
        normal, point = world.plane_normal, world.plane_point
        for name in ("upper_arm", "forearm"):  # the sleeves' axes lie in one plane parallel to the motion plane
            offset = (frames[name][:, :3, 3] - point) @ normal
            assert float(offset.max() - offset.min()) < 1e-7
        hand, tip = wrist_out_of_plane_mm(world.arm, torch.linspace(-45, 45, 7, dtype=torch.float64))
        assert float(hand.max()) < 20.0 and float(tip.max()) < 30.0  # stated in the module's docstring
        assert float(tip[3]) == 0.0

    def test_taxels_lie_on_their_parts_surfaces(self, world):
        angles = random_angles(6, seed=4)
        positions, normals = world.arm.taxels(angles)
        poses = world.arm.part_poses(angles)
        for name, sl in world.parts.items():
            spec = world.arm.part_specs[name]
            local = torch.einsum("bij,bti->btj", poses[name][:, :3, :3], positions[:, sl] - poses[name][:, None, :3, 3])
            torch.testing.assert_close(local[..., :2].norm(dim=-1), torch.full(local.shape[:2], spec.radius, dtype=torch.float64))
            assert float(local[..., 2].abs().max()) < spec.length / 2
            radial = torch.einsum("bij,bti->btj", poses[name][:, :3, :3], normals[:, sl])
            torch.testing.assert_close(radial[..., :2] * spec.radius, local[..., :2])

    def test_the_arm_stays_in_view_and_off_the_floor(self, world):
        angles = random_angles(200, seed=5)
        positions, _ = world.arm.taxels(angles)
        assert float(positions[..., 2].min()) > 0.2  # m above the floor
        pixels = world.camera.project(positions)
        assert bool(((pixels[..., 0] > 4) & (pixels[..., 0] < world.width - 5) & (pixels[..., 1] > 4) & (pixels[..., 1] < world.height - 5)).all())

    def test_bad_grid_is_refused(self):
        with pytest.raises(ValueError, match="hand_taxels"):
            PlanarJacoArm(hand_taxels=(0, 4))


class TestMultiJointWorld:
    def test_interface(self, world):
        assert world.joint_names == ("joint_2", "joint_3", "joint_5")
        assert list(world.parts) == ["upper_arm", "forearm", "hand"]
        assert world.parts["hand"].stop == world.n_taxels and (world.height, world.width) == (120, 160)

    def test_pose_out_of_range_is_refused(self, world):
        with pytest.raises(ValueError, match=r"angles_deg\[1\] \(joint_3\)"):
            world.set_pose(torch.tensor([50.0, 150.0, 0.0]))
        with pytest.raises(ValueError, match="angles_deg must be finite"):
            world.set_pose(torch.tensor([50.0, math.nan, 0.0]))

    def test_vision_in_a_window_is_the_full_frames(self, world):
        """target_window renders a window around the target: vision in it finds the same position
        as locate_target on the whole frame (touches of every part, targets off the arm and at the
        view's edge; the sub-pixel centroid sums the window's pixels from another origin, so to
        float rounding), and no frame without the target holds its colour (so nothing outside the
        window could win)."""
        from torchgf.vision.color import locate_target, locate_target_in_window

        g = torch.Generator().manual_seed(11)
        for k in range(12):
            world.set_pose(world.random_pose(g))
            if k % 3 == 2:  # the target off the arm: 5 cm in front of the plane, anywhere near the view
                pixel = torch.rand(1, 2, generator=g, dtype=torch.float64) * torch.tensor([world.width + 8.0, world.height + 8.0]) - 4.0
                world.place_target(world.camera.unproject_to_plane(pixel, world.plane_point + 0.05 * world.plane_normal, world.plane_normal)[0])
            else:
                world.touch_event(["upper_arm", "forearm", "hand"][k % 3], g)
            full = locate_target(world.render(), world.target_colour)
            px, seen = locate_target_in_window(*world.target_window(), world.target_colour)
            assert seen == bool(full.found[0])
            if seen:
                torch.testing.assert_close(px, full.coords[0].float(), rtol=0.0, atol=1e-4)
        world.hide_target()
        for _ in range(3):
            world.set_pose(world.random_pose(g))
            assert not bool(locate_target(world.render(), world.target_colour).found[0])

    @pytest.mark.parametrize("part", ["upper_arm", "forearm", "hand"])
    def test_touch_event_lands_on_the_asked_part(self, world, part):
        g = torch.Generator().manual_seed(7)
        for _ in range(3):
            world.set_pose(world.random_pose(g))
            event = world.touch_event(part, g)
            sl = world.parts[part]
            assert sl.start <= event.taxel < sl.stop
            assert sl.start <= int(event.touch.argmax()) < sl.stop and float(event.touch.max()) > 0.5
            assert float(torch.cat([event.touch[:sl.start], event.touch[sl.stop:]]).abs().sum()) == 0.0
            # PyBullet's collision detection: of the skin links, the target touches this part's only
            # (pressing 2 mm into a sleeve it may also meet the link's tube under it)
            touching = {c[4] for c in world.client.getClosestPoints(world.target_id, world.arm_id, 1e-3)}
            assert touching & set(world.part_links.values()) == {world.part_links[part]}
            px, seen = locate_target_in_window(event.window, event.window_origin, world.target_colour)  # vision is the caller's
            assert seen and float((px - event.true_px).norm()) < 2.0
            assert abs(world.target_distance_to_skin(part) - (world.target_radius - world.config["touch_depth"])) < 1e-7
            # the contact is seen on the part's true silhouette
            x, y = event.true_px.round().long().tolist()
            assert bool(world.true_silhouette(part)[y - 3:y + 4, x - 3:x + 4].any())
        world.hide_target()

    def test_silhouettes_of_parts_are_disjoint_and_inside_the_arm(self, world):
        world.set_pose(torch.tensor([60.0, 80.0, 20.0]))
        masks = {p: world.true_silhouette(p) for p in world.parts}
        assert all(int(m.sum()) > 30 for m in masks.values())
        assert not bool((masks["upper_arm"] & masks["forearm"]).any())
        assert bool((world.true_silhouette() == (masks["upper_arm"] | masks["forearm"] | masks["hand"])).all())
        assert bool((world.true_silhouette() <= world.arm_silhouette()).all())
        # the projected taxels of the camera-facing side fall on their part's silhouette
        positions, _ = world.taxels()
        for part in world.parts:
            px = world.camera.project(positions[world.touchable_taxels(part)]).round().long()
            assert bool(masks[part][px[:, 1].clamp(0, 119), px[:, 0].clamp(0, 159)].float().mean() > 0.8)

    def test_distance_to_skin_against_a_naive_search(self, world):
        world.set_pose(torch.tensor([40.0, 70.0, -30.0]))
        g = torch.Generator().manual_seed(3)
        points = world.plane_point + torch.randn(20, 3, generator=g, dtype=torch.float64) * 0.3
        distance, nearest = world.nearest_skin_point(points)
        # naive: the distance to a dense sampling of every sleeve's surface
        samples = []
        for name in world.parts:
            spec, pose = world.arm.part_specs[name], world.part_pose(name)
            s, phi = torch.meshgrid(torch.linspace(-spec.length / 2, spec.length / 2, 200, dtype=torch.float64),
                                    torch.linspace(-math.pi, math.pi, 400, dtype=torch.float64), indexing="ij")
            local = torch.stack([spec.radius * phi.sin(), spec.radius * phi.cos(), s], -1).reshape(-1, 3)
            samples.append(local @ pose[:3, :3].T + pose[:3, 3])
        naive = torch.cdist(points, torch.cat(samples)).amin(1)
        outside = distance > 0
        torch.testing.assert_close(distance[outside], naive[outside], rtol=0, atol=2e-3)
        torch.testing.assert_close((points - nearest).norm(dim=1), distance.abs(), rtol=0, atol=1e-7)


    def test_image_speed_of_each_part_against_the_rotation_about_joint_2(self, world):
        """Under joint_2 alone every taxel turns about joint_2's axis, which is the camera's optical
        direction (the arm's plane faces the camera), so its image speed is its distance from the
        axis in rad per degree times focal / depth: the pinhole's small-motion formula."""
        speed = world.image_px_per_deg(n_poses=40, seed=3)
        g = torch.Generator().manual_seed(3)
        poses = torch.stack([world.random_pose(g) for _ in range(40)])
        positions = world.arm.taxels(poses)[0]
        shoulder = world.arm.arm.link_pose(world.arm.joint_positions(poses), "link_2")[:, None, :3, 3]
        axis = world.plane_normal
        radial = positions - shoulder - ((positions - shoulder) @ axis)[..., None] * axis
        reference = radial.norm(dim=-1) * math.pi / 180 * world.camera.focal_px / world.camera.depth(positions)
        for name, sl in world.parts.items():
            assert float(speed[name][0]) == pytest.approx(float(reference[:, sl].median()), rel=0.03)
        assert float(speed["upper_arm"][1]) == 0.0 and float(speed["upper_arm"][2]) == 0.0 and float(speed["forearm"][2]) == 0.0
        assert float(speed["forearm"][1]) > 0.0 and float(speed["hand"][1]) > float(speed["hand"][2]) > 0.0


class TestTool:
    def test_tool_touch_drives_the_grip_taxel_and_is_seen_on_the_stick(self, world):
        g = torch.Generator().manual_seed(11)
        world.set_pose(torch.tensor([50.0, 60.0, 10.0]))
        world.attach_tool(0.2)
        try:
            grip, tip = world.tool_axis()
            torch.testing.assert_close((tip - grip).norm(), torch.tensor(0.2, dtype=torch.float64))
            stick = world.tool_silhouette()
            assert int(stick.sum()) > 20  # drawn in the image
            grip_px, tip_px = world.tool_axis_px()
            for _ in range(3):
                event = world.tool_touch_event(g)
                assert event.part == "tool" and event.taxel == world.grip_taxel
                assert int(event.touch.argmax()) == world.grip_taxel and float(event.touch.max()) > 0.5
                assert world.parts["hand"].start <= world.grip_taxel < world.parts["hand"].stop
                # PyBullet: the target touches the stick, not the skin
                assert world.client.getClosestPoints(world.target_id, world.tool_id, 1e-3)
                assert not world.client.getClosestPoints(world.target_id, world.arm_id, 1e-3)
                px, seen = locate_target_in_window(event.window, event.window_origin, world.target_colour)
                assert seen
                # vision sees it on the stick's axis in the image, between grip and tip
                d = tip_px - grip_px
                t = float((px.double() - grip_px) @ d / (d @ d))
                off = float(((px.double() - grip_px) - t * d).norm())
                assert -0.1 <= t <= 1.1 and off < 3.0
            # the tool moves with the hand
            world.set_pose(torch.tensor([80.0, 90.0, -20.0]))
            new_grip, _ = world.tool_axis()
            torch.testing.assert_close(new_grip, world.arm.frames(world.angles_deg[None])["end_effector"][0, :3, 3])
        finally:
            world.detach_tool()
            world.hide_target()
        assert not bool(world.tool_silhouette().any())
        with pytest.raises(RuntimeError, match="attach_tool"):
            world.tool_axis()

    def test_tool_colour_must_differ_from_the_target(self):
        from torchgf.sim.jaco.multi_joint_world import MultiJointWorld

        with pytest.raises(ValueError, match="tool_colour"):
            MultiJointWorld(tool_colour="red")
