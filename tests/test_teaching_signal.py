"""The contact-point teaching signal (experiment.learning.teaching=contact_point): where the ball
meets the skin, estimated from the ball's blob, the felt taxels and the current body schema,
checked against hand computations and against the simulator's true taxel pixels."""

import math

import pytest
import torch

from torchgf.experiments.teaching_signal import check_teaching, contact_points, felt_angle, teaching_points
from torchgf.models.body_schema import BodySchema


@pytest.mark.parametrize("mode", ["sparse", "full", "factored"])
def test_body_schema_at_reads_the_whole_field_at_the_given_pixels(mode):
    torch.manual_seed(0)
    model = BodySchema(6, 12, 16, n_motor_units=20, mode=mode, rank=4)
    for p in model.arm_in_eye.parameters():
        torch.nn.init.uniform_(p, -1, 1)
    angles = torch.tensor([3.0, 47.5, 99.0])
    pixels = torch.randint(0, 12 * 16, (3, 9))
    expected = model.body_schema(angles).flatten(1).gather(1, pixels)
    torch.testing.assert_close(model.body_schema_at(angles, pixels), expected, rtol=1e-5, atol=1e-5)


def test_body_schema_at_refuses_pixels_outside_the_field():
    model = BodySchema(6, 12, 16, n_motor_units=20)
    with pytest.raises(ValueError, match="must index the 12 x 16 field"):
        model.body_schema_at(torch.tensor([10.0]), torch.tensor([[0, 192]]))
    with pytest.raises(ValueError, match="long indices"):
        model.body_schema_at(torch.tensor([10.0, 20.0]), torch.tensor([[0, 1]]))


def test_felt_angle_is_the_activation_weighted_circular_mean():
    phi = torch.tensor([0.0, math.pi / 2, math.pi, -math.pi / 2])
    touch = torch.tensor([[0.0, 0.8, 0.0, 0.0], [0.5, 0.5, 0.0, 0.0], [0.0, 0.0, 0.0, 0.01]])
    got = felt_angle(touch, phi, threshold=0.05)
    assert got[0].item() == pytest.approx(math.pi / 2)
    assert got[1].item() == pytest.approx(math.pi / 4)
    assert math.isnan(got[2].item())  # nothing above the threshold: nothing felt


class BandSchema(BodySchema):
    """A stand-in body schema: 1 on rows 50-59 of a 100 x 160 field, 0 elsewhere, at every angle."""

    def body_schema_at(self, angle_deg, pixels):
        return ((pixels // self.width >= 50) & (pixels // self.width < 60)).to(torch.float32)


def test_the_contact_point_is_r_sin_phi_from_the_centre_toward_the_schema():
    model = BandSchema(4, 100, 160, teaching_sigma_px=2.0)
    phi = torch.tensor([0.0, math.pi / 6, -math.pi / 6, math.pi / 2])
    # a ball of radius 2 px (area 4 pi) above the band, felt at 30 degrees; the same ball below it
    # felt at -30 degrees; one felt at 90 degrees; one with nothing felt; one not seen
    px = torch.tensor([[80.0, 47.0], [80.0, 62.0], [30.0, 48.0], [80.0, 47.0], [float("nan"), float("nan")]])
    area = torch.full((5,), 4 * math.pi)
    touch = torch.tensor([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0], [0.0] * 4, [0.0, 1.0, 0, 0]])
    got = contact_points(model, torch.full((5,), 30.0), px, area, touch, phi)
    torch.testing.assert_close(got[0], torch.tensor([80.0, 48.0]))  # 2 sin 30 = 1 px down, toward the band
    torch.testing.assert_close(got[1], torch.tensor([80.0, 61.0]))  # 1 px up, toward the band
    torch.testing.assert_close(got[2], torch.tensor([30.0, 50.0]))  # 2 sin 90 = 2 px
    torch.testing.assert_close(got[3], px[3])  # no touch felt: the centre
    assert torch.isnan(got[4]).all()


def test_an_empty_schema_teaches_the_centre_and_the_paper_signal_is_the_centre():
    model = BodySchema(4, 100, 160)  # HE starts at zero: nothing learned yet
    px, area = torch.tensor([[80.0, 47.0]]), torch.tensor([4 * math.pi])
    touch, phi = torch.tensor([[1.0, 0.0, 0.0, 0.0]]), torch.tensor([math.pi / 4, 0.0, 0.0, 0.0])
    assert torch.equal(contact_points(model, torch.tensor([30.0]), px, area, touch, phi), px)
    assert teaching_points("target_centre", model, torch.tensor([30.0]), px, area, touch, phi) is px
    with pytest.raises(ValueError, match="teaching must be one of"):
        check_teaching("ball_centre")


def test_with_a_true_schema_the_contact_estimate_lands_nearer_the_touched_taxel_than_the_centre():
    """The simulator's skin silhouette as the schema and its taxel pixels as the truth: at the
    side touches (|phi| >= 30 degrees, where the ball's centre stands off the skin in the image)
    the estimate is nearer the touched taxel than the centre the paper teaches."""
    from torchgf.experiments import jaco_setup, touch_stream
    from torchgf.sim.jaco.world import JacoSkinWorld
    from torchgf.vision.color import locate_target

    g = torch.Generator().manual_seed(3)
    with JacoSkinWorld(seed=0) as world:
        settings = jaco_setup.LearningSettings()
        model = jaco_setup.make_model(jaco_setup.ModelConfig, world, settings, torch.device("cpu"))
        side = [int(k) for k in touch_stream.touchable_taxels(world, 50.0) if abs(float(world.skin.taxel_phi[k])) >= math.radians(30)]
        centre_err, contact_err = [], []
        for _ in range(12):
            angle = float(torch.rand((), generator=g)) * 100
            world.set_arm_angle(angle)
            k = side[int(torch.randint(len(side), (), generator=g))]
            world.touch_taxel(k)
            obs = world.observe()
            where = locate_target(obs.rgb, world.target_colour)
            world.hide_target()
            silhouette = world.skin_silhouette().clone().float().flatten()
            model.body_schema_at = lambda a, pix, s=silhouette: s[pix]
            got = contact_points(model, torch.tensor([angle]), where.coords.float(), where.area.float(),
                                 obs.skin[None].float(), world.skin.taxel_phi)
            truth = world.taxel_pixels()[k].float()
            centre_err.append(float((where.coords[0].float() - truth).norm()))
            contact_err.append(float((got[0] - truth).norm()))
    centre, contact = torch.tensor(centre_err).median(), torch.tensor(contact_err).median()
    assert contact < 0.5 * centre, (contact, centre)


class DiagonalBandSchema(BodySchema):
    """A stand-in body schema: 1 within 5 px of the line x = y, at every angle."""

    def body_schema_at(self, angle_deg, pixels):
        x, y = (pixels % self.width).double(), (pixels // self.width).double()
        return ((x - y).abs() / math.sqrt(2) <= 5).to(torch.float32)


def test_the_contact_point_moves_across_a_diagonal_arm():
    """A ball beside a diagonal arm, felt at 90 degrees: the contact is one apparent radius from
    its centre, perpendicular to the arm's axis (the schema's minor axis in the window)."""
    model = DiagonalBandSchema(2, 160, 160, teaching_sigma_px=2.0)
    normal = torch.tensor([1.0, -1.0]) / math.sqrt(2)  # from the arm's axis toward the ball
    centre = torch.tensor([[80.0, 80.0]]) + 6.5 * normal
    got = contact_points(model, torch.tensor([30.0]), centre, torch.tensor([4 * math.pi]), torch.tensor([[1.0, 0.0]]),
                         torch.tensor([math.pi / 2, 0.0]))
    torch.testing.assert_close(got[0], centre[0] - 2.0 * normal, atol=1e-4, rtol=0)
