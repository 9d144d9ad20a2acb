"""Neural-field helpers: Gaussian bump, winner-take-all, mean-field filter, Gaussian mask."""

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

import torchgf.functional as TF
from torchgf.nn import GaussianField2d, GaussianMask2d, MeanFieldFilter, WinnerTakeAll


class TestGaussianField2d:
    def test_peak_and_value(self):
        field = GaussianField2d(120, 160, sigma=4.0)(torch.tensor([[30.0, 100.0]]))
        assert field.shape == (1, 120, 160)
        assert field[0, 100, 30] == 1.0  # row y=100, column x=30
        torch.testing.assert_close(field[0, 100, 34], torch.exp(torch.tensor(-16.0 / 32.0)))

    def test_bad_input(self):
        with pytest.raises(ValueError, match=r"coords must have shape \(B, 2\)"):
            GaussianField2d(4, 4, 1.0)(torch.rand(3))
        with pytest.raises(ValueError, match="sigma must be > 0"):
            GaussianField2d(4, 4, 0.0)


class TestWinnerTakeAll:
    def test_hard_winner_and_coords(self):
        field = torch.zeros(2, 5, 7)
        field[0, 3, 6] = 2.0
        field[1, 0, 1] = 1.0
        out = WinnerTakeAll()(field)
        assert out.winners.sum((1, 2)).tolist() == [1.0, 1.0]
        assert out.coords.tolist() == [[6.0, 3.0], [1.0, 0.0]]
        assert out.value.tolist() == [2.0, 1.0]

    def test_ties_are_deterministic_row_major(self):
        field = torch.ones(1, 3, 3)
        assert WinnerTakeAll()(field).coords.tolist() == [[0.0, 0.0]]
        field = torch.zeros(1, 3, 3)
        field[0, 1, 2] = field[0, 2, 0] = 5.0
        assert WinnerTakeAll()(field).coords.tolist() == [[2.0, 1.0]]

    def test_soft_approaches_hard_at_low_temperature(self):
        field = TF.gaussian_field2d(torch.tensor([[10.0, 4.0]]), 12, 16, 1.5)
        soft = WinnerTakeAll("soft", temperature=0.01)(field)
        torch.testing.assert_close(soft.coords, torch.tensor([[10.0, 4.0]]), atol=1e-3, rtol=0)
        assert torch.allclose(soft.winners.sum((1, 2)), torch.ones(1))

    def test_soft_gradcheck(self):
        field = torch.rand(2, 3, 4, dtype=torch.float64, requires_grad=True)
        assert torch.autograd.gradcheck(lambda f: TF.winner_take_all(f, mode="soft", temperature=0.5).coords, (field,))

    def test_errors(self):
        with pytest.raises(ValueError, match=r"field must have shape \(B, H, W\)"):
            WinnerTakeAll()(torch.rand(4, 4))
        with pytest.raises(ValueError, match="mode must be"):
            WinnerTakeAll("medium")
        with pytest.raises(ValueError, match="non-finite"):
            WinnerTakeAll()(torch.full((1, 2, 2), float("inf")))


@settings(max_examples=200, deadline=None)
@given(b=st.integers(1, 4), h=st.integers(1, 9), w=st.integers(1, 9), seed=st.integers(0, 10_000), levels=st.integers(1, 4))
def test_property_hard_wta_exactly_one_winner_at_a_maximum(b, h, w, seed, levels):
    gen = torch.Generator().manual_seed(seed)
    field = torch.randint(levels, (b, h, w), generator=gen).float()  # few levels: many ties
    out = TF.winner_take_all(field)
    assert out.winners.sum((1, 2)).tolist() == [1.0] * b
    x, y = out.coords[:, 0].long(), out.coords[:, 1].long()
    assert torch.equal(field[torch.arange(b), y, x], field.flatten(1).amax(1))
    assert torch.equal(out.winners[torch.arange(b), y, x], torch.ones(b))


class TestMeanFieldFilter:
    def test_mean_against_naive(self):
        torch.manual_seed(0)
        field = torch.rand(1, 8, 9)
        smoothed = MeanFieldFilter(3, threshold=None)(field)
        # an interior unit: the plain mean of its 3 x 3 neighbourhood
        torch.testing.assert_close(smoothed[0, 4, 5], field[0, 3:6, 4:7].mean())

    def test_removes_isolated_noise_keeps_blob(self):
        field = torch.zeros(1, 20, 20)
        field[0, 5:15, 5:15] = 1.0
        field[0, 1, 18] = 1.0  # an isolated noisy unit
        out = MeanFieldFilter(5, threshold=0.5)(field)
        assert out[0, 1, 18] == 0 and out[0, 10, 10] == 1
        assert set(out.unique().tolist()) <= {0.0, 1.0}

    def test_errors(self):
        with pytest.raises(ValueError, match="odd positive"):
            MeanFieldFilter(4)


class TestGaussianMask2d:
    def test_spreads_and_normalises(self):
        field = torch.zeros(1, 30, 30)
        field[0, 15, 15] = 1.0
        out = GaussianMask2d(sigma=3.0)(field)
        assert out.max() == pytest.approx(1.0)
        assert out[0, 15, 18] == pytest.approx(float(torch.exp(torch.tensor(-0.5))), rel=2e-2)
        assert out[0, 15, 15] > out[0, 15, 20] > out[0, 15, 23] > 0
        assert out[0, 15, 27] == 0  # beyond the 3-sigma kernel

    def test_zero_field_stays_zero(self):
        assert GaussianMask2d(2.0)(torch.zeros(2, 10, 10)).abs().max() == 0
