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
