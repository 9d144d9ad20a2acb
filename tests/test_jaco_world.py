"""JacoSkinWorld: the framing of the camera (segmentation mask), the skin's contacts and taxel
activations (PyBullet's collision detection against our grid), ground truth, sensor rates, noise,
and the errors for bad inputs."""

from __future__ import annotations

import contextlib
import math
import signal
import time

import numpy as np
import pytest
import torch

from torchgf.robots.sleeve import Sleeve
from torchgf.robots.urdf import URDFError
from torchgf.sim.jaco.world import JacoSkinWorld, Observation

ANGLES = (0.0, 25.0, 50.0, 75.0, 100.0)


GRID_16 = dict(taxel_columns=2, target_radius=0.03)  # 8 x 2 taxels, each touchable from the camera's side


@pytest.fixture(scope="module")
def world():
    with JacoSkinWorld(**GRID_16) as world:
        yield world


@pytest.fixture(autouse=True)
def _clean_target(world):
    world.hide_target()
    yield


def _dilate(mask: torch.Tensor, pixels: int = 1) -> torch.Tensor:
    k = 2 * pixels + 1
    return torch.nn.functional.max_pool2d(mask[None, None].float(), k, 1, pixels)[0, 0].bool()


class TestCameraFraming:
    @pytest.mark.parametrize("angle", ANGLES)
    def test_whole_arm_in_view(self, world, angle):
        world.set_arm_angle(angle)
        arm = world.arm_silhouette()
        rows, columns = torch.nonzero(arm, as_tuple=True)
        assert rows.numel() > 500
        # nothing of the arm on the image border: it is all in view
        assert int(rows.min()) >= 2 and int(rows.max()) <= 117 and int(columns.min()) >= 2 and int(columns.max()) <= 157

    @pytest.mark.parametrize("angle", ANGLES)
    def test_skin_large_in_the_image(self, world, angle):
        """The sleeve (80 mm across, 320 mm long) is more than 10 px wide: its visible area over
        its projected length."""
        world.set_arm_angle(angle)
        skin = world.skin_silhouette()
        taxels = world.taxel_pixels().view(world.skin.rows, world.skin.columns, 2)
        # the first and last rows' centres are 280 mm apart: the sleeve's 320 mm scale by 320/280
        length_px = float((taxels[-1].mean(0) - taxels[0].mean(0)).norm()) * 320 / 280
        assert length_px > 38
        assert int(skin.sum()) / length_px > 10.0

    @pytest.mark.parametrize("angle", (0.0, 50.0, 100.0))
    def test_taxels_project_onto_the_skin_silhouette(self, world, angle):
        """Our kinematics (taxels, camera) against the renderer's segmentation mask: every taxel
        of the default grid (on the sleeve's two edges) lies on the skin's silhouette (1 px)."""
        world.set_arm_angle(angle)
        skin = _dilate(world.skin_silhouette(), 1)
        pixels = world.taxel_pixels().round().long()
        assert bool(skin[pixels[:, 1], pixels[:, 0]].all())
        arm = world.arm_silhouette()
        assert not bool(world.skin_silhouette()[~arm].any())

    def test_silhouettes_follow_the_arm(self, world):
        world.set_arm_angle(0.0)
        first = world.skin_silhouette().clone()
        world.set_arm_angle(100.0)
        assert (first & world.skin_silhouette()).sum() < 0.2 * first.sum()


class TestSkin:
    @pytest.mark.parametrize("angle", (10.0, 80.0))
    def test_default_grid_every_visible_taxel_is_its_own_maximum(self, angle):
        with JacoSkinWorld() as world:
            world.set_arm_angle(angle)
            visible = world.visible_taxels().nonzero().flatten().tolist()
            assert world.num_taxels == 96 and len(visible) == 48
            for taxel in visible:
                world.touch_taxel(taxel)
                reading = world.read_skin()
                assert int(reading.argmax()) == taxel and float(reading[taxel]) == pytest.approx(1.0, abs=1e-3)

    @pytest.mark.parametrize("angle", (10.0, 80.0))
    def test_touching_each_taxel_activates_it(self, world, angle):
        world.set_arm_angle(angle)
        for taxel in range(world.num_taxels):
            touch = world.touch_taxel(taxel)
            reading = world.read_skin()
            assert int(reading.argmax()) == taxel
            assert float(reading[taxel]) == pytest.approx(1.0, abs=1e-3)
            # the pressure spreads to the neighbours along the arm: exp(-(1 pitch / 0.5 pitch)^2 / 2)
            row, column = divmod(taxel, world.skin.columns)
            for neighbour_row in (row - 1, row + 1):
                if 0 <= neighbour_row < world.skin.rows:
                    assert float(reading[neighbour_row * world.skin.columns + column]) == pytest.approx(math.exp(-2), abs=0.01)
            assert float(reading.sum()) < 1.6
            assert int(world.target_silhouette().sum()) > 10  # the camera sees the target
            target = world.target_silhouette()
            x, y = touch.target_pixel.round().long().tolist()
            assert bool(target[y, x])

    def test_contact_anywhere_activates_the_nearest_taxel(self, world):
        """The target pressed at random points of the sleeve (placed from PyBullet's own skin-link
        pose, not from our kinematics): the most active taxel is the grid cell holding the point."""
        world.set_arm_angle(35.0)
        pose = world.link_pose("skin")
        rng = np.random.default_rng(2)
        radius, length = world.skin.radius, world.skin.length
        rows, columns = world.skin.rows, world.skin.columns
        for _ in range(30):
            s = rng.uniform(-length / 2 + 0.005, length / 2 - 0.005)
            phi = rng.uniform(-math.pi / 2, math.pi / 2)
            row = int((s + length / 2) // (length / rows))
            column = int((phi + math.pi) // (2 * math.pi / columns))
            local_normal = torch.tensor([math.sin(phi), math.cos(phi), 0.0], dtype=torch.float64)
            local_centre = torch.cat([(radius + world.target_radius - 0.002) * local_normal[:2], torch.tensor([s], dtype=torch.float64)])
            world.place_target(pose[:3, :3] @ local_centre + pose[:3, 3])
            reading = world.read_skin()
            assert int(reading.argmax()) == row * columns + column, (s, phi)

    def test_no_contact_no_activation(self, world):
        world.set_arm_angle(50.0)
        assert float(world.read_skin().abs().max()) == 0.0
        touch = world.touch_taxel(6)
        normal = world.taxel_normals()[6]
        world.place_target(touch.target_position + 0.01 * normal)  # 8 mm clear of the skin
        assert float(world.read_skin().abs().max()) == 0.0
        points, distances = world.skin_contacts()
        assert points.shape == (0, 3) and distances.shape == (0,)

    def test_light_touch_and_press(self, world):
        world.set_arm_angle(50.0)
        world.touch_taxel(3, depth=0.0)  # just touching: half the pressure
        assert float(world.read_skin()[3]) == pytest.approx(0.5, abs=0.01)
        _, distances = world.skin_contacts()
        assert float(distances[0]) == pytest.approx(0.0, abs=1e-4)  # PyBullet's exact cylinder

    def test_a_touch_on_the_arm_is_not_on_the_skin(self, world):
        world.set_arm_angle(50.0)
        shoulder = world.link_pose("link_2")  # the bare upper arm beside the shoulder, before the sleeve
        point = shoulder[:3, :3] @ torch.tensor([0.0, -0.02, 0.038 + world.target_radius - 0.002], dtype=torch.float64) + shoulder[:3, 3]
        world.place_target(point)
        assert float(world.read_skin().max()) == 0.0


class TestSkinModel:
    @pytest.mark.parametrize("kwargs, match", [({"rows": 0}, "rows must be an int >= 1"), ({"columns": 2.5}, "columns"),
                                               ({"radius": -0.1}, r"radius \(m\) must lie in \(0, inf\)"),
                                               ({"length": float("nan")}, "length")])
    def test_a_bad_sleeve_is_refused_by_name(self, kwargs, match):
        from torchgf.sim.jaco.skin import Skin

        with pytest.raises(ValueError, match=f"Sleeve {match}"):
            Sleeve(**kwargs)
        with pytest.raises(TypeError, match="sleeve must be a torchgf.robots.sleeve.Sleeve"):
            Skin(8, 12)  # the grid alone is not a sleeve

    def test_fast_reading_equals_the_tensor_formula(self):
        from torchgf.sim.jaco.skin import Skin, taxel_activations

        skin = Skin(Sleeve(rows=6, columns=4), spread_taxels=0.7)
        g = torch.Generator().manual_seed(0)
        for n in (0, 1, 3):
            s = (torch.rand(n, generator=g) - 0.5) * skin.length
            phi = (torch.rand(n, generator=g) * 2 - 1) * math.pi
            pressure = torch.rand(n, generator=g)
            expected = taxel_activations(s, phi, pressure, skin.taxel_s, skin.taxel_phi, radius=skin.radius,
                                         sigma_along=skin.sigma_along, sigma_around=skin.sigma_around)
            fast = skin.from_contacts(list(zip(s.tolist(), phi.tolist(), pressure.tolist())))
            torch.testing.assert_close(fast, expected)
            torch.testing.assert_close(skin.from_surface(s, phi, pressure), expected)

    def test_points_and_wrapping(self):
        from torchgf.sim.jaco.skin import Skin

        skin = Skin()
        # a press at the back seam (phi = pi) spreads to both sides of the seam alike
        points = torch.tensor([[0.0, -skin.radius, 0.0]])
        reading = skin(points, torch.ones(1)).view(skin.rows, skin.columns)
        torch.testing.assert_close(reading, reading.flip(1))
        assert float(reading.max()) == pytest.approx(math.exp(-1.0), rel=1e-5)  # half a pitch from the seam and between two rows: one sigma each way
        assert float(skin(torch.zeros(0, 3), torch.zeros(0)).abs().max()) == 0.0
        with pytest.raises(ValueError, match=r"pressure must have shape \(N,\) = \(1,\)"):
            skin(points, torch.ones(2))


class TestGroundTruth:
    def test_distance_to_skin(self, world):
        world.set_arm_angle(60.0)
        positions, normals = world.taxel_positions(), world.taxel_normals()
        offsets = torch.tensor([0.0, 0.01, 0.05, 0.2], dtype=torch.float64)
        for t in (0, 5, 15):
            points = positions[t] + offsets[:, None] * normals[t]
            result = world.distance_to_skin(points)
            torch.testing.assert_close(result.distance, offsets)
            torch.testing.assert_close(result.point, positions[t].expand(4, 3))
            torch.testing.assert_close(result.normal, normals[t].expand(4, 3))
            torch.testing.assert_close(result.pixel, world.camera.project(positions[t]).expand(4, 2))
        inside = world.distance_to_skin(positions[2] - 0.01 * normals[2])
        assert float(inside.distance) == pytest.approx(-0.01)

    def test_distance_against_pybullet(self, world):
        """Against PyBullet's closest points between a tiny sphere and the skin link."""
        import pybullet

        world.set_arm_angle(20.0)
        client = world.client
        probe = client.createMultiBody(0, client.createCollisionShape(pybullet.GEOM_SPHERE, radius=1e-4), -1, (0, 0, -5))
        rng = np.random.default_rng(1)
        centre = world.link_pose("skin")[:3, 3]
        checked = 0
        for _ in range(40):
            point = centre + torch.tensor(rng.uniform(-0.25, 0.25, 3), dtype=torch.float64)
            client.resetBasePositionAndOrientation(probe, point.tolist(), (0, 0, 0, 1))
            closest = client.getClosestPoints(probe, world.arm_id, 2.0, -1, world.skin_link)
            ours = world.distance_to_skin(point)
            if float(ours.distance) <= 0 or abs(float(ours.s)) >= world.skin.length / 2:
                continue  # inside, or beyond an end: PyBullet measures to a solid with end caps, the sleeve is a tube
            checked += 1
            assert float(ours.distance) == pytest.approx(closest[0][8] + 1e-4, abs=2e-4)
        client.removeBody(probe)
        assert checked >= 10

    def test_pixel_to_plane_round_trip(self, world):
        pixels = torch.tensor([[10.0, 10.0], [80.0, 59.0], [150.0, 110.0]], dtype=torch.float64)
        points = world.pixel_to_plane(pixels)
        point, normal = world.motion_plane
        torch.testing.assert_close((points - point) @ normal, torch.zeros(3, dtype=torch.float64), atol=1e-9, rtol=0)
        torch.testing.assert_close(world.camera.project(points), pixels)
        nearer = world.pixel_to_plane(pixels, offset=0.1)
        torch.testing.assert_close((nearer - point) @ normal, torch.full((3,), 0.1, dtype=torch.float64))

    def test_motion_plane_holds_the_upper_arm(self, world):
        point, normal = world.motion_plane
        for angle in ANGLES:
            world.set_arm_angle(angle)
            axis_points = torch.stack([world.link_pose("link_2")[:3, 3], world.link_pose("link_3")[:3, 3]])
            torch.testing.assert_close((axis_points - point) @ normal, torch.zeros(2, dtype=torch.float64), atol=1e-6, rtol=0)

    def test_target_pixel(self, world):
        world.place_target((0.1, -0.05, 0.6))
        target = world.target_silhouette()
        rows, columns = torch.nonzero(target, as_tuple=True)
        centroid = torch.stack([columns.double().mean(), rows.double().mean()])
        assert float((centroid - world.target_pixel()).norm()) < 0.5


class TestSensors:
    def test_observation(self, world):
        world.set_arm_angle(30.0)
        obs = world.observe()
        assert isinstance(obs, Observation)
        assert obs.rgb.shape == (120, 160, 3) and obs.rgb.dtype == torch.uint8
        assert obs.skin.shape == (16,) and obs.skin.dtype == torch.float32
        assert obs.joint_angle_deg == pytest.approx(30.0)
        torch.testing.assert_close(obs.joint_positions, world.joint_positions)
        assert world.arm_angle_deg == 30.0

    def test_rates_of_simulated_time(self):
        with JacoSkinWorld(camera_rate_hz=30.0, skin_rate_hz=40.0) as world:
            frames, skins = [], []
            for _ in range(120):  # one second in steps of 1/120 s
                obs = world.step(1 / 120)
                if obs.new_frame:
                    frames.append(obs.frame_time)
                if obs.new_skin:
                    skins.append(obs.skin_time)
                assert obs.frame_time <= obs.time + 1e-12 and obs.time - obs.frame_time < 1 / 30
            assert world.time == pytest.approx(1.0)
            np.testing.assert_allclose(frames, np.arange(31) / 30, atol=1e-9)  # t = 0, 1/30, ..., 1
            np.testing.assert_allclose(skins, np.arange(41) / 40, atol=1e-9)
            # a reading is held between ticks: the target moves, the frame waits for its tick
            world.touch_taxel(4)
            obs = world.step(1e-3)
            assert not obs.new_frame and not obs.new_skin and float(obs.skin.max()) == 0.0
            obs = world.step(1 / 30)
            assert obs.new_frame and obs.new_skin and int(obs.skin.argmax()) == 4

    def test_noise(self):
        config = dict(skin_noise_std=0.05, joint_noise_deg=0.5, seed=3)
        with JacoSkinWorld(**config) as noisy, JacoSkinWorld(**config) as twin:
            noisy.set_arm_angle(40.0)
            twin.set_arm_angle(40.0)
            skins = torch.stack([noisy.read_skin() for _ in range(50)])
            angles = torch.tensor([noisy.read_proprioception()[0] for _ in range(200)])
            assert float(skins.min()) >= 0.0 and float(skins.max()) <= 1.0
            assert 0.01 < float(skins.mean()) < 0.04  # clipped noise: E[max(0, N(0, 0.05))] = 0.02
            assert float(angles.std()) == pytest.approx(0.5, rel=0.2)
            assert float(angles.mean()) == pytest.approx(40.0, abs=0.15)
            torch.testing.assert_close(twin.read_skin(), skins[0])  # seeded: the same readings


class TestErrors:
    def test_out_of_range_angle(self, world):
        with pytest.raises(ValueError, match=r"angle_deg must be in \[0, 100\] degrees, got 120"):
            world.set_arm_angle(120.0)
        with pytest.raises(ValueError, match=r"got -5"):
            world.set_arm_angle(-5.0)

    def test_unknown_colour(self):
        with pytest.raises(ValueError, match=r"unknown colour 'purple'; known colours: \["):
            JacoSkinWorld(target_colour="purple")

    def test_bad_urdf(self, tmp_path):
        broken = tmp_path / "broken.urdf"
        broken.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'><parent link='a'/><child link='b'/></joint></robot>")
        with pytest.raises(URDFError, match=r"joint 'j' names a missing child link 'b'"):
            JacoSkinWorld(urdf=str(broken))

    def test_touch_errors(self, world):
        with pytest.raises(ValueError, match=r"index must be a taxel index in \[0, 15\], got 16"):
            world.touch_taxel(16)
        with pytest.raises(TypeError, match="index must be an integer"):
            world.touch_taxel(1.5)

    def test_back_taxels_cannot_be_touched_in_view(self):
        with JacoSkinWorld(taxel_rows=2, taxel_columns=4) as world:
            assert world.visible_taxels().tolist() == [False, True, True, False] * 2
            with pytest.raises(ValueError, match=r"taxel 0 is on the back of the sleeve.*visible taxels are \[1, 2, 5, 6\]"):
                world.touch_taxel(0)
            world.touch_taxel(5)
            assert int(world.read_skin().argmax()) == 5

    def test_options(self):
        with pytest.raises(TypeError, match="unexpected keyword argument 'colour'"):
            JacoSkinWorld(colour="red")
        with pytest.raises(ValueError, match=r"target_radius must lie in \(0, inf\), got 0.0"):
            JacoSkinWorld(target_radius=0.0)
        with pytest.raises(ValueError, match="dt must be a positive, finite number of seconds"):
            JacoSkinWorld().step(0.0)

    def test_closed_world(self):
        world = JacoSkinWorld()
        world.close()
        world.close()  # idempotent
        with pytest.raises(RuntimeError, match="the world is closed"):
            world.render()
        with pytest.raises(RuntimeError, match="the world is closed"):  # the ground truth it holds, too
            world.skin_silhouette()


@contextlib.contextmanager
def _within(seconds: float):
    """Fail (instead of hanging the suite) when the block runs longer than ``seconds``."""
    def expire(*_):
        raise TimeoutError(f"did not finish within {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


class TestNoHangs:
    """Rates and durations that spun forever (issue 15): refused by name, or done in O(1)."""

    @pytest.mark.parametrize("option, value, message", [
        ("camera_rate_hz", float("inf"), r"camera_rate_hz must be a finite number, got inf"),
        ("skin_rate_hz", 1e12, r"skin_rate_hz must lie in \(0, 10000\], got 1000000000000.0"),
        ("camera_rate_hz", 0.0, r"camera_rate_hz must lie in \(0, 10000\], got 0.0"),
        ("skin_noise_std", float("nan"), r"skin_noise_std must be a finite number, got nan"),
        ("joint_noise_deg", -1.0, r"joint_noise_deg must lie in \[0, inf\), got -1.0"),
        ("taxel_columns", 0, r"taxel_columns must be an int in \[1, 65536\], got 0"),
        ("skin", "felt", r"skin must be 'taxels' or 'eit', got 'felt'"),
    ])
    def test_bad_rates_and_settings_are_refused(self, option, value, message):
        with _within(20.0), pytest.raises(ValueError, match=message):
            JacoSkinWorld(**{option: value})

    def test_a_long_step_takes_one_tick_per_sensor(self):
        with _within(20.0), JacoSkinWorld() as world:
            obs = world.step(1e9)
            assert obs.new_frame and obs.new_skin and obs.time == 1e9
            assert obs.frame_time == pytest.approx(1e9, abs=1 / 30) and obs.skin_time == pytest.approx(1e9, abs=1 / 40)
            for dt in (float("inf"), float("nan"), -1.0, True):
                with pytest.raises(ValueError, match=r"dt must be a positive, finite number of seconds"):
                    world.step(dt)

    def test_gui_without_a_display_is_refused_at_once(self, monkeypatch):
        monkeypatch.delenv("DISPLAY", raising=False)
        monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
        start = time.monotonic()
        with _within(5.0), pytest.raises(RuntimeError, match="gui=True needs a display"):
            JacoSkinWorld(gui=True)
        assert time.monotonic() - start < 1.0


class TestTouchThreshold:
    """The touch threshold follows the skin's noise: no-contact readings cross it at the set rate."""

    @pytest.mark.parametrize("noise_std", [0.02, 0.05, 0.1])
    def test_false_touch_rate_against_sampled_noise(self, noise_std):
        from torchgf.sim.jaco.skin import noise_touch_threshold

        theta = noise_touch_threshold(noise_std, 96, 0.01)
        gen = torch.Generator().manual_seed(0)
        readings = (torch.randn(40_000, 96, generator=gen, dtype=torch.float64) * noise_std).clamp(0, 1)
        rate = float((readings.amax(1) > theta).double().mean())
        assert rate == pytest.approx(0.01, abs=0.002)  # binomial sd at n = 40000: 0.0005

    def test_false_touch_rate_of_the_skins_own_reading_path(self):
        """The world's no-contact reading (``Skin.read_contacts([])`` = ``add_noise`` of zeros: float32
        noise, clipped) crosses the default threshold at the analytic rate 1 - Phi(theta / std)^T
        = 1 %: 40 000 readings (fixed seed, drawn in one call) give 400 expected, binomial sd 19.9;
        the bound is 5 sd."""
        from torchgf.sim.jaco.skin import Skin

        skin = Skin(Sleeve(8, 12), noise_std=0.05, seed=3)
        assert torch.equal(skin.read_contacts([]), Skin(Sleeve(8, 12), noise_std=0.05, seed=3).add_noise(torch.zeros(96)))
        readings = skin.add_noise(torch.zeros(40_000, 96))
        count = int((readings.amax(1) > skin.touch_threshold()).sum())
        assert abs(count - 400) <= 100

    def test_noise_free_floor_and_touches_still_felt(self):
        with JacoSkinWorld(skin_noise_std=0.05, seed=1) as world:
            theta = world.skin.touch_threshold()
            assert theta > 0.05
            world.set_arm_angle(40.0)
            false = sum(float(world.read_skin().max()) > theta for _ in range(300))
            assert false <= 10  # expected 3 at 1 %
            for taxel in world.visible_taxels().nonzero().flatten().tolist()[::5]:
                world.touch_taxel(taxel)
                assert float(world.read_skin()[taxel]) > theta
        with JacoSkinWorld() as world:
            assert world.skin.touch_threshold() == 0.05
