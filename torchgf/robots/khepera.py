"""The Khepera I mobile robot: geometry and sensor layout read from our URDF (``urdf/khepera.urdf``),
differential-drive kinematics, wheel encoders and odometry, and the infrared proximity sensors'
response curve and noise.

Frame: x forward, y left, heading ``theta`` (rad) counter-clockwise from the world x axis; poses
are ``(x, y, theta)`` in m and rad. Wheel speeds are the ground speeds of the left and right wheel
(m/s). Figures (K-Team documentation and public simulators):

- body 55 mm across, wheel diameter 15.2 mm, wheel base 53 mm: in the URDF;
- 600 encoder pulses per wheel turn (0.08 mm per pulse), speed unit 8 mm/s, at most about 1 m/s;
- eight infrared sensors (10-bit readings, 0 .. 1023, higher = closer), range about 50 mm on the
  Khepera I. The response curve is the measured white-sheet curve of the Khepera II manual with
  its distances halved (the Khepera II's 100 mm range shrunk to the Khepera I's 50 mm); beyond
  the range the reading is 0. The noise is KiKS's: uniform relative noise of +-25 % at reading 1
  falling log-linearly to +-10 % at 1000. Each sensor sees a cone about 30 degrees wide.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import torch
from torch import Tensor, nn

from torchgf._checks import check_finite, check_tensor

__all__ = ["Khepera", "IR_CURVE_DISTANCES_M", "IR_CURVE_READINGS"]

# The Khepera II white-sheet curve (distance mm: reading) with distances halved for the Khepera I.
IR_CURVE_DISTANCES_M = (0.004, 0.005, 0.010, 0.015, 0.020, 0.025, 0.030, 0.035, 0.040, 0.045, 0.050)
IR_CURVE_READINGS = (1023.0, 1000.0, 450.0, 275.0, 190.0, 150.0, 125.0, 110.0, 100.0, 90.0, 80.0)


def _rpy_yaw(matrix) -> float:
    return math.atan2(float(matrix[1][0]), float(matrix[0][0]))


class Khepera(nn.Module):
    r"""The Khepera I: its geometry from the URDF and its kinematics, encoders and IR sensors.

    ``forward(pose, wheel_speeds, dt)`` is the differential-drive kinematics (exact integration
    of a constant-speed arc).

    Args:
        urdf: the robot's URDF file; default the shipped ``khepera.urdf``.
        encoder_pulses_per_turn: encoder resolution (600 on the Khepera: 0.08 mm per pulse).
        max_speed: the largest wheel speed (m/s); faster commands are clamped.
        speed_unit: the speed-command quantum (m/s, 8 mm/s on the Khepera).
        ir_range: the IR sensors' range (m); beyond it the reading is 0.
        ir_opening: the width of an IR sensor's cone (rad).

    Shape:
        - forward: poses ``(B, 3)``, wheel speeds ``(B, 2)`` (left, right; m/s) -> ``(B, 3)``.

    Attributes:
        sensor_positions: buffer ``(8, 2)``, the IR sensors' positions in the robot frame (m).
        sensor_directions: buffer ``(8,)``, the directions they face (rad, 0 = forward).
        sensor_height: the sensors' height above the floor (m).
        camera_position: buffer ``(3,)``, the camera's optical centre in the robot frame (m).
        body_radius, body_height, wheel_radius, wheel_base: floats (m).
    """

    def __init__(self, urdf: str | Path | None = None, *, encoder_pulses_per_turn: int = 600,
                 max_speed: float = 1.0, speed_unit: float = 0.008, ir_range: float = 0.05,
                 ir_opening: float = math.radians(30.0), device=None, dtype=None) -> None:
        super().__init__()
        if encoder_pulses_per_turn < 1:
            raise ValueError(f"encoder_pulses_per_turn must be >= 1, got {encoder_pulses_per_turn}")
        for name, value in (("max_speed", max_speed), ("speed_unit", speed_unit), ("ir_range", ir_range),
                            ("ir_opening", ir_opening)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        if ir_range < IR_CURVE_DISTANCES_M[0]:
            raise ValueError(f"ir_range must be >= {IR_CURVE_DISTANCES_M[0]} m, got {ir_range}")
        self.urdf_path = Path(urdf) if urdf is not None else self._default_urdf()
        geometry = self._read_urdf(self.urdf_path)
        self.body_radius: float = geometry["body_radius"]
        self.body_height: float = geometry["body_height"]
        self.wheel_radius: float = geometry["wheel_radius"]
        self.wheel_base: float = geometry["wheel_base"]
        self.sensor_height: float = geometry["sensor_height"]
        self.encoder_pulses_per_turn = int(encoder_pulses_per_turn)
        self.max_speed = float(max_speed)
        self.speed_unit = float(speed_unit)
        self.ir_range = float(ir_range)
        self.ir_opening = float(ir_opening)
        self.max_reading = 1023.0
        factory = {"device": device, "dtype": dtype or torch.get_default_dtype()}
        self.register_buffer("sensor_positions", torch.tensor(geometry["sensor_positions"], **factory))
        self.register_buffer("sensor_directions", torch.tensor(geometry["sensor_directions"], **factory))
        self.register_buffer("camera_position", torch.tensor(geometry["camera_position"], **factory))
        self.register_buffer("ir_curve_distances", torch.tensor(IR_CURVE_DISTANCES_M, **factory))
        self.register_buffer("ir_curve_readings", torch.tensor(IR_CURVE_READINGS, **factory))

    # -- geometry ----------------------------------------------------------------------------------
    @staticmethod
    def _default_urdf() -> Path:
        from torchgf.resources import urdf_path

        return urdf_path("khepera.urdf")

    @staticmethod
    def _read_urdf(path: Path) -> dict:
        import yourdfpy

        if not Path(path).is_file():
            raise FileNotFoundError(f"no Khepera URDF at {path}")
        robot = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False)
        links, joints = robot.link_map, robot.joint_map
        try:
            body = links["base_link"].collisions[0].geometry.cylinder
            body_z = float(links["base_link"].collisions[0].origin[2][3])
            wheel = links["left_wheel"].collisions[0].geometry.cylinder
            left, right = joints["left_wheel_joint"].origin, joints["right_wheel_joint"].origin
            sensors = [joints[f"ir_{i}_joint"].origin for i in range(8)]
            camera = joints["camera_joint"].origin
        except (KeyError, IndexError, AttributeError) as err:
            raise ValueError(f"{path} is not a Khepera URDF (base_link body cylinder, left/right_wheel_joint, "
                             f"ir_0_joint .. ir_7_joint and camera_joint expected): {err!r}") from None
        if body is None or wheel is None:
            raise ValueError(f"{path}: the body and wheel collision geometry must be cylinders")
        geometry = {
            "body_radius": float(body.radius),
            "body_height": float(body.length),
            "body_bottom": body_z - float(body.length) / 2,
            "wheel_radius": float(wheel.radius),
            "wheel_base": abs(float(left[1][3]) - float(right[1][3])),
            "sensor_height": float(sensors[0][2][3]),
            "sensor_positions": [[float(m[0][3]), float(m[1][3])] for m in sensors],
            "sensor_directions": [_rpy_yaw(m) for m in sensors],
            "camera_position": [float(camera[i][3]) for i in range(3)],
        }
        for name in ("body_radius", "body_height", "wheel_radius", "wheel_base", "sensor_height"):
            if not (math.isfinite(geometry[name]) and geometry[name] > 0):
                raise ValueError(f"{path}: {name} must be finite and > 0, got {geometry[name]}")
        numbers = [v for row in geometry["sensor_positions"] for v in row] + geometry["sensor_directions"] \
            + geometry["camera_position"]
        if not all(math.isfinite(v) for v in numbers):
            raise ValueError(f"{path}: the sensor and camera poses must be finite")
        for link in links.values():
            mass = link.inertial.mass if link.inertial is not None else None
            if mass is not None and not (math.isfinite(float(mass)) and float(mass) > 0):
                raise ValueError(f"{path}: link {link.name!r} has mass {mass}, expected a finite mass > 0")
        return geometry

    @property
    def n_sensors(self) -> int:
        return self.sensor_positions.shape[0]

    @property
    def metres_per_pulse(self) -> float:
        """Wheel travel per encoder pulse (m): ``2 pi r / pulses_per_turn`` (about 0.08 mm)."""
        return 2 * math.pi * self.wheel_radius / self.encoder_pulses_per_turn

    # -- kinematics --------------------------------------------------------------------------------
    def twist(self, wheel_speeds: Tensor) -> Tensor:
        """``(B, 2)`` wheel speeds (m/s) -> ``(B, 2)`` forward speed (m/s) and turn rate (rad/s)."""
        check_tensor(wheel_speeds, "wheel_speeds", ndim=2, last=2, dims="(B, 2)")
        left, right = wheel_speeds.unbind(-1)
        return torch.stack([(left + right) / 2, (right - left) / self.wheel_base], dim=-1)

    def forward(self, pose: Tensor, wheel_speeds: Tensor, dt: float) -> Tensor:
        check_tensor(pose, "pose", ndim=2, last=3, dims="(B, 3)")
        check_tensor(wheel_speeds, "wheel_speeds", ndim=2, last=2, dims="(B, 2)")
        check_finite(pose, "pose")
        check_finite(wheel_speeds, "wheel_speeds")
        if not dt > 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        speeds = wheel_speeds.clamp(-self.max_speed, self.max_speed)
        return self.integrate(pose, speeds * dt)

    def integrate(self, pose: Tensor, wheel_distances: Tensor) -> Tensor:
        """Move ``pose`` ``(B, 3)`` by wheel travels ``(B, 2)`` (m) along the arc they describe."""
        dl, dr = wheel_distances.unbind(-1)
        ds = (dl + dr) / 2
        dtheta = (dr - dl) / self.wheel_base
        x, y, theta = pose.unbind(-1)
        # chord length of the arc: ds * sinc(dtheta / 2), along the mean heading
        half = dtheta / 2
        small = half.abs() < 1e-6
        sinc = torch.where(small, 1 - half.square() / 6, torch.sin(half) / torch.where(small, torch.ones_like(half), half))
        chord = ds * sinc
        mid = theta + half
        new_theta = torch.atan2(torch.sin(theta + dtheta), torch.cos(theta + dtheta))
        return torch.stack([x + chord * torch.cos(mid), y + chord * torch.sin(mid), new_theta], dim=-1)

    def move(self, pose: tuple[float, float, float], wheel_distances: tuple[float, float]) -> tuple[float, float, float]:
        """:meth:`integrate` for one pose, in Python floats: ``(x, y, theta)`` moved by the wheel
        travels ``(left, right)`` (m), returned as a tuple.

        The same operations in the same order, with the sines and cosines from torch (its float64
        kernels differ from libm's in the last bit for about 0.2 % of angles), so the result
        equals :meth:`integrate`'s of a batch of one pose bit for bit (a long batch takes torch's
        vectorised atan2, which may differ in the last bit); it costs 3 small torch calls instead
        of about 20 (a seventh of the CPU time), what one simulated robot needs at each step."""
        x, y, theta = pose
        left, right = wheel_distances
        ds = (left + right) / 2
        dtheta = (right - left) / self.wheel_base
        half = dtheta / 2
        sin_half, sin_mid, sin_new = torch.sin(torch.tensor((half, theta + half, theta + dtheta),
                                                            dtype=torch.float64)).tolist()
        cos_mid, cos_new = torch.cos(torch.tensor((theta + half, theta + dtheta), dtype=torch.float64)).tolist()
        chord = ds * (1 - half * half / 6 if abs(half) < 1e-6 else sin_half / half)
        return x + chord * cos_mid, y + chord * sin_mid, math.atan2(sin_new, cos_new)

    def encoder_pulses(self, wheel_rotations: Tensor | np.ndarray) -> Tensor | np.ndarray:
        """Wheel rotations (rad) -> encoder pulse counts (truncated toward zero, as integers in a float
        tensor or, for a numpy array, a float array)."""
        turns = wheel_rotations / (2 * math.pi) * self.encoder_pulses_per_turn
        return torch.trunc(turns) if isinstance(turns, Tensor) else np.trunc(turns)

    def odometry(self, pose_estimate: Tensor, pulse_increments: Tensor) -> Tensor:
        """Dead reckoning: ``(B, 3)`` pose estimate moved by ``(B, 2)`` new encoder pulses (left, right)."""
        check_tensor(pose_estimate, "pose_estimate", ndim=2, last=3, dims="(B, 3)")
        check_tensor(pulse_increments, "pulse_increments", ndim=2, last=2, dims="(B, 2)")
        return self.integrate(pose_estimate, pulse_increments * self.metres_per_pulse)

    # -- infrared proximity sensors ----------------------------------------------------------------
    def ir_response(self, distance: Tensor) -> Tensor:
        """The noise-free IR reading (0 .. 1023) at ``distance`` (m) from the sensor, any shape.

        Linear interpolation of the response curve; 1023 closer than its first point, 0 beyond
        ``ir_range`` (and for ``inf``, no obstacle). Computed in numpy on the CPU in the curve's
        dtype (a world's 8 readings per step: the numpy pass took less than half the CPU time of
        the 25 small torch calls it replaces), returned on ``distance``'s device.
        """
        check_tensor(distance, "distance")
        xs = self.ir_curve_distances.detach().cpu().numpy()  # views of the CPU buffers
        ys = self.ir_curve_readings.detach().cpu().numpy()
        d = distance.detach().cpu().numpy().astype(xs.dtype, copy=False)
        if np.isnan(d).any():
            raise ValueError("distance holds NaN")
        dc = np.minimum(np.maximum(d, xs[0]), xs[-1])
        i = np.minimum(np.maximum(np.searchsorted(xs, dc, side="right"), 1), len(xs) - 1)
        x0, x1, y0, y1 = xs[i - 1], xs[i], ys[i - 1], ys[i]
        reading = y0 + (y1 - y0) * (dc - x0) / (x1 - x0)
        reading = np.where(d > self.ir_range, ys.dtype.type(0), reading)
        reading = np.where(d <= xs[0], ys.dtype.type(self.max_reading), reading)
        out = torch.from_numpy(np.ascontiguousarray(reading, dtype=ys.dtype)).to(distance.device)
        return out.to(distance.dtype) if distance.is_floating_point() else out

    def ir_noise(self, readings: Tensor, generator: torch.Generator | None = None, scale: float = 1.0,
                 uniform: Tensor | None = None) -> Tensor:
        """KiKS's relative noise (+-25 % at reading 1 to +-10 % at 1000) times ``scale``, rounded and
        clipped to 10 bits.

        The logarithm and the uniform draw are torch's (on ``readings``' device, from
        ``generator``, or ``uniform``: draws in [0, 1) of ``readings``' shape, e.g. one row per
        robot from each robot's generator); the arithmetic around them runs in numpy on the CPU
        (8 readings per step: half the CPU time of 8 more small torch calls, with the same IEEE
        operations)."""
        check_tensor(readings, "readings")
        log_level = torch.log10(readings.clamp_min(1.0))
        if uniform is None:
            u = torch.rand(readings.shape, generator=generator, device=readings.device, dtype=readings.dtype)
        elif uniform.shape != readings.shape:
            raise ValueError(f"uniform must have the readings' shape {tuple(readings.shape)}, got {tuple(uniform.shape)}")
        else:
            u = uniform
        r, log_level, u = (t.detach().cpu().numpy() for t in (readings, log_level, u))
        amplitude = (0.25 - 0.05 * log_level) * float(scale)
        noisy = np.minimum(np.maximum(np.round(r * (1 + amplitude * (u * 2 - 1))), 0.0), self.max_reading)
        return torch.from_numpy(np.ascontiguousarray(noisy, dtype=r.dtype)).to(readings.device)

    def extra_repr(self) -> str:
        return (f"urdf={self.urdf_path.name!r}, body_radius={self.body_radius}, wheel_radius={self.wheel_radius}, "
                f"wheel_base={self.wheel_base}, encoder_pulses_per_turn={self.encoder_pulses_per_turn}, "
                f"ir_range={self.ir_range}")
