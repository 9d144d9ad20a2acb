"""The Gaussian 2-D mask of Pugach et al. 2019 (2.2.4.1): a 2-D Gaussian of the distance to the
field's active units (a max of Gaussians, not a blur), checked against a naive loop."""

import math

import pytest
import torch
from conftest import tolerance

import torchgf.functional as TF
from torchgf.nn import GaussianMask2d


def naive(field, sigma):
    B, H, W = field.shape
    ys, xs = torch.meshgrid(torch.arange(H, dtype=field.dtype), torch.arange(W, dtype=field.dtype), indexing="ij")
    r = int(3 * sigma)
    out = torch.zeros_like(field)
    for b, y, x in field.nonzero().tolist():
        g = torch.exp(-0.5 * ((ys - y) ** 2 + (xs - x) ** 2) / sigma**2) * ((ys - y).abs() <= r) * ((xs - x).abs() <= r)
        out[b] = torch.maximum(out[b], field[b, y, x] * g)
    return out


def test_matches_the_naive_max_of_gaussians(device, dtype):
    gen = torch.Generator().manual_seed(0)
    field = (torch.rand(2, 17, 23, generator=gen) > 0.93).to(dtype) * torch.rand(2, 17, 23, generator=gen).to(dtype)
    out = GaussianMask2d(2.5, normalize=False)(field.to(device))
    torch.testing.assert_close(out.cpu(), naive(field, 2.5), **tolerance(dtype))
    torch.testing.assert_close(TF.gaussian_mask2d(field.to(device), 2.5, normalize=False), out)


def test_peak_one_along_the_whole_arm():
    field = torch.zeros(1, 40, 60)
    field[0, 18:22, 5:55] = 1.0  # a bar: the blur it replaced read about 0.5 at its ends
    out = GaussianMask2d(10.0)(field)
    assert out[0, 18:22, 5:55].min() == 1.0
    assert float(out[0, 20, 4]) == pytest.approx(math.exp(-0.5 / 100), rel=1e-6)  # one pixel beyond the end
    assert float(out[0, 20, 0]) == pytest.approx(math.exp(-0.5 * 25 / 100), rel=1e-6)


def test_a_point_spreads_as_one_gaussian_and_zero_stays_zero():
    field = torch.zeros(1, 30, 30)
    field[0, 15, 15] = 0.5
    out = GaussianMask2d(3.0)(field)  # normalised: the peak reads 1
    assert float(out.max()) == 1.0 and float(out[0, 15, 18]) == pytest.approx(math.exp(-0.5), rel=1e-6)
    assert out[0, 15, 25] == 0  # beyond 3 sigma
    assert GaussianMask2d(2.0)(torch.zeros(2, 10, 10)).abs().max() == 0


def test_errors():
    with pytest.raises(ValueError, match="sigma must be > 0"):
        TF.gaussian_mask2d(torch.zeros(1, 4, 4), 0.0)
    with pytest.raises(ValueError, match=r"field"):
        TF.gaussian_mask2d(torch.zeros(4, 4), 1.0)
