"""A pinhole camera consistent with PyBullet's renderer: intrinsics, extrinsics, projection.

Conventions. World points are in metres. The camera frame is OpenCV's: x to the right of the
image, y down, z along the optical axis (forward). Pixel coordinates are (x, y) = (column, row)
in pixel *index* units: the centre of the top-left pixel is (0, 0), of the bottom-right one
(W - 1, H - 1), the same convention as :func:`torchgf.functional.winner_take_all`'s coordinates.

The principal point is where PyBullet's TinyRenderer puts the optical axis, measured (the
centroid of a rendered sphere against its projected centre, at 64 x 48 .. 320 x 240): column
``W / 2`` and row ``H / 2 - 1``, not the image centre ``((W - 1) / 2, (H - 1) / 2)``: the renderer
samples pixels at integer positions of its bottom-up raster, then flips the rows. Pass
``principal_point`` for another renderer.
PyBullet's renderer takes OpenGL matrices (the camera looks along its -z, column-major lists of 16);
:meth:`PinholeCamera.view_matrix` and :meth:`PinholeCamera.projection_matrix` give exactly the
matrices ``pybullet.computeViewMatrix`` and ``computeProjectionMatrixFOV`` would, so a point
projected by :meth:`PinholeCamera.project` lands on the pixel where ``getCameraImage`` draws it.

The pure functions come first; :class:`PinholeCamera` holds the matrices as buffers.
The image sensor behind the lens (shot noise, read noise, full well, gain, quantisation) is
:mod:`torchgf.sim.image_sensor`; its names are re-exported here.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import torch
from torch import Tensor, nn

from torchgf._checks import check_finite, check_floating, check_tensor


def _as_vector3(value: Sequence[float] | Tensor, name: str) -> Tensor:
    v = torch.as_tensor(value, dtype=torch.float64).flatten()
    if v.numel() != 3:
        raise ValueError(f"{name} must be 3 numbers (x, y, z) in metres, got {value!r}")
    if not bool(torch.isfinite(v).all()):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def look_at_extrinsic(position: Sequence[float], look_at: Sequence[float], up: Sequence[float] = (0.0, 0.0, 1.0)) -> Tensor:
    """The world -> camera transform of a camera at ``position`` looking at ``look_at``.

    Args:
        position: ``(3,)`` the optical centre, metres (world frame).
        look_at: ``(3,)`` a point on the optical axis, metres.
        up: ``(3,)`` a direction that appears upward in the image (not parallel to the axis).

    Returns:
        ``(4, 4)`` float64 ``T`` with ``p_camera = T @ [p_world, 1]`` in the OpenCV camera frame
        (x right, y down, z forward).
    """
    eye = _as_vector3(position, "position")
    target = _as_vector3(look_at, "look_at")
    up_v = _as_vector3(up, "up")
    forward = target - eye
    if float(forward.norm()) < 1e-9:
        raise ValueError(f"look_at must differ from position, got both {eye.tolist()}")
    forward = forward / forward.norm()
    right = torch.linalg.cross(forward, up_v)
    if float(right.norm()) < 1e-9:
        raise ValueError(f"up {up_v.tolist()} must not be parallel to the optical axis {forward.tolist()}")
    right = right / right.norm()
    down = torch.linalg.cross(forward, right)
    rotation = torch.stack([right, down, forward])  # rows: camera axes in world coordinates
    extrinsic = torch.eye(4, dtype=torch.float64)
    extrinsic[:3, :3] = rotation
    extrinsic[:3, 3] = -rotation @ eye
    return extrinsic


def intrinsics_from_fov(width: int, height: int, fov_deg: float, principal_point: tuple[float, float] | None = None) -> Tensor:
    """The ``(3, 3)`` intrinsic matrix of a ``width x height`` image with vertical field of view
    ``fov_deg`` (degrees) and square pixels, in pixel-index coordinates, as PyBullet's
    ``computeProjectionMatrixFOV`` with ``aspect = W / H``. float64.

    ``principal_point`` (x, y) px defaults to PyBullet's TinyRenderer, ``(W / 2, H / 2 - 1)``
    (see the module's docstring)."""
    if width < 1 or height < 1:
        raise ValueError(f"width and height must be >= 1 pixel, got {width} x {height}")
    if not 0.0 < fov_deg < 180.0:
        raise ValueError(f"fov_deg must be in (0, 180) degrees, got {fov_deg}")
    focal = height / (2.0 * math.tan(math.radians(fov_deg) / 2.0))
    cx, cy = (width / 2.0, height / 2.0 - 1.0) if principal_point is None else (float(principal_point[0]), float(principal_point[1]))
    return torch.tensor([[focal, 0.0, cx], [0.0, focal, cy], [0.0, 0.0, 1.0]], dtype=torch.float64)


def project_points(points: Tensor, intrinsic: Tensor, extrinsic: Tensor) -> Tensor:
    """Project world points to pixels.

    Args:
        points: ``(..., 3)`` world points, metres (floating point).
        intrinsic: ``(3, 3)``; extrinsic: ``(4, 4)`` world -> camera (OpenCV frame).

    Returns:
        ``(..., 2)`` pixel coordinates (x = column, y = row). Points behind the camera give
        meaningless values; test :func:`camera_depth` ``> 0`` where that can happen.
    """
    check_tensor(points, "points", last=3, dims="(..., 3)")
    check_floating(points, "points")
    cam = points @ extrinsic[:3, :3].T.to(points) + extrinsic[:3, 3].to(points)
    k = intrinsic.to(points)
    x = k[0, 0] * cam[..., 0] / cam[..., 2] + k[0, 2]
    y = k[1, 1] * cam[..., 1] / cam[..., 2] + k[1, 2]
    return torch.stack([x, y], dim=-1)


def camera_depth(points: Tensor, extrinsic: Tensor) -> Tensor:
    """The depth of world points along the optical axis, metres: ``(..., 3) -> (...,)``."""
    check_tensor(points, "points", last=3, dims="(..., 3)")
    check_floating(points, "points")
    return points @ extrinsic[2, :3].to(points) + extrinsic[2, 3].to(points)


def pixel_rays(pixels: Tensor, intrinsic: Tensor, extrinsic: Tensor) -> tuple[Tensor, Tensor]:
    """The viewing ray of each pixel: ``pixels (..., 2)`` (x, y) px -> ``(origin (3,), directions
    (..., 3))`` in the world frame, the directions of unit length."""
    check_tensor(pixels, "pixels", last=2, dims="(..., 2)")
    check_floating(pixels, "pixels")
    k = intrinsic.to(pixels)
    rotation = extrinsic[:3, :3].to(pixels)
    cam = torch.stack(
        [(pixels[..., 0] - k[0, 2]) / k[0, 0], (pixels[..., 1] - k[1, 2]) / k[1, 1], torch.ones_like(pixels[..., 0])], dim=-1
    )
    directions = cam @ rotation  # R^T applied to each row vector
    directions = directions / directions.norm(dim=-1, keepdim=True)
    origin = -rotation.T @ extrinsic[:3, 3].to(pixels)
    return origin, directions


def unproject_to_plane(pixels: Tensor, intrinsic: Tensor, extrinsic: Tensor, plane_point: Tensor, plane_normal: Tensor) -> Tensor:
    """The world point seen at each pixel on a plane: the intersection of the pixel's ray with the
    plane through ``plane_point`` m with normal ``plane_normal`` (3,).

    Args:
        pixels: ``(..., 2)`` (x, y) px.
        plane_point: ``(3,)`` one plane for every pixel, or ``(..., 3)`` (broadcast against the
            pixels' batch) one parallel plane per pixel, metres.
    Returns:
        ``(..., 3)`` metres. Raises ``ValueError`` if a ray is parallel to the plane or meets it
        behind the camera.
    """
    origin, directions = pixel_rays(pixels, intrinsic, extrinsic)
    point = torch.as_tensor(plane_point, dtype=pixels.dtype, device=pixels.device)
    if point.shape[-1:] != (3,):
        raise ValueError(f"plane_point must have shape (3,) or (..., 3) metres, got shape {tuple(point.shape)}")
    normal = torch.as_tensor(plane_normal, dtype=pixels.dtype, device=pixels.device).reshape(3)
    denominator = directions @ normal
    if bool((denominator.abs() < 1e-9).any()):
        raise ValueError("a pixel's viewing ray is parallel to the plane; the plane must face the camera")
    t = ((point - origin) @ normal) / denominator
    if bool((t <= 0).any()):
        raise ValueError("the plane lies behind the camera for some pixels")
    return origin + t[..., None] * directions


class FieldPeaks(NamedTuple):
    """Where fields peak: ``pixels`` ``(B, 2)`` (x, y) px, sub-pixel, and ``points`` ``(B, 3)`` m,
    those pixels back-projected onto a plane (world frame)."""

    pixels: Tensor
    points: Tensor


def field_peaks_on_plane(fields: Tensor, intrinsic: Tensor, extrinsic: Tensor, plane_point: Tensor, plane_normal: Tensor,
                         method: str = "gaussian2d") -> FieldPeaks:
    """The sub-pixel peak of each field and the world point the camera sees there on a plane.

    The peak is the fields' whole-pixel winner refined by :func:`torchgf.nn.fields.subpixel_peak`
    (``method``; ``"gaussian2d"``: exact for any Gaussian bump, the shape of a learned taxel's
    field near its peak), then back-projected with :func:`unproject_to_plane`.

    Args:
        fields: ``(B, H, W)`` floating point, the field over the camera's pixels (row = y, column = x).
        intrinsic: ``(3, 3)``; extrinsic: ``(4, 4)`` world -> camera (OpenCV frame).
        plane_point: ``(3,)`` or ``(B, 3)`` metres: a point of the plane (one plane per field
            with ``(B, 3)``, e.g. the plane through each skin point parallel to the arm's).
        plane_normal: ``(3,)`` the planes' normal.
        method: a :data:`torchgf.nn.fields.SUBPIXEL_METHODS` name.

    Returns:
        :class:`FieldPeaks` ``(pixels (B, 2) px, points (B, 3) m)``, in the fields' dtype.
    """
    from torchgf.nn.fields import subpixel_peak
    from torchgf.functional.fields import winner_take_all

    check_tensor(fields, "fields", ndim=3, dims="(B, H, W)")
    check_floating(fields, "fields")
    winners = winner_take_all(fields, mode="hard")
    pixels = subpixel_peak(fields, winners.coords, method)
    return FieldPeaks(pixels, unproject_to_plane(pixels, intrinsic, extrinsic, plane_point, plane_normal))


def opengl_view_matrix(extrinsic: Tensor) -> list[float]:
    """PyBullet's view matrix (OpenGL: the camera looks along -z), column-major, 16 floats."""
    flip = torch.diag(torch.tensor([1.0, -1.0, -1.0, 1.0], dtype=torch.float64))
    view = flip @ extrinsic.to(torch.float64)
    return view.T.reshape(-1).tolist()


def opengl_projection_matrix(width: int, height: int, fov_deg: float, near: float, far: float) -> list[float]:
    """PyBullet's projection matrix (as ``computeProjectionMatrixFOV(fov_deg, W / H, near, far)``),
    column-major, 16 floats."""
    if not 0.0 < near < far:
        raise ValueError(f"the clipping planes must satisfy 0 < near < far, got near={near}, far={far}")
    f = 1.0 / math.tan(math.radians(fov_deg) / 2.0)
    aspect = width / height
    proj = torch.tensor(
        [
            [f / aspect, 0.0, 0.0, 0.0],
            [0.0, f, 0.0, 0.0],
            [0.0, 0.0, (far + near) / (near - far), 2.0 * far * near / (near - far)],
            [0.0, 0.0, -1.0, 0.0],
        ],
        dtype=torch.float64,
    )
    return proj.T.reshape(-1).tolist()


class PinholeCamera(nn.Module):
    """A fixed pinhole camera of ``width x height`` pixels, placed at ``position`` looking at
    ``look_at``, with vertical field of view ``fov_deg``.

    Args:
        width, height: image size in pixels (default 160 x 120, the paper's camera).
        fov_deg: vertical field of view, degrees (square pixels).
        position: ``(3,)`` optical centre, metres (world frame).
        look_at: ``(3,)`` a point on the optical axis, metres.
        up: ``(3,)`` the world direction that appears up in the image.
        near, far: the renderer's clipping planes, metres.
        principal_point: (x, y) px; ``None`` is PyBullet's TinyRenderer ``(W / 2, H / 2 - 1)``.
        dtype: the dtype of the buffers (float32 by default); ``.to()`` moves and casts them.

    Attributes:
        intrinsic: ``(3, 3)`` buffer, pixels. extrinsic: ``(4, 4)`` buffer, world -> camera
        (OpenCV frame: x right, y down, z forward).

    Shape:
        ``project``: ``(..., 3)`` m -> ``(..., 2)`` px (x = column, y = row).
    """

    def __init__(
        self,
        width: int = 160,
        height: int = 120,
        fov_deg: float = 40.0,
        position: Sequence[float] = (0.0, -1.5, 0.5),
        look_at: Sequence[float] = (0.0, 0.0, 0.5),
        up: Sequence[float] = (0.0, 0.0, 1.0),
        near: float = 0.05,
        far: float = 10.0,
        principal_point: tuple[float, float] | None = None,
        *,
        dtype: torch.dtype = torch.float32,
        device=None,
    ) -> None:
        super().__init__()
        from torchgf._checks import MAX_CAMERA_SIDE, check_int, check_number

        why = "an image's memory stays bounded"
        self.width = check_int(width, "width", low=1, high=MAX_CAMERA_SIDE, why=f"({why})")
        self.height = check_int(height, "height", low=1, high=MAX_CAMERA_SIDE, why=f"({why})")
        self.fov_deg = check_number(fov_deg, "fov_deg")  # its range: intrinsics_from_fov
        near, far = check_number(near, "near", low=0.0, low_open=True), check_number(far, "far", low=0.0, low_open=True)
        if not 0.0 < near < far:
            raise ValueError(f"the clipping planes must satisfy 0 < near < far, got near={near}, far={far}")
        self.near, self.far = float(near), float(far)
        self.position = tuple(float(v) for v in _as_vector3(position, "position"))
        self.look_at = tuple(float(v) for v in _as_vector3(look_at, "look_at"))
        self.up = tuple(float(v) for v in _as_vector3(up, "up"))
        extrinsic = look_at_extrinsic(self.position, self.look_at, self.up)
        intrinsic = intrinsics_from_fov(self.width, self.height, self.fov_deg, principal_point)
        self.principal_point = (float(intrinsic[0, 2]), float(intrinsic[1, 2]))
        self.register_buffer("intrinsic", intrinsic.to(dtype=dtype, device=device))
        self.register_buffer("extrinsic", extrinsic.to(dtype=dtype, device=device))
        # the matrices in float64 for the renderer, computed once
        self._view = opengl_view_matrix(extrinsic)
        self._projection = opengl_projection_matrix(self.width, self.height, self.fov_deg, self.near, self.far)

    @property
    def focal_px(self) -> float:
        """The focal length in pixels (the same along x and y)."""
        return float(self.intrinsic[0, 0])

    def view_matrix(self) -> list[float]:
        """The view matrix for ``pybullet.getCameraImage(viewMatrix=...)``: 16 floats, column-major."""
        return list(self._view)

    def projection_matrix(self) -> list[float]:
        """The projection matrix for ``pybullet.getCameraImage(projectionMatrix=...)``."""
        return list(self._projection)

    def _points(self, points: Tensor, name: str = "points") -> Tensor:
        check_tensor(points, name, last=3, dims="(..., 3)")
        check_floating(points, name)
        check_finite(points, name)
        return points

    def project(self, points: Tensor) -> Tensor:
        """World points ``(..., 3)`` metres -> pixels ``(..., 2)`` (x = column, y = row)."""
        self._points(points)
        return project_points(points, self.intrinsic, self.extrinsic)

    def depth(self, points: Tensor) -> Tensor:
        """Depth along the optical axis ``(..., 3) -> (...,)`` metres (> 0: in front)."""
        self._points(points)
        return camera_depth(points, self.extrinsic)

    def in_view(self, points: Tensor, margin_px: float = 0.0) -> Tensor:
        """``(..., 3) -> (...,)`` bool: in front of the camera and at least ``margin_px`` inside the
        image borders."""
        pixels = self.project(points)
        x, y = pixels[..., 0], pixels[..., 1]
        lo = margin_px - 0.5
        return (
            (self.depth(points) > self.near)
            & (x >= lo) & (x <= self.width - 0.5 - margin_px)
            & (y >= lo) & (y <= self.height - 0.5 - margin_px)
        )

    def rays(self, pixels: Tensor) -> tuple[Tensor, Tensor]:
        """Each pixel's viewing ray: ``(..., 2)`` px -> ``(origin (3,), unit directions (..., 3))``."""
        check_tensor(pixels, "pixels", last=2, dims="(..., 2)")
        check_floating(pixels, "pixels")
        check_finite(pixels, "pixels")
        return pixel_rays(pixels, self.intrinsic.to(pixels.dtype), self.extrinsic.to(pixels.dtype))

    def unproject(self, pixels: Tensor, depth: Tensor | float) -> Tensor:
        """The world points at ``depth`` metres (along the optical axis) behind ``pixels``:
        ``(..., 2)`` px and ``(...,)`` or a float -> ``(..., 3)`` metres."""
        origin, directions = self.rays(pixels)
        forward = self.extrinsic[2, :3].to(pixels.dtype)
        depth_t = torch.as_tensor(depth, dtype=pixels.dtype, device=pixels.device)
        t = depth_t / (directions @ forward)
        return origin + t[..., None] * directions

    def unproject_to_plane(self, pixels: Tensor, plane_point: Sequence[float] | Tensor, plane_normal: Sequence[float] | Tensor) -> Tensor:
        """The world points seen at ``pixels`` ``(..., 2)`` on the plane through ``plane_point``
        (3,) m with normal ``plane_normal`` (3,): ``(..., 3)`` metres. The inverse of
        :meth:`project` for points of that plane."""
        check_tensor(pixels, "pixels", last=2, dims="(..., 2)")
        check_floating(pixels, "pixels")
        check_finite(pixels, "pixels")
        return unproject_to_plane(
            pixels, self.intrinsic.to(pixels.dtype), self.extrinsic.to(pixels.dtype), torch.as_tensor(plane_point), torch.as_tensor(plane_normal)
        )

    def pixel_footprint(self, depth: Tensor | float) -> Tensor | float:
        """The side of one pixel's footprint, metres, on a plane facing the camera at ``depth``
        metres along the optical axis: ``depth / focal_px`` (a float, or a tensor of ``depth``'s
        shape). Refused unless ``depth > 0``."""
        if isinstance(depth, Tensor):
            check_floating(depth, "depth")
            check_finite(depth, "depth")
            if bool((depth <= 0).any()):
                raise ValueError(f"depth must be > 0 metres (in front of the camera), got min {float(depth.min()):g}")
            return depth / self.focal_px
        from torchgf._checks import check_number

        return check_number(depth, "depth (m)", low=0.0, low_open=True) / self.focal_px

    def field_peaks_on_plane(self, fields: Tensor, plane_point: Sequence[float] | Tensor, plane_normal: Sequence[float] | Tensor,
                             method: str = "gaussian2d") -> FieldPeaks:
        """:func:`field_peaks_on_plane` through this camera: ``fields`` ``(B, H, W)`` over this
        camera's pixels, ``plane_point`` ``(3,)`` or ``(B, 3)`` m, ``plane_normal`` ``(3,)`` ->
        :class:`FieldPeaks` ``(pixels (B, 2) px, points (B, 3) m)``."""
        check_tensor(fields, "fields", ndim=3, dims=f"(B, H={self.height}, W={self.width})")
        if tuple(fields.shape[1:]) != (self.height, self.width):
            raise ValueError(f"fields must have shape (B, H={self.height}, W={self.width}) (this camera's pixels), "
                             f"got shape {tuple(fields.shape)}")
        check_floating(fields, "fields")
        check_finite(fields, "fields")
        point = torch.as_tensor(plane_point, dtype=fields.dtype, device=fields.device)
        if point.shape not in ((3,), (fields.shape[0], 3)):
            raise ValueError(f"plane_point must have shape (3,) or (B={fields.shape[0]}, 3) metres, got shape {tuple(point.shape)}")
        normal = torch.as_tensor(plane_normal, dtype=fields.dtype, device=fields.device)
        if normal.shape != (3,):
            raise ValueError(f"plane_normal must have shape (3,), got shape {tuple(normal.shape)}")
        return field_peaks_on_plane(fields, self.intrinsic.to(fields.dtype), self.extrinsic.to(fields.dtype), point, normal, method)

    def extra_repr(self) -> str:
        return (
            f"width={self.width}, height={self.height}, fov_deg={self.fov_deg}, position={self.position}, "
            f"look_at={self.look_at}, up={self.up}, near={self.near}, far={self.far}, "
            f"principal_point={self.principal_point}"
        )



from torchgf.sim.image_sensor import (  # noqa: E402  (re-exported: the sensor behind this camera's lens)
    CCD_FULL_WELL_ELECTRONS,
    CCD_READ_NOISE_ELECTRONS,
    ImageSensor,
    sensor_response,
)
