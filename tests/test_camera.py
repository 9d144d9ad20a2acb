"""PinholeCamera: PyBullet's own view/projection matrices, projection against where the renderer
draws a point (segmentation mask), and the inverse mappings."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from torchgf.sim.camera import PinholeCamera, intrinsics_from_fov, look_at_extrinsic

POSITION, LOOK_AT = (-0.04, -1.25, 0.41), (-0.04, 0.0016, 0.41)


@pytest.fixture(scope="module")
def camera():
    return PinholeCamera(160, 120, 40.0, POSITION, LOOK_AT, dtype=torch.float64)


@pytest.fixture(scope="module")
def bullet():
    import pybullet
    from pybullet_utils import bullet_client

    client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
    yield client
    client.disconnect()


class TestMatrices:
    @pytest.mark.parametrize("size, fov", [((160, 120), 40.0), ((320, 200), 60.0), ((64, 48), 25.0)])
    def test_same_as_pybullet(self, bullet, size, fov):
        camera = PinholeCamera(*size, fov, (0.3, -1.0, 0.8), (0.0, 0.2, 0.4), (0, 0, 1), near=0.1, far=4.0)
        np.testing.assert_allclose(camera.view_matrix(), bullet.computeViewMatrix((0.3, -1.0, 0.8), (0.0, 0.2, 0.4), (0, 0, 1)), atol=1e-6)
        np.testing.assert_allclose(camera.projection_matrix(), bullet.computeProjectionMatrixFOV(fov, size[0] / size[1], 0.1, 4.0), atol=1e-6)

    def test_intrinsics(self, camera):
        focal = 120 / (2 * math.tan(math.radians(20)))
        assert camera.focal_px == pytest.approx(focal)
        assert camera.principal_point == (80.0, 59.0)  # the TinyRenderer's, measured
        assert intrinsics_from_fov(10, 10, 90, principal_point=(4.5, 4.5))[0, 2] == 4.5

    def test_extrinsic_is_a_rigid_transform(self):
        extrinsic = look_at_extrinsic((1.0, 2.0, 3.0), (0.0, 0.0, 0.0))
        rotation = extrinsic[:3, :3]
        torch.testing.assert_close(rotation @ rotation.T, torch.eye(3, dtype=torch.float64))
        assert torch.linalg.det(rotation).item() == pytest.approx(1.0)
        centre = extrinsic[:3, :3] @ torch.tensor([1.0, 2.0, 3.0], dtype=torch.float64) + extrinsic[:3, 3]
        torch.testing.assert_close(centre, torch.zeros(3, dtype=torch.float64))


class TestAgainstTheRenderer:
    def test_project_lands_where_the_renderer_draws(self, camera, bullet):
        """Small spheres at random points in front of the camera: the centroid of each one's pixels
        in PyBullet's segmentation mask is within 1 px of its projected centre."""
        import pybullet

        visual = bullet.createVisualShape(pybullet.GEOM_SPHERE, radius=0.012, rgbaColor=(1, 0, 0, 1))
        sphere = bullet.createMultiBody(0, -1, visual, basePosition=(0, 0, -10))
        rng = np.random.default_rng(0)
        errors = []
        for _ in range(25):
            point = [rng.uniform(-0.5, 0.42), rng.uniform(-0.4, 0.4), rng.uniform(0.08, 0.75)]
            bullet.resetBasePositionAndOrientation(sphere, point, (0, 0, 0, 1))
            _, _, _, _, mask = bullet.getCameraImage(160, 120, camera.view_matrix(), camera.projection_matrix(), shadow=0, renderer=pybullet.ER_TINY_RENDERER)
            rows, columns = np.nonzero(np.asarray(mask).reshape(120, 160) == sphere)
            assert rows.size >= 3
            projected = camera.project(torch.tensor(point, dtype=torch.float64)).numpy()
            errors.append(np.hypot(columns.mean() - projected[0], rows.mean() - projected[1]))
        bullet.removeBody(sphere)
        assert max(errors) < 1.0
        assert np.mean(errors) < 0.3

    def test_in_view(self, camera):
        points = torch.tensor([[-0.04, 0.0016, 0.41], [3.0, 0.0, 0.41], [0.0, -2.0, 0.41]], dtype=torch.float64)
        assert camera.in_view(points).tolist() == [True, False, False]


class TestInverse:
    def test_unproject_to_plane_inverts_project(self, camera):
        g = torch.Generator().manual_seed(1)
        pixels = torch.rand(50, 2, generator=g, dtype=torch.float64) * torch.tensor([159.0, 119.0], dtype=torch.float64)
        points = camera.unproject_to_plane(pixels, (0.0, 0.0016, 0.0), (0.0, -1.0, 0.0))
        torch.testing.assert_close(points[:, 1], torch.full((50,), 0.0016, dtype=torch.float64))
        torch.testing.assert_close(camera.project(points), pixels)

    def test_unproject_at_depth(self, camera):
        pixels = torch.tensor([[10.0, 20.0], [150.5, 100.25]], dtype=torch.float64)
        points = camera.unproject(pixels, torch.tensor([0.8, 2.0], dtype=torch.float64))
        torch.testing.assert_close(camera.depth(points), torch.tensor([0.8, 2.0], dtype=torch.float64))
        torch.testing.assert_close(camera.project(points), pixels)

    def test_batch_shapes(self, camera):
        assert camera.project(torch.zeros(4, 5, 3, dtype=torch.float64)).shape == (4, 5, 2)
        origin, directions = camera.rays(torch.zeros(7, 2, dtype=torch.float64))
        assert origin.shape == (3,) and directions.shape == (7, 2 + 1)

    def test_a_plane_behind_the_camera(self, camera):
        with pytest.raises(ValueError, match="behind the camera"):
            camera.unproject_to_plane(torch.tensor([[80.0, 60.0]], dtype=torch.float64), (0.0, -3.0, 0.0), (0.0, 1.0, 0.0))



class TestFieldPeaksOnPlane:
    """A field's sub-pixel peak back-projected to a plane, against known 3-D points."""

    @staticmethod
    def _points(n: int, seed: int) -> torch.Tensor:
        """``n`` random points in view, each on its own plane y = const facing the camera."""
        g = torch.Generator().manual_seed(seed)
        xz = torch.rand(n, 2, generator=g, dtype=torch.float64) * torch.tensor([0.6, 0.4], dtype=torch.float64)
        y = torch.rand(n, generator=g, dtype=torch.float64) * 0.2 - 0.1  # depths 1.15 .. 1.35 m
        return torch.stack([xz[:, 0] - 0.34, y, xz[:, 1] + 0.21], dim=1)

    def test_recovers_known_points(self, camera):
        """Project known points, put a Gaussian bump (sigma 2 px, the teaching field's) at each
        projection, back-project each field's peak to the point's plane: the points come back."""
        from torchgf.nn import GaussianField2d

        points = self._points(40, seed=3)
        pixels = camera.project(points)
        fields = GaussianField2d(120, 160, 2.0)(pixels)
        planes = torch.stack([torch.zeros(40, dtype=torch.float64), points[:, 1], torch.zeros(40, dtype=torch.float64)], 1)
        peaks = camera.field_peaks_on_plane(fields, planes, (0.0, -1.0, 0.0))
        torch.testing.assert_close(peaks.pixels, pixels, atol=1e-6, rtol=0)
        torch.testing.assert_close(peaks.points, points, atol=1e-8, rtol=0)
        whole = camera.field_peaks_on_plane(fields, planes, (0.0, -1.0, 0.0), method="none")  # the whole-pixel winner
        assert float((whole.points - points).norm(dim=1).max()) > 1e-3  # the refinement is what recovers them

    def test_one_pixel_of_error_is_one_footprint(self, camera):
        """A peak one pixel right of a point's projection lands one footprint (depth / focal) away,
        and two points one footprint apart at that depth project one pixel apart."""
        from torchgf.nn import GaussianField2d

        points = self._points(10, seed=4)
        depth = camera.depth(points)
        footprint = camera.pixel_footprint(depth)
        torch.testing.assert_close(footprint, depth * 2 * math.tan(math.radians(20)) / 120)
        shifted = camera.project(points) + torch.tensor([1.0, 0.0], dtype=torch.float64)
        peaks = camera.field_peaks_on_plane(GaussianField2d(120, 160, 2.0)(shifted), points, (0.0, -1.0, 0.0))
        torch.testing.assert_close((peaks.points - points).norm(dim=1), footprint, atol=1e-8, rtol=0)
        right = camera.extrinsic[0, :3]  # the image's x axis in the world (the planes face the camera)
        apart = camera.project(points + footprint[:, None] * right) - camera.project(points)
        torch.testing.assert_close(apart[:, 0], torch.ones(10, dtype=torch.float64), atol=1e-9, rtol=0)
        assert camera.pixel_footprint(1.25) == pytest.approx(1.25 * 2 * math.tan(math.radians(20)) / 120)

    def test_refusals(self, camera):
        fields = torch.zeros(4, 120, 160, dtype=torch.float64)
        with pytest.raises(ValueError, match=r"fields must have shape \(B, H=120, W=160\), got shape \(120, 160\)"):
            camera.field_peaks_on_plane(fields[0], (0.0, 0.0, 0.0), (0.0, -1.0, 0.0))
        with pytest.raises(ValueError, match=r"this camera's pixels\), got shape \(4, 60, 80\)"):
            camera.field_peaks_on_plane(fields[:, :60, :80], (0.0, 0.0, 0.0), (0.0, -1.0, 0.0))
        with pytest.raises(ValueError, match=r"plane_point must have shape \(3,\) or \(B=4, 3\) metres, got shape \(5, 3\)"):
            camera.field_peaks_on_plane(fields, torch.zeros(5, 3), (0.0, -1.0, 0.0))
        with pytest.raises(ValueError, match="fields holds non-finite values"):
            camera.field_peaks_on_plane(fields.clone().fill_(float("nan")), (0.0, 0.0, 0.0), (0.0, -1.0, 0.0))
        with pytest.raises(ValueError, match="depth must be > 0 metres"):
            camera.pixel_footprint(torch.tensor([1.0, -0.5], dtype=torch.float64))
        with pytest.raises(ValueError, match="depth"):
            camera.pixel_footprint(0.0)


class TestModule:
    def test_to_moves_the_buffers(self):
        camera = PinholeCamera(160, 120, 40.0, POSITION, LOOK_AT)
        assert camera.intrinsic.dtype == torch.float32
        camera.double()
        assert camera.extrinsic.dtype == torch.float64
        assert camera.project(torch.tensor([[0.0, 0.0, 0.41]], dtype=torch.float64)).dtype == torch.float64
        assert "fov_deg=40.0" in repr(camera)

    def test_errors(self):
        with pytest.raises(ValueError, match="look_at must differ from position"):
            PinholeCamera(160, 120, 40.0, (0, 0, 1), (0, 0, 1))
        with pytest.raises(ValueError, match="must not be parallel to the optical axis"):
            PinholeCamera(160, 120, 40.0, (0, 0, 1), (0, 0, 0), up=(0, 0, 1))
        with pytest.raises(ValueError, match=r"fov_deg must be in \(0, 180\) degrees, got 200"):
            PinholeCamera(160, 120, 200.0, POSITION, LOOK_AT)
        with pytest.raises(ValueError, match=r"position must be 3 numbers"):
            PinholeCamera(160, 120, 40.0, (0, 0), LOOK_AT)
        camera = PinholeCamera(160, 120, 40.0, POSITION, LOOK_AT)
        with pytest.raises(ValueError, match=r"points must have shape \(\.\.\., 3\), got shape \(4, 2\)"):
            camera.project(torch.zeros(4, 2))
        with pytest.raises(TypeError, match="points must be a floating-point tensor"):
            camera.project(torch.zeros(4, 3, dtype=torch.long))


class TestImageSensor:
    """The image sensor against the analytic moments of shot noise, read noise and quantisation."""

    def _moments(self, sensor, irradiance, illumination):
        from torchgf.sim.image_sensor import sensor_response

        gen = torch.Generator().manual_seed(0)
        img = sensor(torch.full((200, 200), irradiance, dtype=torch.float64), illumination, gen)
        return float(img.mean()), float(img.var())

    @pytest.mark.parametrize("irradiance, illumination", [(0.4, 1.0), (0.4, 0.2), (0.05, 1.0)])
    def test_mean_and_variance(self, irradiance, illumination):
        from torchgf.sim.image_sensor import ImageSensor

        sensor = ImageSensor()
        full, read = sensor.full_well_electrons, sensor.read_noise_electrons
        electrons = irradiance * illumination * full
        step = full / 255  # electrons per digital number at gain 1
        variance = (electrons + read**2 + step**2 / 12) / full**2
        mean, var = self._moments(sensor, irradiance, illumination)
        assert mean == pytest.approx(electrons / full, abs=0.5 / 255)
        assert var == pytest.approx(variance, rel=0.05)

    def test_full_well_saturates(self):
        from torchgf.sim.image_sensor import ImageSensor

        mean, _ = self._moments(ImageSensor(), 3.0, 1.0)
        assert mean > 0.995  # electrons clip at the full well, the ADC at full scale
        assert mean <= 1.0

    def test_automatic_gain_and_its_cap(self):
        from torchgf.sim.image_sensor import ImageSensor

        uncapped, _ = self._moments(ImageSensor(max_auto_gain=float("inf")), 0.4, 0.2)
        assert uncapped == pytest.approx(0.4, abs=1 / 255)  # the old gain control: dark looks lit
        capped, _ = self._moments(ImageSensor(max_auto_gain=2.0), 0.4, 0.2)
        assert capped == pytest.approx(2.0 * 0.4 * 0.2, abs=1 / 255)
        fixed, _ = self._moments(ImageSensor(gain=1.5), 0.4, 0.2)
        assert fixed == pytest.approx(1.5 * 0.4 * 0.2, abs=1 / 255)

    def test_pixel_snr_against_the_analytic_value(self):
        from torchgf.sim.image_sensor import ImageSensor

        sensor = ImageSensor()
        for illumination in (1.0, 0.2):
            electrons = 0.4 * illumination * sensor.full_well_electrons
            analytic = electrons / math.sqrt(electrons + sensor.read_noise_electrons**2
                                             + (sensor.full_well_electrons / 255) ** 2 / 12)
            snr = sensor.pixel_snr(torch.full((120, 160), 0.4), illumination, torch.Generator().manual_seed(1))
            assert snr == pytest.approx(analytic, rel=0.05)

    def test_pixel_snr_of_the_capped_automatic_gain_against_a_hand_computation(self):
        """The light-sweep setting ``max_auto_gain=8`` (18 dB): at 50 % light the gain (2) is below
        the cap, at 5 % it is capped (8, not 20): the image mean is ``min(target, cap * N / FW)``,
        and the SNR is the electrons' over shot, read and the quantisation step at that gain."""
        from torchgf.sim.image_sensor import ImageSensor

        full, read, target, cap, a = 20_000.0, 30.0, 0.4, 8.0, 0.4
        sensor = ImageSensor(full_well_electrons=full, read_noise_electrons=read, max_auto_gain=cap,
                             auto_gain_target=target)
        for illumination, gain in ((0.5, 2.0), (0.05, 8.0)):  # 0.4 / (0.4 * 0.5) = 2; 0.4 / 0.02 = 20 -> 8
            electrons = a * illumination * full  # 4000 e-, 400 e-
            step = full / (255 * gain)  # electrons per digital number
            hand = electrons / math.sqrt(electrons + read**2 + step**2 / 12)  # 62.9, 11.1
            snr = sensor.pixel_snr(torch.full((120, 160), a), illumination, torch.Generator().manual_seed(3))
            assert snr == pytest.approx(hand, rel=0.05)
            mean, _ = self._moments(sensor, a, illumination)
            assert mean == pytest.approx(gain * electrons / full, abs=1 / 255)

    def test_same_stream_same_image(self):
        from torchgf.sim.image_sensor import ImageSensor

        x = torch.rand(48, 64, generator=torch.Generator().manual_seed(2))
        a = ImageSensor()(x, 0.2, torch.Generator().manual_seed(5))
        b = ImageSensor()(x, 0.2, torch.Generator().manual_seed(5))
        assert torch.equal(a, b) and not torch.equal(a, ImageSensor()(x, 0.2, torch.Generator().manual_seed(6)))
        assert torch.equal(a, (a * 255).round() / 255)  # 8-bit digital numbers

    def test_runs_on_every_device(self, device, dtype):
        from torchgf.sim.camera import ImageSensor  # re-exported beside the pinhole camera

        img = ImageSensor()(torch.full((2, 48, 64), 0.4, device=device, dtype=dtype), 0.2)
        assert img.shape == (2, 48, 64) and img.dtype == dtype and img.device.type == torch.device(device).type

    @pytest.mark.parametrize("setting, value", [
        ("full_well_electrons", float("nan")), ("full_well_electrons", 0.5), ("read_noise_electrons", -1.0),
        ("read_noise_electrons", float("inf")), ("gain", 0.0), ("max_auto_gain", 0.5),
        ("max_auto_gain", float("nan")), ("auto_gain_target", 1.5), ("bits", 0), ("bits", 8.5)])
    def test_bad_settings_name_themselves(self, setting, value):
        from torchgf.sim.image_sensor import ImageSensor

        with pytest.raises(ValueError, match=setting):
            ImageSensor(**{setting: value})

    def test_bad_input(self):
        from torchgf.sim.image_sensor import ImageSensor

        with pytest.raises(ValueError, match="irradiance"):
            ImageSensor()(torch.ones(5))
        with pytest.raises(TypeError, match="irradiance"):
            ImageSensor()(torch.ones(4, 4, dtype=torch.int64))
