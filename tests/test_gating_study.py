"""scripts/gating_study.py's helpers (touch-aliasing, light-sweep, cue-combination, seeds) against hand computations."""

import math

import pytest
import torch


@pytest.fixture(scope="module")
def study(scripts_on_path):
    import gating_study

    return gating_study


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


def test_ideal_cue_combination_by_hand(study):
    # e_V = 0.01, e_T = 0.03 m^2: weights 1/e are 100 and 33.3, the vision share 100 / 133.3 = 0.75,
    # and the combined variance 1 / 133.3 = 0.0075
    assert study.ml_share(0.01, 0.03) == pytest.approx(0.75)
    assert study.ml_bound(0.01, 0.03) == pytest.approx(0.0075)
    # the bound lies below each cue and equals half of either when they are equal
    assert study.ml_bound(0.02, 0.02) == pytest.approx(0.01)


def test_cue_point_by_hand(study):
    gates = {"vision": 0.6, "touch": 0.2}
    mse = {"vision_only": 0.01, "touch_only": 0.03, "learned": 0.0075 * 1.44}
    got = study.cue_point(gates, mse)
    assert got["learned_share"] == pytest.approx(0.75)
    assert got["ml_share"] == pytest.approx(0.75)
    assert got["bound_m2"] == pytest.approx(0.0075)
    assert got["rms_over_bound"] == pytest.approx(1.2)  # sqrt(1.44)
    assert study.cue_point({"vision": None, "touch": None}, mse) is None  # a condition with no steps
    assert math.isnan(study.cue_point({"vision": 0.0, "touch": 0.0}, mse)["learned_share"])  # both gates shut: no share


def test_cue_summary_counts_graded_levels_and_correlates(study):
    def point(light, region, learned, ml, ratio=1.0):
        return {"light": light, "region": region, "learned_share": learned, "ml_share": ml, "rms_over_bound": ratio}

    points = [point(1.0, "open", 0.95, 0.9), point(0.5, "open", 0.5, 0.6, 1.3), point(0.1, "open", 0.2, 0.3),
              point(1.0, "border", 0.05, 0.5), point(0.5, "border", float("nan"), 0.5)]
    got = study.cue_summary(points)
    assert got["open"]["graded_lights"] == [0.1, 0.5]  # 0.95 lies outside (0.1, 0.9)
    # by hand: deviations (0.3, 0, -0.3) and (0.4, -0.05, -0.35): r = 0.225 / sqrt(0.18 * 0.285)
    assert got["open"]["pearson_r"] == pytest.approx(0.225 / (0.18 * 0.285) ** 0.5)
    assert got["open"]["max_rms_over_bound"] == pytest.approx(1.3)
    assert got["border"]["n"] == 1 and got["border"]["pearson_r"] is None  # the NaN share is left out
    assert got["both"]["n"] == 4


def test_study_rows_keep_the_paper_coding_by_signal_name(study):
    assert study.study_name("place_code", "egocentric") == "place_code"
    assert study.study_name("path_integration", "allocentric") == "path_integration+allocentric"


def test_best_share_picks_the_least_error(study):
    mse = {"vision_only": 0.01, "touch_only": 0.03, "learned": 0.01}
    got = study.cue_point({"vision": 1.0, "touch": 0.0}, mse, {"0": 0.03, "0.5": 0.009, "1": 0.01, "0.9": None})
    assert got["best_share"] == 0.5 and got["mse_best_m2"] == 0.009
    assert got["best_over_bound"] == pytest.approx((0.009 / 0.0075) ** 0.5)
    assert "best_share" not in study.cue_point({"vision": 1.0, "touch": 0.0}, mse)  # no sweep, no best share


def test_readout_set_by_hand(study):
    """A sparse touch term and a broad, higher vision term: the cells at or above half the peak
    of s V + (1 - s) T, worked out by hand."""
    tactile = torch.tensor([[0.24, 0.2, 0.0, 0.0, 0.0, 0.0]])
    visual = torch.tensor([[0.0, 0.6, 0.6, 0.6, 0.6, 0.1]])
    rows = study.readout_set(visual, tactile, [0.0, 0.5, 1.0], 0.5)
    # s = 0: T's own set {0, 1}; s = 0.5: (0.12, 0.4, 0.3, 0.3, 0.3, 0.05) >= 0.2 -> {1, 2, 3, 4}; s = 1: V >= 0.3
    assert [(r["passing"], r["touch_driven"]) for r in rows] == [(2.0, 2.0), (4.0, 1.0), (4.0, 1.0)]
    torch.testing.assert_close(rows[1]["code"], 0.5 * visual + 0.5 * tactile)


def test_read_out_study_agrees_with_the_experiments_own_single_sense_errors(study, tmp_path):
    """``read-out --debug``: it records the seed's stream (a normal debug run, whose metrics.json
    holds the experiment's own evaluation), then replays it. At share 0 the gated sum is touch alone
    and at share 1 vision alone, so their errors are the run's touch-only and vision-only errors at
    the dark border, and at share 0 every passing cell is in touch's own set."""
    import json

    assert study.main(["read-out", "--out", str(tmp_path), "--debug", "--tactile", "egocentric",
                       "--shares", "0", "0.5", "1"]) == 0
    result = json.loads((tmp_path / "read_out.json").read_text())
    metrics = json.loads((tmp_path / "record" / "metrics.json").read_text())
    run = metrics["localisation_error_by_region_m"]["dark"]["border"]
    by_share = {row["share"]: row for row in result["shares"]}
    assert result["steps"] > 0 and result["condition"] == "dark" and result["region"] == "border"
    assert by_share[0.0]["mean_error_m"] == pytest.approx(run["touch_only"], rel=1e-6)
    assert by_share[1.0]["mean_error_m"] == pytest.approx(run["vision_only"], rel=1e-6)
    assert by_share[0.0]["passing"] == by_share[0.0]["touch_driven"]
