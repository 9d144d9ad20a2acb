"""The Khepera (geometry from our URDF, kinematics, encoders, IR curve and noise) and its PyBullet
arena (ray-cast IR against known distances, illumination, light switching, exploration, odometry)."""

import math

import numpy as np
import pytest
import torch

from torchgf.robots.khepera import IR_CURVE_DISTANCES_M, IR_CURVE_READINGS, Khepera

# the sensor table of the facts file (mm, degrees)
SENSORS = [(12, 24.5, 85), (21, 18.5, 45), (27, 7.5, 0), (27, -7.5, 0), (21, -18.5, -45), (12, -24.5, -85),
           (-26, -9, 180), (-26, 9, 180)]


@pytest.fixture(scope="module")
def robot():
    return Khepera()


@pytest.fixture(scope="module")
def world():
    from torchgf.sim.khepera.world import KheperaWorld

    w = KheperaWorld(ir_noise_scale=0.0, wheel_slip_std=0.0, seed=0)
    yield w
    w.close()


class TestKhepera:
    def test_geometry_from_the_urdf(self, robot):
        assert robot.body_radius == pytest.approx(0.0275)
        assert robot.wheel_base == pytest.approx(0.053)
        assert robot.wheel_radius == pytest.approx(0.0076)
        assert robot.sensor_height == pytest.approx(0.0145)
        expected_xy = torch.tensor([[x / 1000, y / 1000] for x, y, _ in SENSORS])
        torch.testing.assert_close(robot.sensor_positions, expected_xy)
        facing = torch.tensor([math.radians(a) for _, _, a in SENSORS])
        # compare directions as unit vectors (180 degrees may come back as -180)
        torch.testing.assert_close(torch.cos(robot.sensor_directions), torch.cos(facing), atol=1e-6, rtol=0)
        torch.testing.assert_close(torch.sin(robot.sensor_directions), torch.sin(facing), atol=1e-6, rtol=0)
        assert robot.metres_per_pulse == pytest.approx(0.08e-3, rel=0.01)  # 0.08 mm per pulse

    def test_straight_line_and_turn_on_the_spot(self, robot):
        pose = torch.tensor([[0.1, -0.2, 0.5]], dtype=torch.float64)
        moved = robot(pose, torch.tensor([[0.05, 0.05]], dtype=torch.float64), 2.0)
        torch.testing.assert_close(moved, torch.tensor([[0.1 + 0.1 * math.cos(0.5), -0.2 + 0.1 * math.sin(0.5), 0.5]],
                                                       dtype=torch.float64))
        turned = robot(pose, torch.tensor([[-0.02, 0.02]], dtype=torch.float64), 0.5)
        torch.testing.assert_close(turned, torch.tensor([[0.1, -0.2, 0.5 + 2 * 0.02 * 0.5 / 0.053]], dtype=torch.float64))

    def test_arc_against_the_instantaneous_centre_of_rotation(self, robot):
        vl, vr, dt, th = 0.03, 0.07, 1.5, 0.3
        b = robot.wheel_base
        radius = b / 2 * (vr + vl) / (vr - vl)
        omega = (vr - vl) / b
        icc = np.array([-radius * math.sin(th), radius * math.cos(th)])  # from a start at the origin
        end = icc + radius * np.array([math.sin(th + omega * dt), -math.cos(th + omega * dt)])
        pose = robot(torch.tensor([[0.0, 0.0, th]], dtype=torch.float64), torch.tensor([[vl, vr]], dtype=torch.float64), dt)
        np.testing.assert_allclose(pose[0, :2].numpy(), end, atol=1e-12)
        assert pose[0, 2].item() == pytest.approx(th + omega * dt)

    def test_speed_is_clamped_and_checked(self, robot):
        fast = robot(torch.zeros(1, 3), torch.tensor([[5.0, 5.0]]), 1.0)
        assert fast[0, 0].item() == pytest.approx(robot.max_speed)
        with pytest.raises(ValueError, match="non-finite"):
            robot(torch.zeros(1, 3), torch.tensor([[float("nan"), 0.0]]), 1.0)
        with pytest.raises(ValueError, match="dt"):
            robot(torch.zeros(1, 3), torch.zeros(1, 2), 0.0)
        with pytest.raises(ValueError, match=r"\(B, 2\)"):
            robot(torch.zeros(1, 3), torch.zeros(1, 3), 0.1)

    def test_move_is_integrate_of_one_pose_bit_for_bit(self, robot):
        rng = np.random.default_rng(0)
        poses = rng.uniform(-1, 1, (300, 3)) * [0.4, 0.4, math.pi]
        travels = rng.uniform(-0.03, 0.03, (300, 2))
        travels[::3, 1] = travels[::3, 0] + rng.uniform(-1e-7, 1e-7, 100)  # turns below the sinc's series cut
        travels[1::7] = 0.0
        # integrate of one pose (a batch of 1): torch's vectorised atan2 of a long batch may differ in the last bit
        reference = [robot.integrate(torch.tensor([q], dtype=torch.float64), torch.tensor([t], dtype=torch.float64))[0].tolist()
                     for q, t in zip(poses.tolist(), travels.tolist())]
        assert [list(robot.move(tuple(q), tuple(t))) for q, t in zip(poses.tolist(), travels.tolist())] == reference

    def test_encoder_pulses_numpy_and_torch_agree(self, robot):
        rotations = np.random.default_rng(1).uniform(-50, 50, 200)
        assert robot.encoder_pulses(rotations).tolist() == robot.encoder_pulses(torch.from_numpy(rotations)).tolist()

    def test_encoders_count_600_pulses_per_turn(self, robot):
        pulses = robot.encoder_pulses(torch.tensor([2 * math.pi, 4 * math.pi - 1e-6, -2 * math.pi]))
        assert pulses.tolist() == [600.0, 1199.0, -600.0]
        moved = robot.odometry(torch.zeros(1, 3, dtype=torch.float64), torch.tensor([[600.0, 600.0]], dtype=torch.float64))
        assert moved[0, 0].item() == pytest.approx(2 * math.pi * robot.wheel_radius)

    def test_ir_response_curve(self, robot):
        d = torch.tensor(IR_CURVE_DISTANCES_M, dtype=torch.float64)
        torch.testing.assert_close(robot.ir_response(d), torch.tensor(IR_CURVE_READINGS, dtype=torch.float64))
        mid = robot.ir_response(torch.tensor([0.0075, 0.001, 0.0501, float("inf")], dtype=torch.float64))
        assert mid.tolist() == [pytest.approx((1000 + 450) / 2), 1023.0, 0.0, 0.0]
        with pytest.raises(ValueError, match="NaN"):
            robot.ir_response(torch.tensor([float("nan")]))

    def test_ir_response_against_a_naive_interpolation(self, robot, device, dtype):
        distances = np.concatenate([np.random.default_rng(2).uniform(0.0, 0.06, 200), [0.004, 0.05, np.inf]])
        xs, ys = IR_CURVE_DISTANCES_M, IR_CURVE_READINGS

        def naive(d):
            if d > robot.ir_range:
                return 0.0
            if d <= xs[0]:
                return 1023.0
            k = next(k for k in range(1, len(xs)) if d < xs[k] or k == len(xs) - 1)
            return ys[k - 1] + (ys[k] - ys[k - 1]) * (min(d, xs[-1]) - xs[k - 1]) / (xs[k] - xs[k - 1])

        got = robot.ir_response(torch.tensor(distances, dtype=dtype, device=device))
        assert got.device.type == torch.device(device).type and got.dtype == dtype
        np.testing.assert_allclose(got.cpu().double().numpy(), [naive(d) for d in distances], rtol=1e-5, atol=1e-3)

    def test_ir_noise_matches_its_torch_form(self, robot, dtype):
        # the arithmetic runs in numpy: the same numbers as the formula written in torch ops
        readings = torch.tensor(np.random.default_rng(3).uniform(0, 1023, 500), dtype=dtype)
        readings[::10] = 0.0
        got = robot.ir_noise(readings, torch.Generator().manual_seed(5), scale=0.7)
        gen = torch.Generator().manual_seed(5)
        amplitude = (0.25 - 0.05 * torch.log10(readings.clamp_min(1.0))) * 0.7
        u = torch.rand(readings.shape, generator=gen, dtype=dtype) * 2 - 1
        expected = (readings * (1 + amplitude * u)).round().clamp(0.0, 1023.0)
        assert got.dtype == dtype and torch.equal(got, expected)

    def test_ir_noise_is_kiks_relative_noise(self, robot):
        gen = torch.Generator().manual_seed(0)
        for level, amplitude in ((20.0, 0.25 - 0.05 * math.log10(20.0)), (1000.0, 0.10), (100.0, 0.15)):
            noisy = robot.ir_noise(torch.full((4000,), level), gen)
            rel = (noisy - level).abs().max().item() / level
            assert rel <= amplitude + 0.5 / level + 1e-9  # rounding to whole readings adds half a count
            assert rel >= 0.8 * amplitude  # the noise reaches close to its bound
        assert robot.ir_noise(torch.zeros(10), gen).abs().max() == 0  # no obstacle: a clean 0
        assert robot.ir_noise(torch.full((50,), 1020.0), gen).max() <= 1023  # 10 bits


class TestWorld:
    def test_ir_against_a_wall_at_a_known_distance(self, world, robot):
        gap = 0.012  # from the front sensors to the wall
        x = world.half - robot.sensor_positions[2, 0].item() - gap
        obs = world.reset([x, 0.0, 0.0])
        expected = robot.ir_response(torch.tensor([gap]))[0].item()
        assert obs.ir[2].item() == pytest.approx(expected, abs=1e-3)
        assert obs.ir[3].item() == pytest.approx(expected, abs=1e-3)
        assert obs.ir[6].item() == 0 and obs.ir[7].item() == 0  # nothing behind
        assert obs.obstacle_distance == pytest.approx(world.half - x - robot.body_radius)

    def test_batched_ir_rays_match_one_ray_at_a_time(self, world, robot):
        import pybullet

        rays = world.ir_rays
        offsets = np.linspace(-robot.ir_opening / 2, robot.ir_opening / 2, rays) if rays > 1 else [0.0]
        sensors = robot.sensor_positions.double().tolist()
        directions = robot.sensor_directions.double().tolist()
        hits = 0
        for pose in ([0.35, 0.0, 0.1], [-0.3, 0.33, 2.0], [0.17 - 0.08 - 0.04, -0.12, 0.0], [0.0, 0.0, 1.0]):
            x, y, th = pose
            expected = []
            for (px, py), facing in zip(sensors, directions):
                start = [x + math.cos(th) * px - math.sin(th) * py, y + math.sin(th) * px + math.cos(th) * py,
                         robot.sensor_height]
                nearest = math.inf
                for offset in offsets:
                    angle = th + facing + offset
                    end = [start[0] + robot.ir_range * math.cos(angle), start[1] + robot.ir_range * math.sin(angle),
                           start[2]]
                    hit = pybullet.rayTest(start, end, physicsClientId=world.client)[0]
                    if hit[0] >= 0:
                        nearest = min(nearest, hit[2] * robot.ir_range)
                expected.append(nearest)
            hits += sum(math.isfinite(e) for e in expected)
            np.testing.assert_allclose(world.ir_distances(pose), expected, rtol=0, atol=1e-9)
        assert hits >= 4  # the poses put walls and the object within reach

    def test_ir_sees_the_object(self, world, robot):
        ox, oy = world.object_center
        sx, _ = world.object_size
        x = ox - sx / 2 - robot.sensor_positions[2, 0].item() - 0.02
        obs = world.reset([x, oy, 0.0])
        assert obs.ir[2].item() == pytest.approx(robot.ir_response(torch.tensor([0.02]))[0].item(), abs=1e-3)

    def test_illumination(self, world):
        """The dark frame holds 5x fewer photons: its mean digital value is dark_illumination times
        the lit one (the sensor is linear with a fixed gain; 8-bit rounding and noise average out)."""
        world.reset([0.0, 0.1, 1.0])
        world.set_light(True)
        light = world.observe()
        world.set_light(False)
        dark = world.observe()
        world.set_light(True)
        assert light.image.shape == (world.image_height, world.image_width)
        assert 0 <= float(light.image.min()) and float(light.image.max()) <= 1
        assert float(dark.image.mean()) == pytest.approx(world.dark_illumination * float(light.image.mean()), abs=1 / 255)
        assert light.brightness == pytest.approx(float(light.image.mean()))
        # against the sensor's own mean response: gain 1 maps the irradiance to the digital value
        assert float(light.image.mean()) == pytest.approx(float(world.last_irradiance.mean()), abs=1 / 255)

    def test_light_switches_with_probability_p_l(self, world):
        world.reset([0.0, 0.0, 0.0])
        world.set_light(True)
        world.light_switch_probability = 1.0
        seen = [world.step(torch.zeros(2)).light_on for _ in range(4)]
        world.light_switch_probability = 0.0
        assert seen == [False, True, False, True]
        assert all(world.step(torch.zeros(2)).light_on for _ in range(5))

    def test_exploration_avoids_walls_and_odometry_follows(self, world):
        from torchgf.sim.khepera.world import RandomExploration

        obs = world.reset([-0.2, 0.2, 0.3])
        policy = RandomExploration(world.robot, seed=1)
        poses = []
        for _ in range(600):
            obs = world.step(policy(obs.ir))
            poses.append(obs.pose[:2].numpy())
            assert obs.obstacle_distance >= 0
        poses = np.array(poses)
        assert world.n_collisions == 0
        assert np.abs(poses).max() < world.half - world.robot.body_radius
        assert poses.std(axis=0).min() > 0.08  # it wanders over the arena
        # no slip: odometry differs from the truth by encoder quantisation only
        assert np.linalg.norm(world.odometry[:2] - world.pose[:2]) < 0.01

    def test_snapshots_turn_on_the_spot(self, world):
        world.reset([0.0, 0.1, 0.0])
        a = world.observe(heading_offset=math.pi / 2)
        a_irradiance = world.last_irradiance
        world.reset([0.0, 0.1, math.pi / 2])
        b = world.observe()
        torch.testing.assert_close(a_irradiance, world.last_irradiance)
        torch.testing.assert_close(a.pose, b.pose)

    def test_bad_input(self, world):
        with pytest.raises(ValueError, match="inside a wall or the object"):
            world.reset([world.object_center[0], world.object_center[1], 0.0])
        with pytest.raises(ValueError, match="two finite speeds"):
            world.step(torch.tensor([0.1, float("nan")]))
        with pytest.raises(ValueError, match="pose"):
            world.reset([0.0, 0.0])

    @pytest.mark.parametrize("setting, value", [
        ("wheel_slip_std", float("inf")), ("wheel_slip_std", -0.1), ("dark_illumination", float("nan")),
        ("light_switch_probability", 1.5), ("object_size", (-0.1, 0.1)), ("object_center", (float("nan"), 0.0)),
        ("horizontal_fov_deg", float("nan")), ("dt", float("inf")), ("ir_noise_scale", float("nan")), ("arena_size", 0.05),
        ("wall_height", 0.01), ("landmarks", -1), ("image_width", 4), ("seed", -1), ("scene_seed", 1.5)])
    def test_bad_construction_names_the_setting(self, setting, value):
        from torchgf.sim.khepera.world import KheperaWorld

        with pytest.raises(ValueError, match=setting):
            KheperaWorld(**{setting: value})

    def test_bad_scene_and_sensor(self):
        from torchgf.sim.camera import ImageSensor
        from torchgf.sim.khepera.world import KheperaWorld

        with pytest.raises(ValueError, match="inside the arena"):
            KheperaWorld(object_center=(0.39, 0.0))
        with pytest.raises(ValueError, match="scene"):
            KheperaWorld(scene="garden")
        with pytest.raises(ValueError, match="read_noise_electrons"):
            KheperaWorld(camera_sensor=ImageSensor(read_noise_electrons=float("nan")))
        with pytest.raises(TypeError, match="camera_sensor"):
            KheperaWorld(camera_sensor="ccd")


def _drive(world, steps, snapshot_every=0):
    from torchgf.sim.khepera.world import RandomExploration

    policy = RandomExploration(world.robot, seed=world.exploration_seed)
    obs = world.reset()
    out = [obs]
    for k in range(steps):
        obs = world.step(policy(obs.ir))
        out.append(obs)
        if snapshot_every and k % snapshot_every == 0:
            out.append(world.observe(heading_offset=1.0))
    return out


class TestStreams:
    def test_camera_noise_leaves_the_trajectory_identical(self):
        """Camera noise, IR noise, wheel slip, light and exploration draw from separate streams: a
        camera with another read noise and gain (a different number of draws per frame too) gives
        the same poses, odometry, IR readings and light states, only other images."""
        from torchgf.sim.camera import ImageSensor
        from torchgf.sim.khepera.world import KheperaWorld

        runs = []
        for sensor in (ImageSensor(), ImageSensor(read_noise_electrons=0.0, max_auto_gain=4.0)):
            with KheperaWorld(seed=3, camera_sensor=sensor, light_switch_probability=0.2) as world:
                runs.append(_drive(world, 60))
        a, b = runs
        for x, y in zip(a, b):
            torch.testing.assert_close(x.pose, y.pose, rtol=0, atol=0)
            torch.testing.assert_close(x.odometry, y.odometry, rtol=0, atol=0)
            torch.testing.assert_close(x.ir, y.ir, rtol=0, atol=0)
            assert x.light_on == y.light_on
        assert any(not torch.equal(x.image, y.image) for x, y in zip(a, b))
        assert len({x.light_on for x in a}) == 2  # the light did switch

    def test_stream_seeds_differ_and_are_reproducible(self):
        from torchgf.sim.khepera.world import STREAMS, stream_seeds

        s0 = stream_seeds(0)
        assert set(s0) == set(STREAMS) and len(set(s0.values())) == len(STREAMS)
        assert stream_seeds(0) == s0 and stream_seeds(1) != s0
        assert len(stream_seeds(2**80)) == len(STREAMS)  # seeds beyond 64 bits do not overflow


class TestScenes:
    def test_office_boards_are_plain_and_the_office_shows_above_them(self):
        """Facing a board a few cm away the camera sees a plain surface (the office arena's boards
        carry no texture); from mid-arena the office above the boards varies across the top rows,
        and no two of the four views along the axes are alike (the office has no symmetry)."""
        from torchgf.sim.khepera.world import KheperaWorld

        with KheperaWorld(seed=0) as world:
            x = world.half - world.robot.body_radius - 0.03
            near = world.render_grey([x, 0.1, 0.0]).astype(np.float64) / 65280
            assert near.std() < 0.01  # one plain grey
            # the body touching the board (0.2 mm, a pose the world allows): still the board, not
            # the office through it (a camera within the near plane of the board would clip it away)
            touching = world.half - world.robot.body_radius - 2e-4
            assert world.obstacle_distance([touching, 0.1]) >= 0
            close = world.render_grey([touching, 0.1, 0.0]).astype(np.float64) / 65280
            assert close.std() < 0.01 and abs(close.mean() - near.mean()) < 0.05
            views = [world.render_grey([0.0, 0.0, k * math.pi / 2]).astype(np.float64) / 65280 for k in range(4)]
        for view in views:
            assert view[:8].std() > 0.05
        for i in range(4):
            for j in range(i + 1, 4):
                assert np.abs(views[i] - views[j]).mean() > 0.02


class TestUrdfValidation:
    def _write(self, tmp_path, old, new):
        from torchgf.resources import urdf_path

        text = urdf_path("khepera.urdf").read_text()
        assert old in text
        path = tmp_path / "khepera.urdf"
        path.write_text(text.replace(old, new))
        return path

    def test_zero_wheel_radius_is_refused(self, tmp_path):
        path = self._write(tmp_path, '<cylinder radius="0.0076"', '<cylinder radius="0.0"')
        with pytest.raises(ValueError, match="wheel_radius"):
            Khepera(path)

    def test_negative_mass_is_refused(self, tmp_path):
        path = self._write(tmp_path, '<mass value="0.07"/>', '<mass value="-0.07"/>')
        with pytest.raises(ValueError, match="mass"):
            Khepera(path)

    def test_non_finite_speed_is_refused(self):
        with pytest.raises(ValueError, match="max_speed"):
            Khepera(max_speed=float("inf"))
