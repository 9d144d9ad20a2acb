"""The Gabor filter bank: kernels against their formula, magnitudes against an explicit sum,
orientation/wavelength selectivity, pooling, module == function, bad input."""

import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from torchgf.vision.gabor import GaborFilterBank, gabor_kernels, gabor_magnitudes


def _kernel_by_hand(lam, theta, sigma_factor, size):
    """The complex kernel from its formula, in numpy (independent of the torch code)."""
    half = size // 2
    y, x = np.mgrid[-half:half + 1, -half:half + 1].astype(float)
    xr = x * math.cos(theta) + y * math.sin(theta)
    yr = -x * math.sin(theta) + y * math.cos(theta)
    env = np.exp(-(xr**2 + yr**2) / (2 * (sigma_factor * lam) ** 2))
    env /= env.sum()
    real = env * np.cos(2 * math.pi * xr / lam)
    real -= env * real.sum() / env.sum()
    return real, env * np.sin(2 * math.pi * xr / lam)


class TestKernels:
    def test_shape_order_and_formula(self):
        k = gabor_kernels((4.0, 8.0), 3, sigma_factor=0.5, dtype=torch.float64)
        size = 2 * math.ceil(3 * 0.5 * 8.0) + 1
        assert k.shape == (6, 2, size, size)
        for i, (lam, o) in enumerate([(4.0, 0), (4.0, 1), (4.0, 2), (8.0, 0), (8.0, 1), (8.0, 2)]):
            real, imag = _kernel_by_hand(lam, math.pi * o / 3, 0.5, size)
            np.testing.assert_allclose(k[i, 0].numpy(), real, atol=1e-12)
            np.testing.assert_allclose(k[i, 1].numpy(), imag, atol=1e-12)

    def test_real_part_is_zero_mean(self):
        k = gabor_kernels((5.0, 9.0), 4, dtype=torch.float64)
        assert k[:, 0].sum(dim=(-1, -2)).abs().max() < 1e-12

    @pytest.mark.parametrize("kwargs, match", [
        ({"wavelengths": []}, "wavelengths"), ({"wavelengths": [2.0]}, "wavelengths"),
        ({"n_orientations": 0}, "n_orientations"), ({"size": 8}, "size"), ({"sigma_factor": 0}, "sigma_factor")])
    def test_bad_arguments(self, kwargs, match):
        args = {"wavelengths": [4.0], "n_orientations": 2, **kwargs}
        with pytest.raises(ValueError, match=match):
            gabor_kernels(args.pop("wavelengths"), args.pop("n_orientations"), **args)


class TestMagnitudes:
    def test_against_an_explicit_sum(self):
        torch.manual_seed(0)
        image = torch.rand(1, 1, 40, 48, dtype=torch.float64)
        k = gabor_kernels((6.0,), 2, size=11, dtype=torch.float64)
        out = gabor_magnitudes(image, k, stride=4)
        assert out.shape == (1, 2, 10, 12)
        padded = np.pad(image[0, 0].numpy(), 5, mode="reflect")
        for f in range(2):
            for i, j in [(3, 4), (5, 7), (9, 11)]:  # grid point (i, j) sits on pixel (4 i, 4 j)
                patch = padded[4 * i:4 * i + 11, 4 * j:4 * j + 11]
                re = (patch * k[f, 0].numpy()).sum()
                im = (patch * k[f, 1].numpy()).sum()
                assert out[0, f, i, j].item() == pytest.approx(math.hypot(re, im), rel=1e-10)

    def test_uniform_image_gives_no_response(self):
        out = gabor_magnitudes(torch.full((2, 32, 32), 0.7, dtype=torch.float64),
                               gabor_kernels((4.0, 8.0), 4, dtype=torch.float64), stride=4)
        assert out.abs().max() < 1e-12

    def test_a_grating_excites_the_matching_filter_most(self):
        x = torch.arange(64, dtype=torch.float64)
        grating = 0.5 + 0.5 * torch.cos(2 * math.pi * x / 8.0)  # varies along x: theta = 0
        image = grating.expand(48, 64)[None]
        k = gabor_kernels((4.0, 8.0, 16.0), 4, dtype=torch.float64)
        out = gabor_magnitudes(image, k, stride=8)[0, :, 2:4, 2:6].mean(dim=(-1, -2))
        assert int(out.argmax()) == 4  # wavelength 8 (second group), orientation 0
        # the magnitude is phase-invariant: shifting the grating by a quarter period changes nothing
        shifted = (0.5 + 0.5 * torch.cos(2 * math.pi * (x + 2) / 8.0)).expand(48, 64)[None]
        out2 = gabor_magnitudes(shifted, k, stride=8)[0, 4, 2:4, 2:6]
        torch.testing.assert_close(out2, gabor_magnitudes(image, k, stride=8)[0, 4, 2:4, 2:6], rtol=0.02, atol=1e-6)

    def test_pooling_is_the_mean_over_grid_blocks(self):
        torch.manual_seed(1)
        image = torch.rand(2, 1, 48, 64)
        k = gabor_kernels((8.0,), 2)
        fine = gabor_magnitudes(image, k, stride=4)
        torch.testing.assert_close(gabor_magnitudes(image, k, stride=4, pool=4), F.avg_pool2d(fine, 4))

    @pytest.mark.parametrize("image, match", [
        (torch.rand(48, 64), "images"), (torch.rand(1, 3, 48, 64), "grey"),
        (torch.zeros(1, 48, 64, dtype=torch.long), "floating")])
    def test_bad_images(self, image, match):
        with pytest.raises((ValueError, TypeError), match=match):
            gabor_magnitudes(image, gabor_kernels((4.0,), 2), stride=4)

    def test_no_value_check_on_the_forward_path(self):
        """Images are checked for NaN where sensor data enters the model (SpatialLearningModel.sense),
        not in the filter bank: NaN in, NaN out, no host synchronisation."""
        out = gabor_magnitudes(torch.full((1, 48, 64), float("nan")), gabor_kernels((4.0,), 2), stride=4)
        assert torch.isnan(out).all()


class TestGaborFilterBank:
    def test_module_equals_function_and_feature_length(self):
        bank = GaborFilterBank((8.0, 16.0), 4, stride=4, pool=4)
        image = torch.rand(3, 48, 64)
        torch.testing.assert_close(bank(image), gabor_magnitudes(image, bank.kernels, 4, 4))
        assert bank.features(image).shape == (3, bank.n_features(48, 64)) == (3, 8 * 3 * 4)

    def test_state_dict_and_dtype(self):
        bank = GaborFilterBank((6.0,), 2, stride=2).double()
        assert bank.kernels.dtype == torch.float64
        fresh = GaborFilterBank((6.0,), 2, stride=2).double()
        fresh.load_state_dict(bank.state_dict())
        torch.testing.assert_close(fresh.kernels, bank.kernels)
        assert "stride=2" in repr(bank)


# -- boundary fuzzing: only named errors, and nothing that passes the checks leaves non-finite weights
from fuzz_strategies import FUZZ, call, no_non_finite, shaped, special, tensors  # noqa: E402
from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from torchgf.vision.gabor import GaborFilterBank  # noqa: E402




@FUZZ
@given(data=st.data())
def test_fuzz_gabor_bank(data):
    bank = GaborFilterBank()
    image = data.draw(st.one_of(tensors(), shaped((None, 1, 16, 16)), shaped((None, 12, 20))))
    out = call(bank, image)
    if out is not None:
        assert out.shape[0] == image.shape[0]
        if no_non_finite(image):
            assert bool(torch.isfinite(out).all())
