"""Place cells: eq. (5) against a hand computation, the idiothetic code, population-vector
decoding, the spread around the centre of mass, growth and state_dict round trips."""

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from torchgf.functional.place_cells import (allothetic_place_rate, idiothetic_place_rate, place_code_spread,
                                           population_activity, population_vector)
from torchgf.nn.place_cells import AllotheticPlaceCells, IdiotheticPlaceCells


class TestEquation5:
    def test_hand_computation(self):
        visual = torch.tensor([[0.8, 0.1]])
        tactile = torch.tensor([[0.2, 1.0]])
        gates = torch.tensor([[0.7, 0.3]])
        expected = torch.tensor([[0.7 * 0.8 + 0.3 * 0.2, 0.7 * 0.1 + 0.3 * 1.0]])
        torch.testing.assert_close(allothetic_place_rate(visual, tactile, gates), expected)
        torch.testing.assert_close(allothetic_place_rate(visual, tactile, gates[0]), expected)

    def test_place_cell_rate_from_its_synapses(self):
        cells = AllotheticPlaceCells(visual_fan_in=2, tactile_fan_in=2, min_rate=0.0)
        vc_at_creation = torch.tensor([0.9, 0.0, 0.3])  # links to VCs 0 (w 0.9) and 2 (w 0.3)
        tc_at_creation = torch.tensor([0.5, 1.0])  # links to TCs 1 (w 1.0) and 0 (w 0.5)
        cells.create(vc_at_creation, tc_at_creation, torch.tensor([0.1, -0.2]))
        vc, tc = torch.tensor([[0.4, 0.7, 1.0]]), torch.tensor([[0.6, 0.2]])
        visual = (0.9 * 0.4 + 0.3 * 1.0) / 1.2
        tactile = (1.0 * 0.2 + 0.5 * 0.6) / 1.5
        gates = torch.tensor([[0.25, 2.0]])
        assert cells(vc, tc, gates)[0, 0].item() == pytest.approx(0.25 * visual + 2.0 * tactile, rel=1e-6)
        torch.testing.assert_close(cells.active_centres, torch.tensor([[0.1, -0.2]]))

    def test_learning_moves_weights_toward_the_inputs(self):
        cells = AllotheticPlaceCells(visual_fan_in=1, tactile_fan_in=1, min_rate=0.0, lr=0.5)
        cells.create(torch.tensor([1.0]), torch.tensor([1.0]), torch.zeros(2))
        cells.learn_(torch.tensor([[0.2]]), torch.tensor([[0.6]]), torch.tensor([[1.0]]))
        assert cells.visual.weight[0, 0].item() == pytest.approx(1.0 + 0.5 * (0.2 - 1.0))
        assert cells.tactile.weight[0, 0].item() == pytest.approx(1.0 + 0.5 * (0.6 - 1.0))

    def test_errors(self):
        with pytest.raises(ValueError, match="gates"):
            allothetic_place_rate(torch.zeros(1, 3), torch.zeros(1, 3), torch.zeros(1, 3))
        with pytest.raises(ValueError, match="same shape"):
            allothetic_place_rate(torch.zeros(1, 3), torch.zeros(1, 2), torch.zeros(1, 2))


class TestIdiotheticCode:
    @pytest.mark.parametrize("batch, cells", [(1, 7), (16, 999), (3, 1000), (64, 2500)])
    def test_equals_the_difference_form(self, batch, cells, device, dtype):
        """Reference: exp(-|p - c|^2 / (2 sigma^2)) with the difference taken per pair, the form
        before the squared distance was expanded into one addmm (from 1000 cells), in the
        shared tolerance table's precision; rates stay in (0, 1]."""
        from conftest import tolerance

        gen = torch.Generator().manual_seed(batch * cells)
        position = ((torch.rand(batch, 2, generator=gen) - 0.5) * 0.8).to(device=device, dtype=dtype)
        centres = ((torch.rand(cells, 2, generator=gen) - 0.5) * 0.8).to(device=device, dtype=dtype)
        centres[0] = position[0]  # a cell centred on the agent: rate 1 up to the cancellation's rounding
        sigma = 0.06
        expected = torch.exp(-(position[:, None, :] - centres[None]).square().sum(-1) / (2 * sigma**2))
        got = idiothetic_place_rate(position, centres, sigma)
        torch.testing.assert_close(got, expected, **tolerance(dtype))
        assert bool((got >= 0).all()) and bool((got <= 1).all())  # (far cells underflow to 0)

    def test_gaussian_tuning(self):
        r = idiothetic_place_rate(torch.tensor([[0.0, 0.0]]), torch.tensor([[0.0, 0.0], [0.03, 0.04]]), 0.05)
        torch.testing.assert_close(r, torch.tensor([[1.0, math.exp(-0.0025 / (2 * 0.0025))]]))

    def test_new_locations_and_growth(self):
        code = IdiotheticPlaceCells(sigma=0.05, creation_threshold=0.5, capacity=1)
        assert code.is_new(torch.zeros(2))
        code.create(torch.zeros(2))
        half_max = 0.05 * math.sqrt(2 * math.log(2))  # where the rate falls to the threshold
        assert not code.is_new(torch.tensor([0.9 * half_max, 0.0]))
        assert code.is_new(torch.tensor([1.1 * half_max, 0.0]))
        for x in (0.1, 0.2, 0.3):
            code.create(torch.tensor([x, 0.0]))
        fresh = IdiotheticPlaceCells(sigma=0.05)
        fresh.load_state_dict(code.state_dict())
        assert fresh.n_cells == 4
        p = torch.tensor([[0.12, 0.01]])
        torch.testing.assert_close(fresh(p), code(p))


class TestReadout:
    def test_population_vector_hand_computation(self):
        centres = torch.tensor([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]])
        a = torch.tensor([[1.0, 1.0, 2.0]])
        torch.testing.assert_close(population_vector(a, centres), torch.tensor([[0.25, 1.0]]))
        # threshold 0.5: only the activity above half the peak counts -> only cell 2 (2 - 1 = 1)
        torch.testing.assert_close(population_vector(a, centres, threshold=0.5), torch.tensor([[0.0, 2.0]]))
        # silent code: the mean of the centres
        torch.testing.assert_close(population_vector(torch.zeros(1, 3), centres), centres.mean(0, keepdim=True))

    def test_spread_hand_computation(self):
        centres = torch.tensor([[-1.0, 0.0], [1.0, 0.0], [0.0, 3.0]])
        a = torch.tensor([[1.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
        spread, com = place_code_spread(a, centres)
        torch.testing.assert_close(com, torch.tensor([[0.0, 0.0], [-1.0, 0.0]]))
        torch.testing.assert_close(spread, torch.tensor([1.0, 0.0]))

    def test_population_activity(self):
        torch.testing.assert_close(population_activity(torch.tensor([[0.2, 0.4, 0.0]])), torch.tensor([0.2]))
        assert population_activity(torch.zeros(2, 0)).tolist() == [0.0, 0.0]

    @settings(max_examples=25, deadline=None)
    @given(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3))
    def test_decoding_recovers_the_position_from_a_dense_idiothetic_code(self, x, y):
        g = torch.linspace(-0.45, 0.45, 19, dtype=torch.float64)
        centres = torch.stack(torch.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
        p = torch.tensor([[x, y]], dtype=torch.float64)
        rates = idiothetic_place_rate(p, centres, 0.06)
        torch.testing.assert_close(population_vector(rates, centres), p, atol=2e-3, rtol=0)
        # the spread of a Gaussian bump sampled on a fine grid is sqrt(2) sigma
        spread, _ = place_code_spread(rates, centres)
        assert spread.item() == pytest.approx(math.sqrt(2) * 0.06, rel=0.05)

    def test_threshold_checked(self):
        with pytest.raises(ValueError, match="threshold"):
            population_vector(torch.zeros(1, 2), torch.zeros(2, 2), threshold=1.0)
        with pytest.raises(ValueError, match="centres has 3"):
            population_vector(torch.zeros(1, 2), torch.zeros(3, 2))


class TestGrownPopulation:
    def test_state_dict_round_trip_and_reset(self):
        torch.manual_seed(0)
        cells = AllotheticPlaceCells(visual_fan_in=3, tactile_fan_in=2, capacity=2)
        for k in range(7):
            cells.create(torch.rand(20), torch.rand(9), torch.tensor([0.01 * k, 0.0]))
        fresh = AllotheticPlaceCells(visual_fan_in=3, tactile_fan_in=2, capacity=1)
        fresh.load_state_dict(cells.state_dict())
        assert fresh.n_cells == 7
        vc, tc, g = torch.rand(4, 20), torch.rand(4, 9), torch.rand(4, 2)
        torch.testing.assert_close(fresh(vc, tc, g), cells(vc, tc, g))
        torch.testing.assert_close(fresh.active_centres, cells.active_centres)
        cells.reset_state()
        assert cells.n_cells == 0


class TestFastReadout:
    @pytest.mark.parametrize("threshold", [0.0, 0.5])
    def test_readout_equals_the_reference_functions(self, threshold):
        torch.manual_seed(2)
        cells = AllotheticPlaceCells(capacity=4)
        for _ in range(30):
            cells.create(torch.rand(6), torch.rand(5), torch.rand(2) - 0.5)
        rates = torch.rand(3, 30, dtype=torch.float32)
        rates[2] = 0.0  # a silent code
        position, spread, activity = cells.readout(rates, threshold)
        # the direct formulas, sample by sample
        c = cells.active_centres.double()
        for b in range(3):
            r = rates[b].double().clamp_min(0)
            a = (r - threshold * r.max()).clamp_min(0)
            a = torch.ones_like(a) if a.sum() == 0 else a
            m = (a[:, None] * c).sum(0) / a.sum()
            s = ((a * (c - m).square().sum(-1)).sum() / a.sum()).sqrt()
            torch.testing.assert_close(position[b].double(), m, atol=1e-6, rtol=1e-5)
            torch.testing.assert_close(spread[b].double(), s, atol=1e-5, rtol=1e-4)
        torch.testing.assert_close(activity, rates.mean(-1))


def test_inputs_on_another_device_are_refused_by_name():
    """A position or code on another device than the cells' centres: a ValueError naming both
    (found by the fuzz test with a meta tensor; before, torch raised deep inside the arithmetic)."""
    place = IdiotheticPlaceCells()
    place.create(torch.tensor([0.1, 0.2]))
    with pytest.raises(ValueError, match="position is on meta but centres is on cpu"):
        place(torch.zeros(3, 2, device="meta"))
    with pytest.raises(ValueError, match="activity is on meta but centres is on cpu"):
        population_vector(torch.zeros(3, 1, device="meta"), place.active_centres)


# -- boundary fuzzing: only named errors, and nothing that passes the checks leaves non-finite weights
from fuzz_strategies import FUZZ, call, no_non_finite, shaped, special, tensors  # noqa: E402
from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from torchgf.nn import SuperiorColliculus  # noqa: E402
from torchgf.nn.place_cells import AllotheticPlaceCells, IdiotheticPlaceCells  # noqa: E402




@FUZZ
@given(data=st.data())
def test_fuzz_superior_colliculus_and_place_cells(data):
    """Forwards check shapes (not values); learning refuses non-finite rates before a weight moves."""
    sc = SuperiorColliculus()
    vc = data.draw(st.one_of(tensors(), shaped((None, 5))))
    tc = data.draw(st.one_of(tensors(), shaped((None, 4))))
    out = call(sc, vc, tc)
    if out is not None:
        assert all(r.shape[0] == vc.shape[0] for r in out)
    sc.explore(torch.rand(5), torch.rand(4), 0.6, 0.4)
    before = {k: v.clone() for k, v in sc.state_dict().items()}
    if vc.ndim == 2 and tc.ndim == 2 and vc.shape[0] and tc.shape[0]:
        if call(sc.explore, vc[0], tc[0], 0.6, 0.4) is None:  # refused: nothing changed
            for k, v in sc.state_dict().items():
                assert torch.equal(v, before[k]), k
        else:
            assert no_non_finite(vc[0], tc[0]), "a non-finite rate reached the SC weights"
    place = IdiotheticPlaceCells()
    place.create(torch.tensor([0.1, 0.2]))
    pos = data.draw(st.one_of(tensors(), shaped((None, 2))))
    rates = call(place, pos)
    if rates is not None:
        assert rates.shape == (pos.shape[0], 1)
    allo = AllotheticPlaceCells(visual_fan_in=2, tactile_fan_in=2)
    allo.create(torch.rand(5), torch.rand(4), torch.tensor([0.0, 0.0]))
    gates = data.draw(st.one_of(tensors(), shaped((None, 2))))
    rates = call(allo, vc, tc, gates)
    if rates is not None:
        assert rates.shape == (vc.shape[0], 1)
    post = data.draw(st.one_of(tensors(), shaped((1, 1))))
    weights = allo.visual.weight.clone(), allo.tactile.weight.clone()
    try:
        allo.learn_(torch.rand(1, 5), torch.rand(1, 4), post)
    except (ValueError, TypeError):  # refused: nothing changed
        assert torch.equal(allo.visual.weight, weights[0]) and torch.equal(allo.tactile.weight, weights[1])
    else:
        assert no_non_finite(post), "a non-finite post_rates reached the weights"
    assert bool(torch.isfinite(allo.visual.weight).all() and torch.isfinite(allo.tactile.weight).all())


# -- issue 15: NaN targets do not poison the weights; hyper-parameters finite ----------------------

def test_learning_with_nan_post_rates_is_refused_and_changes_nothing():
    cells = AllotheticPlaceCells(visual_fan_in=2, tactile_fan_in=2)
    cells.create(torch.rand(3), torch.rand(2), torch.tensor([0.0, 0.1]))
    before = cells.visual.weight.clone(), cells.tactile.weight.clone()
    with pytest.raises(ValueError, match="post_rates holds non-finite"):
        cells.learn_(torch.rand(1, 3), torch.rand(1, 2), torch.full((1, 1), float("nan")))
    assert torch.equal(cells.visual.weight, before[0]) and torch.equal(cells.tactile.weight, before[1])
    assert bool(torch.isfinite(cells(torch.rand(1, 3), torch.rand(1, 2), torch.ones(1, 2))).all())


@pytest.mark.parametrize("bad", ["nan", "narrow"])
def test_learning_rows_checks_both_modalities_before_either_learns(bad):
    """learn_rows_ (the exploration's stretch of steps) refuses bad tactile rates before the
    visual synapses move, and otherwise equals one learn_ call per row, bit for bit."""
    torch.manual_seed(4)
    cells = AllotheticPlaceCells(visual_fan_in=2, tactile_fan_in=2)
    cells.create(torch.rand(3), torch.rand(4), torch.tensor([0.0, 0.1]))
    before = {k: v.clone() for k, v in cells.state_dict().items()}
    vc, tc, post = torch.rand(5, 3), torch.rand(5, 4), torch.rand(5, 1)
    bad_tc = tc.clone()
    bad_tc[-1, 0] = float("nan")
    with pytest.raises(ValueError, match="tc_rates"):
        cells.learn_sequence_(vc, bad_tc if bad == "nan" else tc[:, :0], post)
    assert all(torch.equal(v, cells.state_dict()[k]) for k, v in before.items())
    one = AllotheticPlaceCells(visual_fan_in=2, tactile_fan_in=2)
    one.load_state_dict(cells.state_dict())
    cells.learn_sequence_(vc, tc, post)
    for t in range(5):
        one.learn_(vc[t:t + 1], tc[t:t + 1], post[t:t + 1])
    assert all(torch.equal(v, cells.state_dict()[k]) for k, v in one.state_dict().items())
    assert not torch.equal(before["visual.weight"], cells.visual.weight)


@pytest.mark.parametrize("kwargs", [{"lr": float("nan")}, {"lr": float("inf")}, {"lr": -1.0}])
def test_allothetic_hyper_parameters_are_checked(kwargs):
    with pytest.raises(ValueError, match="lr must"):
        AllotheticPlaceCells(**kwargs)


@pytest.mark.parametrize("kwargs", [{"sigma": float("nan")}, {"sigma": float("inf")}, {"creation_threshold": 1.0}])
def test_idiothetic_hyper_parameters_are_checked(kwargs):
    with pytest.raises(ValueError, match="must"):
        IdiotheticPlaceCells(**kwargs)


def test_a_locations_place_cells_at_once_equal_one_by_one():
    """create with (S, N) rates: the S cells (synapses, centres, growth) of S single calls, bit for bit."""
    torch.manual_seed(2)
    vc, tc, centre = torch.rand(5, 9), torch.rand(5, 4), torch.tensor([0.1, -0.2])
    one = AllotheticPlaceCells(visual_fan_in=3, tactile_fan_in=2, capacity=2)
    batch = AllotheticPlaceCells(visual_fan_in=3, tactile_fan_in=2, capacity=2)
    assert [one.create(vc[s], tc[s], centre) for s in range(5)] == batch.create(vc, tc, centre) == list(range(5))
    for name, buf in one.state_dict().items():
        assert torch.equal(buf, batch.state_dict()[name]), name
    with pytest.raises(ValueError, match="one S"):
        batch.create(vc, tc[:2], centre)
