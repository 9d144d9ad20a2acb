"""What the JACO worlds return: the one-joint world's sensor readings (:class:`Observation`),
where it put a touch (:class:`Touch`) and its ground-truth distance to the skin
(:class:`SkinDistance`), and the three-joint world's touch events (:class:`TouchEvent`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from torch import Tensor

__all__ = ["Observation", "SkinDistance", "Touch", "TouchEvent"]


@dataclass(frozen=True)
class Observation:
    """One reading of the world's sensors.

    Attributes:
        rgb: ``(H, W, 3)`` uint8 camera frame (a view of the renderer's RGBA buffer);
            :func:`torchgf.vision.color.locate_target` takes it as it is (fastest), and
            :func:`torchgf.vision.color.image_to_tensor` makes it ``(1, 3, H, W)`` float.
        skin: ``(T,)`` float32 taxel activations in [0, 1].
        joint_angle_deg: proprioception of the protocol angle, degrees (with the joint noise).
        joint_positions: ``(6,)`` float64 proprioception of every joint, radians (with the noise).
        time: simulated time of the reading, s.
        frame_time, skin_time: when the frame and the skin reading were taken, s (they are held
            between their sensor's ticks in :meth:`JacoSkinWorld.step`).
        new_frame, new_skin: whether this reading brought a new frame / skin sample.
    """

    rgb: Tensor
    skin: Tensor
    joint_angle_deg: float
    joint_positions: Tensor
    time: float
    frame_time: float
    skin_time: float
    new_frame: bool = True
    new_skin: bool = True


class Touch(NamedTuple):
    """Where :meth:`JacoSkinWorld.touch_taxel` put the target: ``taxel`` index; ``target_position``
    ``(3,)`` m; ``contact_point`` ``(3,)`` m (the taxel's centre on the skin); ``contact_pixel`` and
    ``target_pixel`` ``(2,)`` px (x, y)."""

    taxel: int
    target_position: Tensor
    contact_point: Tensor
    contact_pixel: Tensor
    target_pixel: Tensor


class SkinDistance(NamedTuple):
    """The nearest point of the skin sleeve's surface to each query point (``...`` = the queries'
    batch shape): ``distance`` ``(...,)`` m (negative inside the sleeve), ``point`` ``(..., 3)`` m,
    ``normal`` ``(..., 3)`` the outward normal there, ``pixel`` ``(..., 2)`` where the camera sees
    that point (x, y) px, ``s`` ``(...,)`` m along the sleeve and ``phi`` ``(...,)`` rad around it
    (skin-frame coordinates, see :mod:`torchgf.robots.jaco`)."""

    distance: Tensor
    point: Tensor
    normal: Tensor
    pixel: Tensor
    s: Tensor
    phi: Tensor


class TouchEvent(NamedTuple):
    """One touch of the target on the arm (or on the held tool), as the sensors read it, and the
    ground truth beside it (the three-joint world's).

    Attributes:
        touch: ``(T,)`` float32 taxel activations in [0, 1] (the whole tactile vector).
        window: ``(S, S, 3)`` uint8, the camera's pixels around the target (a window of the frame;
            vision finds the target in it: :func:`torchgf.vision.color.locate_target_in_window`);
            None when the target is outside the view.
        window_origin: ``(x0, y0)`` px, the frame's column and row of the window's top-left pixel.
        part: the part touched (``"upper_arm"``, ``"forearm"``, ``"hand"``; ``"tool"`` for the stick).
        taxel: the touched taxel's index in the tactile vector (for the tool: the grip taxel).
        target_position: ``(3,)`` m, the target's centre; contact_point: ``(3,)`` m, where it
            touches the skin (or the stick).
        true_px: ``(2,)`` px, the projection of the target's centre (ground truth).
    """

    touch: Tensor
    window: Tensor | None
    window_origin: tuple[int, int]
    part: str
    taxel: int
    target_position: Tensor
    contact_point: Tensor
    true_px: Tensor
