"""Boundary-vector cells from touch (torchgf.nn.boundary_cells): the allocentric boundary code's
geometry against hand computations, the response curve against the robot's forward model, bad
input, and the model's ``tactile="allocentric"`` option (the debug run: tests/test_gating_experiment.py)."""

import math

import pytest
import torch

from torchgf.functional.boundary_cells import contact_distance, head_direction_code
from torchgf.functional.gain_field import gain_field
from torchgf.models import SpatialLearningModel
from torchgf.nn import AllocentricTactileCells, BoundaryVectorCells, GainField
from torchgf.nn.boundary_cells import KHEPERA_SENSOR_DIRECTIONS_DEG
from torchgf.robots.khepera import Khepera

NORTH = math.pi / 2


@pytest.fixture(scope="module")
def robot():
    return Khepera()


@pytest.fixture(scope="module")
def cells():
    return BoundaryVectorCells(dtype=torch.float64)


def _reading(robot, distance: float) -> float:
    """The noise-free scaled reading of a boundary at ``distance`` (m), by the robot's own model."""
    return float(robot.ir_response(torch.tensor([distance], dtype=torch.float64))[0]) / robot.max_reading


def _circular_mean(rates: torch.Tensor, cells: BoundaryVectorCells) -> float:
    """The direction (rad) of the code's population vector, summed over distances."""
    by_direction = rates.reshape(cells.n_directions, cells.n_distances).sum(-1)
    a = cells.preferred_directions
    return math.atan2(float((by_direction * a.sin()).sum()), float((by_direction * a.cos()).sum()))


def test_the_sensor_directions_are_the_urdfs(robot):
    """The copy in torchgf.nn.boundary_cells, within the URDF's rounding (1e-4 degrees)."""
    for urdf, ours in zip(robot.sensor_directions.tolist(), KHEPERA_SENSOR_DIRECTIONS_DEG, strict=True):
        gap = math.remainder(urdf - math.radians(ours), 2 * math.pi)
        assert abs(math.degrees(gap)) < 1e-4


def test_contact_distance_inverts_the_robots_response_curve(robot, cells):
    distances = torch.tensor([0.004, 0.007, 0.012, 0.02, 0.03, 0.042, 0.05], dtype=torch.float64)
    proximity = robot.ir_response(distances) / robot.max_reading
    got = contact_distance(proximity[None], cells.curve_distances, cells.curve_readings)[0]
    torch.testing.assert_close(got, distances, rtol=0, atol=1e-9)
    # nothing in range: no contact
    assert contact_distance(torch.zeros(1, 8, dtype=torch.float64), cells.curve_distances,
                            cells.curve_readings).isinf().all()


@pytest.mark.parametrize("heading_deg", [90.0, 45.0, 135.0, 5.0, 175.0, -90.0, 270.0, -270.0])
def test_a_wall_due_north_reads_north_whatever_the_heading(robot, cells, heading_deg):
    """A wall due north at 3 cm, read by the sensor that faces north at this heading: the cells
    tuned to north (direction unit 4 of 16) at the preferred distance nearest 3 cm (0.027 m,
    unit 2 of 5) fire most, and the code's population vector points north."""
    heading = math.radians(heading_deg)
    facing = [((d - (90.0 - heading_deg)) + 180) % 360 - 180 for d in KHEPERA_SENSOR_DIRECTIONS_DEG]
    sensor = min(range(8), key=lambda s: abs(facing[s]))
    assert abs(facing[sensor]) < 1e-9  # the hand-picked headings each have a sensor facing north
    proximity = torch.zeros(1, 8, dtype=torch.float64)
    proximity[0, sensor] = _reading(robot, 0.03)
    rates = cells(proximity, torch.tensor([heading], dtype=torch.float64))[0]
    k, m = divmod(int(rates.argmax()), cells.n_distances)
    assert (k, m) == (4, 2)
    assert _circular_mean(rates, cells) == pytest.approx(NORTH, abs=math.radians(1.0))


def test_the_code_against_a_naive_loop(robot, cells):
    """Z_(k, m) = sum_j HD_j exp(kappa (cos(alpha_k - phi_s - h_j) - 1)) exp(-(d - rho_m)^2 / (2 w^2)),
    in plain Python floats, for a contact at 2 cm on the sensor at 45 degrees, heading 100 degrees."""
    heading, sensor, distance = math.radians(100.0), 1, 0.02
    proximity = torch.zeros(1, 8, dtype=torch.float64)
    proximity[0, sensor] = _reading(robot, distance)
    got = cells(proximity, torch.tensor([heading], dtype=torch.float64))[0]
    n, kappa, w = cells.n_directions, cells.concentration, cells.distance_width
    assert kappa == pytest.approx(math.log(2) / (1 - math.cos(2 * math.pi / n)))
    hd = [math.exp(kappa * (math.cos(heading - 2 * math.pi * j / n) - 1)) for j in range(n)]
    hd = [v / sum(hd) for v in hd]
    phi = math.radians(KHEPERA_SENSOR_DIRECTIONS_DEG[sensor])
    rhos = [0.004 + (0.05 - 0.004) * i / 4 for i in range(5)]
    expected = [sum(hd[j] * math.exp(kappa * (math.cos(2 * math.pi * k / n - phi - 2 * math.pi * j / n) - 1))
                    for j in range(n)) * math.exp(-(distance - rho) ** 2 / (2 * w * w))
                for k in range(n) for rho in rhos]
    torch.testing.assert_close(got, torch.tensor(expected, dtype=torch.float64), rtol=1e-9, atol=1e-12)
    # and the layer is the gain field of the two codes
    assert isinstance(cells.transform, GainField) and not cells.transform.weight_ijk.requires_grad
    x = cells.egocentric_code(proximity)
    y = head_direction_code(torch.tensor([heading], dtype=torch.float64), n, kappa)
    torch.testing.assert_close(gain_field(x, y, cells.transform.weight), got[None])


def test_the_tactile_cells_sigma_puts_one_direction_unit_at_half_maximum(robot):
    """The documented reason for AllocentricTactileCells' sigma: a contact turned by one direction
    unit (22.5 degrees) fires a cell created at the unturned contact at about half maximum."""
    bvc = BoundaryVectorCells()
    tc = AllocentricTactileCells(bvc.n_cells)
    for distance in (0.005, 0.01, 0.02, 0.03, 0.045):
        proximity = torch.zeros(2, 8)
        proximity[:, 2] = _reading(robot, distance)
        code = bvc(proximity, torch.tensor([0.0, 2 * math.pi / 16]))
        tc.reset_state()
        tc.create(code[0])
        assert 0.4 < float(tc(code[1:])[0, 0]) < 0.6, distance


def test_bad_input_is_refused(cells):
    with pytest.raises(ValueError, match=r"proximity must have shape \(B, 8\)|proximity"):
        cells(torch.zeros(2, 7, dtype=torch.float64), torch.zeros(2, dtype=torch.float64))
    with pytest.raises(ValueError, match="batch size"):
        cells(torch.zeros(2, 8, dtype=torch.float64), torch.zeros(3, dtype=torch.float64))
    with pytest.raises(TypeError, match="heading must be a floating-point tensor"):
        cells(torch.zeros(2, 8, dtype=torch.float64), torch.zeros(2, dtype=torch.long))
    with pytest.raises(ValueError, match="n_directions"):
        BoundaryVectorCells(n_directions=0)
    with pytest.raises(ValueError, match="max_distance"):
        BoundaryVectorCells(max_distance=0.001)
    with pytest.raises(ValueError, match="boundary-vector-cell rates"):
        AllocentricTactileCells(80).create(-torch.ones(80))


def _model(tactile: str) -> SpatialLearningModel:
    return SpatialLearningModel(48, 64, tactile=tactile)


def test_the_model_option():
    with pytest.raises(ValueError, match="tactile must be one of"):
        _model("both")
    model = _model("allocentric")
    assert model.tactile_cells.n_inputs == model.boundary_cells.n_cells == 80
    features = torch.zeros(2, model.view_cells.n_inputs)
    proximity, brightness = torch.zeros(2, 8), torch.zeros(2)
    with pytest.raises(ValueError, match="needs the heading"):
        model.step(features, proximity, brightness)
    with pytest.raises(ValueError, match="heading"):
        model.step(features, proximity, brightness, heading=torch.tensor([0.0, float("nan")]))
    with pytest.raises(ValueError, match="heading"):
        model.step(features, proximity, brightness, heading=torch.zeros(3))
    # the snapshots' heading rides along the exploration stream
    with pytest.raises(ValueError, match="needs the heading"):
        model.explore_sequence(features, proximity, brightness, torch.zeros(2, 2), torch.tensor([True, False]),
                               features, proximity, heading=torch.zeros(2))


def test_the_egocentric_model_ignores_the_heading():
    model = _model("egocentric")
    assert model.boundary_cells is None
    model.create_place(torch.rand(3, model.view_cells.n_inputs), torch.rand(3, 8), torch.zeros(2))
    features, proximity, brightness = torch.rand(4, model.view_cells.n_inputs), torch.rand(4, 8), torch.rand(4)
    a = model.step(features, proximity, brightness)
    b = model.step(features, proximity, brightness, heading=torch.rand(4))
    for x, y in zip(a, b):
        assert torch.equal(x, y)


def test_the_allocentric_model_codes_a_contact_alike_at_any_heading():
    """Two snapshots at one place touch the north wall from two headings with two sensors; the
    tactile cell created at the first fires near its peak at the second (an egocentric cell does
    not: the two IR patterns differ)."""
    robot = Khepera()
    reading = float(robot.ir_response(torch.tensor([0.02]))[0]) / robot.max_reading
    first, second = torch.zeros(1, 8), torch.zeros(1, 8)
    first[0, 2] = reading  # heading north, the front sensor
    second[0, 0] = reading  # heading 5 degrees, the left sensor (85 degrees) faces north
    headings = torch.tensor([NORTH]), torch.tensor([math.radians(5.0)])
    rates = {}
    for tactile in ("egocentric", "allocentric"):
        model = _model(tactile)
        model.create_place(torch.zeros(1, model.view_cells.n_inputs), first, torch.zeros(2), heading=headings[0])
        rates[tactile] = float(model.tactile_cells(model.tactile_input(second, headings[1]))[0, 0])
    assert rates["allocentric"] > 0.9
    assert rates["egocentric"] < 0.1
