"""Neural-field helpers: Gaussian bump, winner-take-all, mean-field filter, Gaussian mask."""

import copy
import math

import pytest
import torch
from fuzz_strategies import FUZZ, call, shaped, tensors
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
        for bad in (0.0, float("inf"), float("nan"), -1.0):
            with pytest.raises(ValueError, match=r"sigma \(pixels\) must (be a finite number|lie in \(0, inf\))"):
                GaussianField2d(4, 4, bad)
        with pytest.raises(ValueError, match="height must be an int"):
            GaussianField2d(0, 4, 1.0)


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
        for bad in (0.0, float("inf"), float("nan")):
            with pytest.raises(ValueError, match=r"temperature must (be a finite number|lie in \(0, inf\))"):
                WinnerTakeAll("soft", temperature=bad)

    def test_nan_in_nan_out(self):
        """No value check in the forward: a NaN unit wins (torch's argmax) and reads NaN; the
        other samples are untouched."""
        field = torch.rand(2, 3, 4)
        field[1, 2, 1] = float("nan")
        out = WinnerTakeAll()(field)
        assert out.coords[1].tolist() == [1.0, 2.0] and bool(out.value[1].isnan())
        torch.testing.assert_close(out.coords[0], WinnerTakeAll()(field[:1]).coords[0])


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
        with pytest.raises(ValueError, match="threshold must be a finite number"):
            MeanFieldFilter(3, threshold=float("nan"))


class TestGaussianMask2d:
    def test_spreads_and_normalises(self):
        field = torch.zeros(1, 30, 30)
        field[0, 15, 15] = 1.0
        out = GaussianMask2d(sigma=3.0, boundary="pixels")(field)
        assert out.max() == pytest.approx(1.0)
        assert out[0, 15, 18] == pytest.approx(float(torch.exp(torch.tensor(-0.5))), rel=2e-2)
        assert out[0, 15, 15] > out[0, 15, 20] > out[0, 15, 23] > 0
        assert out[0, 15, 27] == 0  # beyond the 3-sigma kernel

    def test_zero_field_stays_zero(self):
        assert GaussianMask2d(2.0)(torch.zeros(2, 10, 10)).abs().max() == 0


def _field_modules():
    return torch.nn.ModuleDict({"bump": GaussianField2d(12, 16, 2.0), "wta": WinnerTakeAll(),
                                "soft": WinnerTakeAll("soft", temperature=0.1), "mean": MeanFieldFilter(3),
                                "mean_raw": MeanFieldFilter(5, threshold=None)})


def _run(m, field, coords):
    return [m["bump"](coords), *m["wta"](field), *m["soft"](field), m["mean"](field), m["mean_raw"](field)]


def _field_inputs():
    gen = torch.Generator().manual_seed(1)
    return torch.rand(2, 12, 16, generator=gen), torch.rand(2, 2, generator=gen) * torch.tensor([16.0, 12.0])


@pytest.mark.parametrize("name", ["bump", "wta", "soft", "mean", "mean_raw"])
def test_compile_fullgraph_matches_eager(name):
    module = _field_modules()[name]
    field, coords = _field_inputs()
    x = coords if name == "bump" else field
    torch._dynamo.reset()
    compiled = torch.compile(module, backend="aot_eager", fullgraph=True)
    got, want = compiled(x), module(x)
    for g, w in zip(got if isinstance(got, tuple) else (got,), want if isinstance(want, tuple) else (want,)):
        torch.testing.assert_close(g, w)


def test_on_device_gives_the_cpu_numbers(device):
    modules = _field_modules()
    field, coords = _field_inputs()
    want = _run(modules, field, coords)
    got = _run(copy.deepcopy(modules).to(device), field.to(device), coords.to(device))
    for g, w in zip(got, want):
        assert g.device.type == device.type
        torch.testing.assert_close(g.cpu(), w, rtol=1e-4, atol=1e-5)


@FUZZ
@given(data=st.data())
def test_fuzz_fields(data):
    """Documented errors only; whatever passes has the field's shape."""
    field = data.draw(st.one_of(tensors(), shaped((None, 5, 6))))
    for module in (WinnerTakeAll(), WinnerTakeAll("soft", 0.5), MeanFieldFilter(3), GaussianMask2d(1.0)):
        out = call(module, field)
        if out is not None:
            assert (out.winners if isinstance(out, tuple) else out).shape == field.shape
    coords = data.draw(st.one_of(tensors(), shaped((None, 2))))
    out = call(GaussianField2d(5, 6, 1.5), coords)
    if out is not None:
        assert out.shape == (coords.shape[0], 5, 6)


class TestSubpixelWinner:
    """The winner refined over its 3 x 3 neighbourhood, against the analytic peak position."""

    @settings(max_examples=15, deadline=None)
    @given(x=st.floats(2.0, 37.0), y=st.floats(2.0, 27.0), sigma=st.floats(1.0, 6.0))
    def test_gaussian_refinement_finds_a_gaussian_peak(self, x, y, sigma):
        field = TF.gaussian_field2d(torch.tensor([[x, y]], dtype=torch.float64), 30, 40, sigma)
        coords = WinnerTakeAll(subpixel="gaussian")(field).coords
        torch.testing.assert_close(coords, torch.tensor([[x, y]], dtype=torch.float64), rtol=0, atol=1e-9)

    @settings(max_examples=15, deadline=None)
    @given(x=st.floats(1.0, 18.0), y=st.floats(1.0, 13.0), ax=st.floats(0.1, 3.0), ay=st.floats(0.1, 3.0))
    def test_parabolic_refinement_finds_a_paraboloid_vertex(self, x, y, ax, ay):
        ys, xs = torch.meshgrid(torch.arange(15.0, dtype=torch.float64), torch.arange(20.0, dtype=torch.float64), indexing="ij")
        field = (5.0 - ax * (xs - x) ** 2 - ay * (ys - y) ** 2)[None]
        coords = WinnerTakeAll(subpixel="parabolic")(field).coords
        torch.testing.assert_close(coords, torch.tensor([[x, y]], dtype=torch.float64), rtol=0, atol=1e-9)

    @settings(max_examples=15, deadline=None)
    @given(x=st.floats(3.0, 36.0), y=st.floats(3.0, 26.0), s1=st.floats(1.2, 6.0), s2=st.floats(1.2, 6.0),
           tilt=st.floats(0.0, math.pi))
    def test_gaussian2d_refinement_finds_a_tilted_gaussian_peak(self, x, y, s1, s2, tilt):
        """Exact for any 2-D Gaussian (the 3 x 3 least-squares quadratic of its logarithm)."""
        ys, xs = torch.meshgrid(torch.arange(30.0, dtype=torch.float64), torch.arange(40.0, dtype=torch.float64), indexing="ij")
        u = (xs - x) * math.cos(tilt) + (ys - y) * math.sin(tilt)
        v = -(xs - x) * math.sin(tilt) + (ys - y) * math.cos(tilt)
        field = torch.exp(-u**2 / (2 * s1**2) - v**2 / (2 * s2**2))[None]
        coords = WinnerTakeAll(subpixel="gaussian2d")(field).coords
        torch.testing.assert_close(coords, torch.tensor([[x, y]], dtype=torch.float64), rtol=0, atol=1e-8)

    def test_two_1d_fits_miss_a_tilted_peak(self):
        """The reason for the 2-D fit: along a row and a column the peak of a tilted, elongated
        Gaussian is not its centre (here 0.2 px off)."""
        ys, xs = torch.meshgrid(torch.arange(20.0, dtype=torch.float64), torch.arange(30.0, dtype=torch.float64), indexing="ij")
        u, v = (xs - 12.37) * math.cos(0.5) + (ys - 8.81) * math.sin(0.5), -(xs - 12.37) * math.sin(0.5) + (ys - 8.81) * math.cos(0.5)
        field = torch.exp(-u**2 / 18 - v**2 / 3)[None]
        want = torch.tensor([[12.37, 8.81]], dtype=torch.float64)
        assert float((WinnerTakeAll(subpixel="gaussian")(field).coords - want).norm()) > 0.2
        assert float((WinnerTakeAll(subpixel="gaussian2d")(field).coords - want).norm()) < 1e-9

    def test_whole_pixel_kept_where_no_neighbours_or_flat(self, dtype):
        field = torch.zeros(3, 5, 6, dtype=dtype)
        field[0, 0, 0] = 1.0  # corner: no neighbour on either side
        field[0, 0, 1] = 0.5
        field[1, 2, 3] = 1.0  # isolated peak on zeros: no logarithm, and a parabola through 0, 1, 0
        field[2] = 1.0  # flat: the first unit wins, and stays
        for method in ("parabolic", "gaussian", "gaussian2d"):
            out = WinnerTakeAll(subpixel=method)(field)
            whole = WinnerTakeAll()(field)
            assert torch.equal(out.winners, whole.winners) and torch.equal(out.value, whole.value)
            assert out.coords[0].tolist() == [0.0, 0.0] and out.coords[2].tolist() == [0.0, 0.0]
        assert WinnerTakeAll(subpixel="gaussian")(field).coords[1].tolist() == [3.0, 2.0]
        assert WinnerTakeAll(subpixel="gaussian2d")(field).coords[1].tolist() == [3.0, 2.0]
        assert WinnerTakeAll(subpixel="parabolic")(field).coords[1].tolist() == [3.0, 2.0]  # symmetric: offset 0

    def test_offsets_stay_within_half_a_pixel(self):
        field = torch.rand(64, 9, 11, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
        for method in ("parabolic", "gaussian"):
            whole = WinnerTakeAll()(field).coords
            assert float((WinnerTakeAll(subpixel=method)(field).coords - whole).abs().max()) <= 0.5
        whole = WinnerTakeAll()(field).coords
        assert float((WinnerTakeAll(subpixel="gaussian2d")(field).coords - whole).abs().max()) <= 1.0

    def test_bad_settings(self):
        with pytest.raises(ValueError, match="subpixel must be one of"):
            WinnerTakeAll(subpixel="cubic")
        with pytest.raises(ValueError, match="mode must be 'hard'"):
            WinnerTakeAll("soft", subpixel="gaussian")
