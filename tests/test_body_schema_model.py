"""BodySchema without the simulator: a synthetic arm whose taxel j at angle theta is seen at a
known pixel (a segment rotating about a pivot). Learned from touches, the model must recover
that segment, and TH must read proximity and orientation against the analytic geometry."""

import math

import pytest
import torch

from torchgf.models.body_schema import BodySchema
from torchgf.models.peripersonal_readout import ReadoutSettings

H, W, T = 60, 80, 12
PIVOT = torch.tensor([10.0, 50.0])


def taxel_pixels(angle_deg: torch.Tensor) -> torch.Tensor:
    """(B,) degrees -> (B, T, 2): taxels evenly along a 40 px segment rotating about PIVOT."""
    a = torch.deg2rad(angle_deg)[:, None]
    r = torch.linspace(12, 48, T)[None, :]
    return torch.stack([PIVOT[0] + r * torch.cos(a), PIVOT[1] - r * torch.sin(a)], dim=-1)


def arm_mask(angle_deg: float, half_width: float = 1.5) -> torch.Tensor:
    """The true (H, W) segment from the first to the last taxel, half_width px thick."""
    ys, xs = torch.meshgrid(torch.arange(H, dtype=torch.float32), torch.arange(W, dtype=torch.float32), indexing="ij")
    p = taxel_pixels(torch.tensor([angle_deg]))[0]
    a, b = p[0], p[-1]
    ab = b - a
    t = (((xs - a[0]) * ab[0] + (ys - a[1]) * ab[1]) / ab.dot(ab)).clamp(0, 1)
    d = torch.hypot(xs - (a[0] + t * ab[0]), ys - (a[1] + t * ab[1]))
    return d <= half_width


def trained_model(n_events=3000, seed=0, mode="sparse"):
    gen = torch.Generator().manual_seed(seed)
    # the synthetic arm is drawn at half the camera's scale (60 x 80 px, taxels 3 px apart): the
    # filters, the motor code and the mask at about half the camera model's widths
    model = BodySchema(T, H, W, mode=mode, rank=64, teaching_sigma_px=1.5, motor_sigma_units=1.5,
                       readout=ReadoutSettings(large_filter=5, mask_sigma_px=6.0), lr=0.2 if mode != "factored" else 0.1)
    for _ in range(n_events // 50):
        angle = torch.rand(50, generator=gen) * 100
        j = torch.randint(T, (50,), generator=gen)
        touch = torch.nn.functional.one_hot(j, T).float()
        seen = taxel_pixels(angle)[torch.arange(50), j]  # where vision finds the touching target
        model.learn_(angle, touch, model.teaching_field(seen))
    return model


@pytest.fixture(scope="module")
def model():
    return trained_model()


def iou(a, b):
    return (a & b).sum().item() / max((a | b).sum().item(), 1)


@pytest.mark.parametrize("angle", [20.0, 50.0, 70.0, 100.0])
def test_body_schema_recovers_the_arm(model, angle):
    schema = model.denoise(model.body_schema(angle))[0] > 0.5
    assert iou(schema, arm_mask(angle)) > 0.55
    # and it is the arm at this angle, not at another
    other = 100.0 - angle if abs(angle - 50) > 10 else angle + 40
    assert iou(schema, arm_mask(angle)) > iou(schema, arm_mask(other)) + 0.2


def test_no_touch_no_learning():
    model = BodySchema(T, H, W)
    angle = torch.tensor([30.0, 60.0])
    model.learn_(angle, torch.zeros(2, T), torch.rand(2, H, W))
    assert model.arm_in_eye.weight.abs().max() == 0


def test_proximity_falls_with_distance_and_orientation_points_to_the_arm(model):
    angle = 45.0
    arm = model.peripersonal_field(angle)
    pts = taxel_pixels(torch.tensor([angle]))[0]
    mid, direction = pts[T // 2], pts[-1] - pts[0]
    normal = torch.tensor([-direction[1], direction[0]]) / direction.norm()  # perpendicular in the image
    distances = torch.tensor([0.0, 3.0, 6.0, 9.0, 12.0, 16.0])
    targets = mid[None, :] + distances[:, None] * normal[None, :]
    reading = model.relate(arm.expand(len(distances), H, W), targets)
    prox = reading.proximity
    assert prox[0] > 0.8
    assert bool((prox[1:] < prox[:-1]).all()), prox  # strictly decreasing with the distance
    # orientation points back toward the arm (along -normal) once the mutual centre is a pixel
    # or more away from the target (WTA picks whole pixels)
    checked = 0
    for k in range(1, len(distances)):
        if prox[k] > 0.05 and reading.orientation[k].norm() >= 1.0:
            checked += 1
            cos = torch.nn.functional.cosine_similarity(reading.orientation[k], -normal, dim=0)
            assert cos > math.cos(math.radians(20)), (k, reading.orientation[k])
    assert checked >= 3


def test_touch_confirms_proximity(model):
    arm = model.peripersonal_field(30.0)
    far = torch.tensor([[75.0, 5.0]])
    touch = torch.zeros(1, T)
    assert model.relate(arm, far).proximity.item() < 0.05
    touch[0, 3] = 1.0
    touched = model.relate(arm, far, touch)
    assert touched.proximity.item() == 1.0 and torch.isnan(touched.orientation_rad).all()  # maximal activity: no orientation


def test_factored_mode_learns_too():
    m = trained_model(n_events=3000, mode="factored")
    schema = m.denoise(m.body_schema(50.0))[0] > 0.5
    assert iou(schema, arm_mask(50.0)) > 0.3  # rank 64 holds the rotating arm only coarsely


def test_errors():
    m = BodySchema(T, H, W)
    with pytest.raises(ValueError, match=r"touch must have shape \(B, T=12\)"):
        m.arm_field(10.0, torch.zeros(1, 5))
    with pytest.raises(ValueError, match=r"values must lie in \[0.0, 100.0\]"):
        m.body_schema(120.0)
    # values are checked where they write weights (learn), not on the forward path (no host sync)
    with pytest.raises(ValueError, match="touch holds non-finite"):
        m.learn_(torch.tensor([10.0]), torch.full((1, T), float("nan")), torch.zeros(1, H, W))
    assert torch.equal(m.arm_in_eye.weight, torch.zeros_like(m.arm_in_eye.weight))  # nothing was written
    with pytest.raises(ValueError, match=r"seen must have shape \(B=1,\)"):
        m.relate(torch.zeros(1, H, W), torch.zeros(1, 2), seen=torch.ones(2, dtype=torch.bool))


@pytest.mark.parametrize("n", [0, 1, 2, 2.5, True])
def test_a_motor_code_too_small_to_decode_is_refused_by_name(n):
    with pytest.raises(ValueError, match=r"n_motor_units must be an int( >= 3 \(the motor code's peak decoding reads three units\))?, got"):
        BodySchema(T, H, W, n_motor_units=n)


def test_not_seen_is_a_mask_and_no_orientation_below_the_floor(model):
    """An unseen target (its coordinates NaN) gives no field, no proximity and no orientation;
    a far target, whose product field is below the floor, no orientation either."""
    arm = model.peripersonal_field(torch.tensor([30.0, 30.0]))
    r = model.relate(arm, torch.tensor([[float("nan"), float("nan")], [79.0, 0.0]]), seen=torch.tensor([False, True]))
    assert r.field[0].abs().max() == 0 and r.proximity[0] == 0
    assert r.proximity[1] < model.orientation_floor
    assert torch.isnan(r.orientation_rad).all()
    near = model.relate(arm[:1], taxel_pixels(torch.tensor([30.0]))[:, 6] + torch.tensor([[0.0, -6.0]]))
    assert near.proximity[0] >= model.orientation_floor and torch.isfinite(near.orientation_rad).all()


def test_orientation_near_a_straight_arm_is_its_normal_and_none_on_it():
    """TH over the mask of a digitised bar tilted by 30 degrees (the analytic reference: the bar's
    normal): targets at sub-pixel positions 2-8 px off its edge are oriented along the normal
    within 3 degrees (the whole-pixel chain of earlier rounds: 15 degree steps), targets on
    the bar get no orientation (the paper: none for maximal activity)."""
    model = BodySchema(T, H, W)
    ys, xs = torch.meshgrid(torch.arange(H, dtype=torch.float64), torch.arange(W, dtype=torch.float64), indexing="ij")
    t = math.radians(30.0)
    normal = torch.tensor([-math.sin(t), math.cos(t)], dtype=torch.float64)  # image y down
    along = (xs - 40.2) * math.cos(t) + (ys - 30.4) * math.sin(t)
    across = (xs - 40.2) * normal[0] + (ys - 30.4) * normal[1]
    bar = ((across.abs() <= 5) & (along.abs() <= 25)).double()[None]
    arm = model.readout.peripersonal(bar.float())
    offsets = torch.tensor([2.3, 3.1, 4.6, 6.2, 7.9], dtype=torch.float64)
    targets = torch.tensor([40.2, 30.4], dtype=torch.float64) + 3.3 * torch.tensor([math.cos(t), math.sin(t)], dtype=torch.float64) \
        + (5 + offsets[:, None]) * normal  # off the bar's +normal edge
    r = model.relate(arm.expand(len(offsets), H, W), targets.float())
    cos = torch.nn.functional.cosine_similarity(r.orientation.double(), -normal[None], dim=1)
    assert torch.isfinite(r.orientation_rad).all()
    assert float(torch.rad2deg(torch.arccos(cos.clamp(max=1))).max()) < 3.0
    on = model.relate(arm.expand(2, H, W), torch.tensor([[40.2, 30.4], [45.0, 31.0]]))
    assert torch.isnan(on.orientation_rad).all() and (on.proximity > 0.99).all()
