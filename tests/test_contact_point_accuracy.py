"""scripts/contact_point_accuracy.py's binning against a hand count."""

import pytest


@pytest.fixture(scope="module")
def study(scripts_on_path):
    import contact_point_accuracy

    return contact_point_accuracy


def test_bins_split_by_angle_and_by_half_of_the_stream(study):
    rows = [{"angle": a, "taught_err": t, "centre_err": c}
            for a, t, c in ((10.0, 1.0, 2.0), (97.0, 3.0, 1.0), (100.0, 5.0, 1.0), (15.0, 0.5, 4.0))]
    got = {(tuple(b["bin"]), b["half"]): b for b in study.bin_errors(rows)}
    # first half: rows 0-1 (10°, 97°); second half: rows 2-3 (100°, counted in the last bin; 15°)
    assert set(got) == {((0, 20), "first half"), ((95, 100), "first half"), ((95, 100), "second half"),
                        ((0, 20), "second half")}
    assert got[((95, 100), "second half")]["taught"] == {"n": 1, "median": 5.0, "p90": 5.0}
    assert got[((0, 20), "second half")]["centre"]["median"] == 4.0
    assert got[((0, 20), "first half")]["taught"]["median"] == 1.0
