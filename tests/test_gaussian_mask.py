"""The Gaussian 2-D mask of Pugach et al. 2019 (2.2.4.1): a 2-D Gaussian of the distance to the
field's active units (a max of Gaussians, not a blur), checked against a naive loop; and the
distance to the arm's sub-pixel outline (the default), checked against analytic lines and circles."""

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
    out = GaussianMask2d(2.5, normalize=False, boundary="pixels")(field.to(device))
    torch.testing.assert_close(out.cpu(), naive(field, 2.5), **tolerance(dtype))
    torch.testing.assert_close(TF.gaussian_mask2d(field.to(device), 2.5, normalize=False, boundary="pixels"), out)


def test_peak_one_along_the_whole_arm():
    field = torch.zeros(1, 40, 60)
    field[0, 18:22, 5:55] = 1.0  # a bar: the blur it replaced read about 0.5 at its ends
    out = GaussianMask2d(10.0, boundary="pixels")(field)
    assert out[0, 18:22, 5:55].min() == 1.0
    assert float(out[0, 20, 4]) == pytest.approx(math.exp(-0.5 / 100), rel=1e-6)  # one pixel beyond the end
    assert float(out[0, 20, 0]) == pytest.approx(math.exp(-0.5 * 25 / 100), rel=1e-6)


def test_a_point_spreads_as_one_gaussian_and_zero_stays_zero():
    field = torch.zeros(1, 30, 30)
    field[0, 15, 15] = 0.5
    out = GaussianMask2d(3.0, boundary="pixels")(field)  # normalised: the peak reads 1
    assert float(out.max()) == 1.0 and float(out[0, 15, 18]) == pytest.approx(math.exp(-0.5), rel=1e-6)
    assert out[0, 15, 25] == 0  # beyond 3 sigma
    assert GaussianMask2d(2.0)(torch.zeros(2, 10, 10)).abs().max() == 0


def test_errors():
    with pytest.raises(ValueError, match="sigma must be > 0"):
        TF.gaussian_mask2d(torch.zeros(1, 4, 4), 0.0)
    with pytest.raises(ValueError, match=r"field"):
        TF.gaussian_mask2d(torch.zeros(4, 4), 1.0)


def _grid(h, w):
    return torch.meshgrid(torch.arange(h, dtype=torch.float64), torch.arange(w, dtype=torch.float64), indexing="ij")


def test_contour_of_a_smooth_bump_lies_on_its_circle():
    """The 0.5 contour of exp(-r^2 / (2 s^2)) is the circle r = s sqrt(2 ln 2): every segment's
    end lies on it to the linear interpolation's error (< 0.05 px at s = 6)."""
    ys, xs = _grid(40, 50)
    field = torch.exp(-((xs - 24.3) ** 2 + (ys - 19.6) ** 2) / (2 * 36.0))[None]
    segments, sample = TF.fields.contour_segments(field, 0.5)
    radius = ((segments - torch.tensor([24.3, 19.6], dtype=torch.float64)) ** 2).sum(-1).sqrt()
    assert segments.shape[0] > 40 and (sample == 0).all()
    assert float((radius - 6.0 * math.sqrt(2 * math.log(2))).abs().max()) < 0.05


def test_distance_to_the_contour_of_a_ramp_is_the_distance_to_its_line(dtype):
    """A linear field's contour is exactly its line (linear interpolation is exact there)."""
    ys, xs = _grid(30, 40)
    n = torch.tensor([math.cos(0.7), math.sin(0.7)], dtype=torch.float64)
    signed = (xs - 19.2) * n[0] + (ys - 14.9) * n[1]
    distance = TF.fields.distance_to_contour(signed[None].to(dtype), 0.0)[0].double()
    foot_x, foot_y = xs - signed * n[0], ys - signed * n[1]  # where the line is inside the grid
    inside = (foot_x >= 0) & (foot_x <= 39) & (foot_y >= 0) & (foot_y <= 29)
    torch.testing.assert_close(distance[inside], signed.abs()[inside], **tolerance(dtype))
    assert torch.isinf(TF.fields.distance_to_contour(torch.zeros(1, 5, 5, dtype=dtype), 0.5)).all()


@pytest.mark.parametrize("angle_deg", [8.0, 30.0, 52.5, 81.0])
def test_contour_mask_follows_a_digitised_edge(angle_deg):
    """A half-plane digitised on the pixel grid (the binary schema's edge): the mask reads
    exp(-d^2 / (2 sigma^2)) with d the distance to the true line within 0.35 px from 2 to 8 px
    off it (the pixel mask: d is the distance to pixel centres, off by up to half a pixel and
    more), 1 on the half-plane."""
    ys, xs = _grid(60, 80)
    t = math.radians(angle_deg)
    signed = (xs - 40.3) * math.cos(t) + (ys - 30.7) * math.sin(t)
    binary = (signed <= 0).to(torch.float64)[None]
    mask = GaussianMask2d(10.0)(binary)[0]
    near = (signed > 2) & (signed < 8) & ((xs - 40.3).abs() < 20) & ((ys - 30.7).abs() < 20)
    d = torch.sqrt(-2 * 100.0 * torch.log(mask[near]))
    assert float((d - signed[near]).abs().max()) < 0.35
    assert (mask[signed <= -1] == 1).all()


def test_contour_mask_is_one_along_the_whole_bar():
    field = torch.zeros(1, 40, 60)
    field[0, 16:24, 5:55] = 1.0
    out = GaussianMask2d(10.0)(field)
    assert float(out[0, 16:24, 5:55].min()) >= 0.99  # its corners rounded by the 2 px blur: within 1 px
    # 2.5 px beyond the end: a digitised region's edge lies half a pixel beyond its last pixel centre
    assert float(out[0, 20, 2]) == pytest.approx(math.exp(-0.5 * 2.5**2 / 100), abs=0.005)
    assert out[0, 20, 0] < out[0, 20, 2] < 1 and GaussianMask2d(2.0)(torch.zeros(2, 10, 10)).abs().max() == 0
    with pytest.raises(ValueError, match="boundary must be one of"):
        GaussianMask2d(2.0, boundary="nearest")


def test_contour_mask_keeps_a_line_thinner_than_its_blur():
    """A 1 px line (a held tool's map) vanishes under the 2 px blur; its pixels keep their
    Gaussians, so the line reads 1 and the mask spreads around it as the pixel mask does."""
    field = torch.zeros(1, 40, 60)
    field[0, 20, 10:50] = 1.0
    out, pixels = GaussianMask2d(5.0)(field), GaussianMask2d(5.0, boundary="pixels")(field)
    assert (out[0, 20, 10:50] == 1).all()
    torch.testing.assert_close(out, pixels)
