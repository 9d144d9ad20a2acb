"""Metrics against scipy and hand computations."""

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from torchgf.experiments.metrics import angle_between_deg, iou, spearman


def test_iou_by_hand():
    a = torch.zeros(4, 4, dtype=torch.bool)
    b = torch.zeros(4, 4, dtype=torch.bool)
    a[:2] = True  # 8 pixels
    b[1:3] = True  # 8 pixels, 4 shared
    assert iou(a, b) == pytest.approx(4 / 12)
    assert iou(a, a) == 1.0
    with pytest.raises(ValueError, match="one shape"):
        iou(a, b[:3])


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.integers(-5, 5), st.floats(-10, 10)), min_size=3, max_size=30))
def test_spearman_matches_scipy(pairs):
    from scipy.stats import spearmanr

    x = torch.tensor([float(p[0]) for p in pairs])
    y = torch.tensor([p[1] for p in pairs])
    ours = spearman(x, y)
    ref = spearmanr(x.numpy(), y.numpy()).statistic
    if ours is None:
        assert x.unique().numel() == 1 or y.unique().numel() == 1
    else:
        assert ours == pytest.approx(float(ref), abs=1e-9)


def test_angle_between():
    assert angle_between_deg(torch.tensor([1.0, 0.0]), torch.tensor([0.0, 2.0])).item() == pytest.approx(90.0)
    assert angle_between_deg(torch.tensor([1.0, 1.0]), torch.tensor([-1.0, -1.0])).item() == pytest.approx(180.0)
