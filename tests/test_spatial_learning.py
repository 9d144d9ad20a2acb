"""SpatialLearningModel without the simulator: made-up images and IR readings, state_dict round
trips of the grown model, gain control, the fused step against the modules one by one."""

import pytest
import torch

from torchgf.models import SpatialLearningModel
from torchgf.vision.gabor import GaborFilterBank


def _synthetic_model(n_places=5, views=3):
    """The model fed with made-up images and IR readings: no simulator."""
    torch.manual_seed(0)
    model = SpatialLearningModel(48, 64)
    for k in range(n_places):
        images = torch.rand(views, 48, 64) * 0.6
        ir = torch.zeros(views, 8)
        ir[:, k % 8] = 200.0 * (k % 2)
        feats, prox, _ = model.sense(images, ir)
        model.create_place(feats, prox, torch.tensor([0.1 * k, -0.05 * k]))
    for _ in range(3):
        feats, prox, bright = model.sense(torch.rand(1, 48, 64), torch.full((1, 8), 150.0))
        model.explore_step(feats, prox, float(bright), torch.tensor([0.1, 0.0]))
    return model


def test_model_without_the_simulator_and_state_dict_round_trip():
    model = _synthetic_model()
    assert model.place_cells.n_cells == 15 and model.path_integration.n_cells == 5
    model.calibrate_reward(torch.tensor([[0.0, 0.0], [0.2, -0.1]]))
    gen = torch.Generator().manual_seed(0)
    feats, prox, bright = model.sense(torch.rand(2, 48, 64), torch.full((2, 8), 100.0))
    gates, emitted, reward = model.learning_step(feats, prox, bright, gen)
    assert gates.shape == emitted.shape == (2, 2) and reward.shape == (2,)

    fresh = SpatialLearningModel(48, 64)
    fresh.load_state_dict(model.state_dict())
    a, b = model.step(feats, prox, bright), fresh.step(feats, prox, bright)
    for x, y in zip(a, b):
        torch.testing.assert_close(x, y)
    torch.testing.assert_close(fresh.decode(fresh.place_code(b, b.gates)), model.decode(model.place_code(a, a.gates)))

    # .to() moves every buffer (the cached read-outs follow); float64 gives the same numbers
    double = SpatialLearningModel(48, 64).double()
    double.load_state_dict(model.state_dict())
    c = double.step(feats.double(), prox.double(), bright.double())
    assert c.gates.dtype == torch.float64
    torch.testing.assert_close(c.visual_term.float(), a.visual_term, atol=1e-5, rtol=1e-4)
    fresh.reset_state()
    assert fresh.place_cells.n_cells == 0 and fresh.view_cells.n_cells == 0


def test_gain_control_makes_the_view_features_independent_of_the_illumination():
    """The Gabor bank sees the image over its mean brightness; rV is the raw mean brightness."""
    model = _synthetic_model()
    torch.manual_seed(1)
    image = torch.rand(1, 48, 64, dtype=torch.float64) * 0.6 + 0.2
    ir = torch.zeros(1, 8)
    model = model.double()
    lit, _, lit_brightness = model.sense(image, ir)
    dim, _, dim_brightness = model.sense(0.2 * image, ir)
    torch.testing.assert_close(dim, lit)
    assert dim_brightness.item() == pytest.approx(0.2 * float(image.mean()))
    g = model.gabor
    bank = GaborFilterBank(g.wavelengths, g.n_orientations, g.stride, g.pool, dtype=torch.float64)
    torch.testing.assert_close(lit, bank.features(image / image.mean()))
    model.gain_control = False  # the raw image: magnitudes scale with the brightness
    torch.testing.assert_close(model.sense(0.2 * image, ir)[0], 0.2 * model.sense(image, ir)[0])


def test_the_models_fused_step_equals_the_modules_one_by_one():
    model = _synthetic_model()
    feats, prox, bright = model.sense(torch.rand(2, 48, 64), torch.full((2, 8), 120.0))
    out = model.step(feats, prox, bright)
    vc, tc = model.view_cells(feats), model.tactile_cells(prox)
    sc = model.colliculus(vc, tc)
    from torchgf.nn.gating import gating_inputs

    torch.testing.assert_close(out.inputs, gating_inputs(*sc, bright, prox))
    visual, tactile = model.place_cells.terms(vc, tc)
    torch.testing.assert_close(out.visual_term, visual)
    torch.testing.assert_close(out.tactile_term, tactile)
    torch.testing.assert_close(model.place_code(out, out.gates), model.place_cells(vc, tc, out.gates))
    with pytest.raises(ValueError, match="scaled to"):
        model.step(feats, prox * 10, bright)
    with pytest.raises(ValueError, match="non-finite"):
        model.step(feats * float("nan"), prox, bright)
