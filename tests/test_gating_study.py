"""scripts/gating_study.py touch-aliasing's helpers against hand computations."""

from pathlib import Path

import pytest
import torch

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


@pytest.fixture(scope="module")
def study():
    if not SCRIPTS.is_dir():
        pytest.skip("scripts/ is not shipped with an installed wheel")
    with pytest.MonkeyPatch.context() as mp:
        mp.syspath_prepend(str(SCRIPTS))
        import gating_study

        yield gating_study


def test_nearest_obstacle_labels_the_boards_and_the_object(study):
    xy = torch.tensor([[0.38, 0.0], [0.0, 0.38], [-0.38, 0.05], [0.05, -0.38], [0.17, -0.05], [0.0, 0.0]])
    got = study._nearest_obstacle(xy, 0.4, (0.17, -0.12), (0.16, 0.10)).tolist()
    assert got == [0, 1, 2, 3, 4, 4]  # the centre is 0.15 m from the object, 0.4 m from each board


def test_board_error_splits_normal_and_along(study):
    true = torch.tensor([[0.38, 0.10], [0.00, -0.38], [0.10, 0.00]])
    decoded = torch.tensor([[0.30, 0.00], [0.20, -0.30], [0.0, 0.0]])
    at = torch.tensor([0, 3, 4])  # board x = +half, board y = -half, the object (left out)
    got = study._board_error(decoded, true, at)
    assert got["steps"] == 2
    assert got["normal"] == pytest.approx((0.08 + 0.08) / 2)
    assert got["along"] == pytest.approx((0.10 + 0.20) / 2)


def test_agreement_by_hand(study):
    a = torch.tensor([0, 0, 1, 1])
    b = torch.tensor([0, 1, 1, 1])
    got = study._agreement(a, b, 3)
    assert got["same"] == pytest.approx(0.75)
    assert got["same_by_label"] == [pytest.approx(0.5), pytest.approx(1.0), None]
    assert got["same_by_chance"] == pytest.approx(0.5 * 0.25 + 0.5 * 0.75)
    assert got["counts"] == [[1, 1, 0], [0, 2, 0], [0, 0, 0]]


def test_label_centroids(study):
    true = torch.tensor([[0.0, 1.0], [2.0, 3.0], [5.0, 5.0]])
    got = study._label_centroids(true, torch.tensor([1, 1, 0]), 3)
    torch.testing.assert_close(got, torch.tensor([[1.0, 2.0], [1.0, 2.0], [5.0, 5.0]]))


def test_sensor_settings_of_the_light_sweep(study):
    assert study.sensor_overrides("fixed") == []
    assert study.sensor_overrides("agc:8") == ["experiment.world.camera_sensor.max_auto_gain=8.0"]
    assert study.sensor_overrides("agc:inf") == ["experiment.world.camera_sensor.max_auto_gain=inf"]
    for bad in ("agc:0.5", "agc:nan", "agc:", "agc:x", "gain:2", "auto"):
        with pytest.raises(SystemExit, match="agc:CAP"):
            study.sensor_overrides(bad)
