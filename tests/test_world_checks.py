"""Worlds and sensors at their entry points (issue 25, items 5 and 6, the worlds' part): named
errors after close() and before reset(), finite poses and offsets only, wrong types named, and
sizes past stated limits refused with the limit in the message (each case below was accepted,
failed inside a builtin, or ran out of memory before)."""

from __future__ import annotations

import math

import pytest
import torch

from torchgf._checks import MAX_CAMERA_SIDE, ArgumentTypeError, WorldStateError


@pytest.fixture
def khepera():
    from torchgf.sim.khepera.world import KheperaWorld

    world = KheperaWorld(seed=0)
    yield world
    world.close()


class TestKheperaLifetime:
    def test_step_before_reset_is_refused(self, khepera):
        with pytest.raises(WorldStateError, match=r"KheperaWorld.step\(\) before reset\(\)"):
            khepera.step(torch.zeros(2))
        assert khepera.observe().image.shape == (48, 64)  # observing the built pose is fine

    def test_every_call_after_close_is_refused_by_name(self, khepera):
        khepera.reset()
        khepera.close()
        for call, name in ((lambda: khepera.step(torch.zeros(2)), "step"), (khepera.observe, "observe"),
                           (khepera.reset, "reset")):
            with pytest.raises(WorldStateError, match=rf"KheperaWorld.{name}\(\) after close\(\)"):
                call()
        khepera.close()  # still idempotent

    @pytest.mark.parametrize("offset", [math.nan, math.inf, -math.inf, 100.0, "1", None, 1j])
    def test_a_heading_offset_must_be_finite_and_within_a_turn(self, khepera, offset):
        khepera.reset()
        with pytest.raises(ValueError, match="heading_offset"):
            khepera.observe(heading_offset=offset)

    def test_a_good_offset_still_turns_the_view(self, khepera):
        obs = khepera.reset()
        turned = khepera.observe(heading_offset=math.pi / 2)
        assert math.isclose(float(turned.pose[2] - obs.pose[2]), math.pi / 2, abs_tol=1e-5)

    @pytest.mark.parametrize("speeds", [[1 + 1j, 0.0], torch.zeros(2, dtype=torch.complex64), ["a", "b"], None])
    def test_complex_and_non_numeric_wheel_speeds_are_refused(self, khepera, speeds):
        khepera.reset()
        with pytest.raises(ArgumentTypeError, match="wheel_speeds must be two real speeds"):
            khepera.step(speeds)

    @pytest.mark.parametrize("pose", [[0.0, 0.0, math.nan], "abc", [0.0, 0.0]])
    def test_a_reset_pose_must_be_finite(self, khepera, pose):
        with pytest.raises(ValueError, match="pose must be a finite"):
            khepera.reset(pose)


def _khepera(**kw):
    from torchgf.sim.khepera.world import KheperaWorld

    world = KheperaWorld(**kw)
    world.close()
    return world


def _jaco(**kw):
    from torchgf.sim.jaco.world import JacoSkinWorld

    world = JacoSkinWorld(**kw)
    world.close()
    return world


def _multi_joint(**kw):
    from torchgf.sim.jaco.multi_joint_world import MultiJointWorld

    world = MultiJointWorld(**kw)
    world.close()
    return world


def _camera(**kw):
    from torchgf.sim.camera import PinholeCamera

    return PinholeCamera(**kw)


def _sensor(**kw):
    from torchgf.sim.image_sensor import ImageSensor

    return ImageSensor(**kw)


def _skin(**kw):
    from torchgf.sim.jaco.skin import Skin

    return Skin(**kw)


def _eit(**kw):
    from torchgf.sim.jaco.eit_skin import EITSkin

    return EITSkin(**kw)


def _exploration(robot="khepera", **kw):
    from torchgf.robots.khepera import Khepera
    from torchgf.sim.khepera.exploration import RandomExploration

    return RandomExploration(Khepera() if robot == "khepera" else robot, **kw)


# (constructor, arguments, exception, what the message must say)
WRONG = [
    (_khepera, dict(image_width=None), ArgumentTypeError, "image_width must be an int, got None (a NoneType)"),
    (_khepera, dict(ir_rays=2.5), ArgumentTypeError, "ir_rays must be an int, got 2.5"),
    (_khepera, dict(seed="0"), ArgumentTypeError, "seed must be an int, got '0' (a str)"),
    (_khepera, dict(object_center=None), ArgumentTypeError, "object_center must be a pair"),
    (_khepera, dict(horizontal_fov_deg=1j), ValueError, "horizontal_fov_deg must be a finite number, got 1j"),
    (_khepera, dict(render="yes"), ArgumentTypeError, "render must be True or False"),
    (_jaco, dict(image_width=None), ArgumentTypeError, "image_width must be an int, got None"),
    (_jaco, dict(taxel_rows=2.5), ArgumentTypeError, "taxel_rows must be an int, got 2.5"),
    (_jaco, dict(camera_look_at=None), ArgumentTypeError, "camera_look_at must be a pair"),
    (_jaco, dict(seed=None), ArgumentTypeError, "seed must be an int, got None"),
    (_multi_joint, dict(hand_taxels=None), ArgumentTypeError, "hand_taxels must be a pair"),
    (_multi_joint, dict(upper_arm_taxels=("8", 12)), ArgumentTypeError, "upper_arm_taxels[0] must be an int"),
    (_camera, dict(width=None), ArgumentTypeError, "width must be an int, got None"),
    (_camera, dict(width=2.5), ArgumentTypeError, "width must be an int, got 2.5"),
    (_camera, dict(fov_deg="wide"), ValueError, "fov_deg must be a finite number, got 'wide'"),
    (_sensor, dict(gain=None), ValueError, "gain must be a finite number, got None"),
    (_sensor, dict(bits=2.5), ArgumentTypeError, "bits must be an int, got 2.5"),
    (_sensor, dict(max_auto_gain="inf"), ArgumentTypeError, "max_auto_gain must be None (fixed gain) or a number"),
    (_skin, dict(spread_taxels=None), ValueError, "spread_taxels (taxel pitches) must be a finite number, got None"),
    (_skin, dict(seed=2.5), ArgumentTypeError, "seed must be an int, got 2.5"),
    (_eit, dict(electrodes=None), ArgumentTypeError, "electrodes must be an int, got None"),
    (_eit, dict(contrast="high"), ValueError, "contrast must be a finite number > 0, got 'high' (str)"),
    (_exploration, dict(robot=None), ArgumentTypeError, "robot must be a Khepera, got NoneType"),
    (_exploration, dict(speed=1j), ValueError, "speed must be a finite number, got 1j"),
]

# sizes past the stated limits: refused at once with the limit in the message
TOO_LARGE = [
    (_khepera, dict(image_width=20000), f"image_width must be an int in [8, {MAX_CAMERA_SIDE}]"),
    (_khepera, dict(image_height=10**5), f"image_height must be an int in [8, {MAX_CAMERA_SIDE}]"),
    (_khepera, dict(ir_rays=10**6), "ir_rays must be an int in [1, 2048]"),
    (_khepera, dict(landmarks=10**6), "landmarks must be an int in [0, 1000]"),
    (_jaco, dict(image_width=20000, image_height=20000), f"image_width must be an int in [1, {MAX_CAMERA_SIDE}]"),
    (_jaco, dict(taxel_rows=1000, taxel_columns=1000), "taxel_rows x taxel_columns must be <= 65536"),
    (_multi_joint, dict(image_height=10**5), f"image_height must be an int in [8, {MAX_CAMERA_SIDE}]"),
    (_camera, dict(width=10**5, height=10**5), f"width must be an int in [1, {MAX_CAMERA_SIDE}]"),
    (_eit, dict(mesh_size=0.002), "mesh_size must be >= 0.00"),
    (_eit, dict(electrodes=10**5), "electrodes must be an int in [4, 64]"),
]


@pytest.mark.parametrize("make,kwargs,kind,message", WRONG, ids=[f"{m.__name__}-{k}" for m, k, _, _ in WRONG])
def test_a_wrong_type_is_named(make, kwargs, kind, message):
    with pytest.raises(kind) as info:
        make(**kwargs)
    assert message in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("make,kwargs,message", TOO_LARGE, ids=[f"{m.__name__}-{k}" for m, k, _ in TOO_LARGE])
def test_a_size_past_its_limit_is_refused_with_the_limit(make, kwargs, message):
    with pytest.raises(ValueError) as info:
        make(**kwargs)
    assert message in str(info.value) and "(" in str(info.value)  # the limit's reason, in parentheses


def test_the_defaults_lie_inside_the_limits():
    # a default outside a limit would be refused here, as a user's value is
    built = [make() for make in (_khepera, _camera, _sensor, _skin, _exploration)]
    assert [type(b).__name__ for b in built] == ["KheperaWorld", "PinholeCamera", "ImageSensor", "Skin",
                                                 "RandomExploration"]
