"""View and tactile cells: eq. (1) against a hand computation, growth, state_dict round trips,
devices/dtypes, bad input."""

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from torchgf.nn.sensory_cells import SensoryCells, TactileCells, ViewCells, scale_proximity, sensory_cell_activity


class TestEquation1:
    def test_hand_computation(self):
        stored = torch.tensor([[0.0, 0.5, 1.0], [0.2, 0.5, 0.4]], dtype=torch.float64)
        x = torch.tensor([[0.2, 0.5, 0.4]], dtype=torch.float64)
        # cell 0: mean |w - x| = (0.2 + 0 + 0.6) / 3; cell 1: identical to x
        d0 = (0.2 + 0.0 + 0.6) / 3
        expected = [math.exp(-d0**2 / (2 * 0.2**2)), 1.0]
        torch.testing.assert_close(sensory_cell_activity(x, stored, 0.2)[0], torch.tensor(expected, dtype=torch.float64))

    @settings(max_examples=40, deadline=None)
    @given(st.lists(st.floats(0, 1), min_size=4, max_size=4), st.lists(st.floats(0, 1), min_size=4, max_size=4),
           st.floats(0.01, 2.0))
    def test_matches_a_naive_loop_and_peaks_at_the_stored_input(self, w, x, sigma):
        w_t = torch.tensor([w], dtype=torch.float64)
        x_t = torch.tensor([x], dtype=torch.float64)
        r = sensory_cell_activity(x_t, w_t, sigma).item()
        mean_abs = sum(abs(a - b) for a, b in zip(w, x)) / 4
        assert r == pytest.approx(math.exp(-mean_abs**2 / (2 * sigma**2)), rel=1e-9, abs=1e-300)
        assert 0 <= r <= 1
        assert sensory_cell_activity(w_t, w_t, sigma).item() == 1.0

    def test_shape_errors(self):
        with pytest.raises(ValueError, match="cells store 3"):
            sensory_cell_activity(torch.zeros(1, 4), torch.zeros(2, 3), 0.1)
        with pytest.raises(ValueError, match="sigma"):
            sensory_cell_activity(torch.zeros(1, 3), torch.zeros(2, 3), 0.0)
        with pytest.raises(ValueError, match=r"x must have shape \(B, D\)"):
            sensory_cell_activity(torch.zeros(3), torch.zeros(2, 3), 0.1)

    def test_empty_population(self):
        assert sensory_cell_activity(torch.zeros(2, 3), torch.zeros(0, 3), 0.1).shape == (2, 0)


class TestGrowingPopulation:
    def test_creation_grows_past_capacity_and_state_dict_round_trips(self):
        cells = ViewCells(5, sigma=0.1, capacity=2)
        torch.manual_seed(0)
        inputs = torch.rand(7, 5)
        assert cells.create(inputs[0]) == 0
        assert cells.create(inputs[1:]) == [1, 2, 3, 4, 5, 6]
        assert cells.n_cells == 7 and cells.capacity >= 7
        fresh = ViewCells(5, sigma=0.1, capacity=1)
        fresh.load_state_dict(cells.state_dict())
        assert fresh.n_cells == 7
        torch.testing.assert_close(fresh(inputs), cells(inputs))
        # each cell responds maximally to its own stored view
        assert torch.equal(fresh(inputs).argmax(-1), torch.arange(7))

    def test_reset_state(self):
        cells = TactileCells()
        cells.create(torch.full((3, 8), 0.5))
        cells.reset_state()
        assert cells.n_cells == 0 and cells(torch.zeros(1, 8)).shape == (1, 0)

    def test_to_dtype_moves_the_stored_values(self):
        cells = SensoryCells(3, 0.5)
        cells.create(torch.tensor([0.1, 0.2, 0.3]))
        cells = cells.double()
        assert cells.stored.dtype == torch.float64
        assert cells(torch.tensor([[0.1, 0.2, 0.3]], dtype=torch.float64)).dtype == torch.float64

    def test_loading_a_different_input_size_fails_clearly(self):
        big = SensoryCells(4, 0.5)
        with pytest.raises(RuntimeError, match="beyond the number of cells"):
            SensoryCells(3, 0.5).load_state_dict(big.state_dict())


class TestTactileCells:
    def test_scale_proximity(self):
        readings = torch.tensor([0.0, 511.5, 1023.0, 2000.0])
        torch.testing.assert_close(scale_proximity(readings), torch.tensor([0.0, 0.5, 1.0, 1.0]))

    def test_rejects_unscaled_readings(self):
        cells = TactileCells()
        with pytest.raises(ValueError, match=r"scaled to \[0, 1\]"):
            cells.create(torch.full((8,), 300.0))
        with pytest.raises(ValueError, match="non-finite"):
            cells.create(torch.full((8,), float("nan")))
        cells.create(torch.zeros(8))
        with pytest.raises(ValueError, match=r"\(B, 8\)"):
            cells(torch.zeros(1, 7))

    def test_open_field_tactile_cells_respond_to_any_open_field_input(self):
        """The binary nature of touch: away from obstacles all readings are 0, every cell stored
        there fires at 1 and a cell stored near a wall stays silent."""
        cells = TactileCells(sigma=0.005)
        cells.create(torch.zeros(8))
        near_wall = torch.zeros(8)
        near_wall[2:4] = 0.45
        cells.create(near_wall)
        r = cells(torch.zeros(1, 8))[0]
        assert r[0] == 1.0 and r[1] < 1e-6


# -- boundary fuzzing: only named errors, and nothing that passes the checks leaves non-finite weights
from fuzz_strategies import FUZZ, call, no_non_finite, shaped, special, tensors  # noqa: E402
from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from torchgf.nn import TactileCells, ViewCells  # noqa: E402




@FUZZ
@given(data=st.data())
def test_fuzz_sensory_cells(data):
    view, touch = ViewCells(6, capacity=2), TactileCells()
    view.create(torch.rand(3, 6))
    touch.create(torch.rand(8))
    for cells, d in ((view, 6), (touch, 8)):
        x = data.draw(st.one_of(tensors(), shaped((None, d))))
        out = call(cells, x)  # the forward checks shapes, dtypes and devices, not values
        if out is not None:
            assert out.shape == (x.shape[0], cells.n_cells)
        created = call(cells.create, x)
        if created is not None:
            assert no_non_finite(x)


# -- issue 15: state that validates, dtypes refused by name, autograd -------------------------------

@pytest.mark.parametrize("count", [50, -1])
def test_a_state_whose_count_the_stored_rows_cannot_hold_is_refused(count):
    cells = ViewCells(4, capacity=2)
    cells.create(torch.rand(2, 4))
    state = cells.state_dict()
    state["n_active"] = torch.tensor(count)
    fresh = ViewCells(4, capacity=2)
    with pytest.raises(RuntimeError, match=r"n_active: expected a count in \[0, 2\]"):
        fresh.load_state_dict(state)
    assert fresh.n_cells == 0


@pytest.mark.parametrize("dtype", [torch.float16, torch.bfloat16])
def test_half_precision_is_refused_by_name(dtype):
    with pytest.raises(TypeError, match="dtype must be torch.float32 or torch.float64"):
        ViewCells(4, dtype=dtype)
    cells = ViewCells(4)
    cells.create(torch.rand(1, 4))
    with pytest.raises(TypeError, match="cdist has no"):
        cells.to(dtype)(torch.rand(1, 4, dtype=dtype))


def test_gradients_flow_through_view_cells():
    """Eq. (1) against finite differences (gradcheck in float64)."""
    cells = ViewCells(3, sigma=0.3, dtype=torch.float64)
    cells.create(torch.rand(2, 3, dtype=torch.float64))
    x = torch.rand(2, 3, dtype=torch.float64, requires_grad=True)
    (grad,) = torch.autograd.grad(cells(x).sum(), x)
    assert grad.shape == x.shape
    assert torch.autograd.gradcheck(cells, (x,))
