"""The nearest-neighbour decoder against a naive loop and on synthetic codes with a known answer."""

from __future__ import annotations

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from torchgf.functional import nearest_neighbour_decode


def _naive(queries, stored, positions, p):
    out = []
    for q in queries:
        best, best_d = 0, float("inf")
        for n, s in enumerate(stored):
            d = float(((q - s).abs() ** p).sum() ** (1 / p))
            if d < best_d:
                best, best_d = n, d
        out.append(positions[best])
    return torch.stack(out)


class TestNearestNeighbourDecode:
    @pytest.mark.parametrize("p", [1.0, 2.0])
    @given(seed=st.integers(0, 2**16))
    @settings(max_examples=20, deadline=None)
    def test_matches_a_naive_loop(self, p, seed):
        g = torch.Generator().manual_seed(seed)
        stored = torch.rand(9, 4, generator=g, dtype=torch.float64)
        queries = torch.rand(6, 4, generator=g, dtype=torch.float64)
        positions = torch.rand(9, 2, generator=g, dtype=torch.float64)
        torch.testing.assert_close(nearest_neighbour_decode(queries, stored, positions, p=p, chunk=4),
                                   _naive(queries, stored, positions, p))

    def test_a_place_code_with_a_known_answer(self):
        # Gaussian tuning curves over a line: the query at a stored position decodes exactly, one a
        # little off decodes to the nearest stored position
        centres = torch.linspace(0, 1, 11, dtype=torch.float64)[:, None]
        places = torch.linspace(0, 1, 21, dtype=torch.float64)[:, None]

        def code(x):
            return torch.exp(-(x - centres.T) ** 2 / (2 * 0.1 ** 2))

        positions = torch.cat([places, torch.zeros_like(places)], 1)
        query = torch.tensor([[0.25], [0.52], [0.98]], dtype=torch.float64)
        got = nearest_neighbour_decode(code(query), code(places), positions)
        torch.testing.assert_close(got[:, 0], torch.tensor([0.25, 0.5, 1.0], dtype=torch.float64))

    def test_empty_queries(self):
        assert nearest_neighbour_decode(torch.zeros(0, 3), torch.zeros(2, 3), torch.zeros(2, 2)).shape == (0, 2)

    @pytest.mark.parametrize("kwargs, match", [
        (dict(queries=torch.zeros(2, 3), stored=torch.zeros(0, 3), stored_positions=torch.zeros(0, 2)), "at least one"),
        (dict(queries=torch.zeros(2, 3), stored=torch.zeros(4, 2), stored_positions=torch.zeros(4, 2)), "stored"),
        (dict(queries=torch.zeros(2, 3), stored=torch.zeros(4, 3), stored_positions=torch.zeros(3, 2)), "one row per"),
        (dict(queries=torch.zeros(3), stored=torch.zeros(4, 3), stored_positions=torch.zeros(4, 2)), "queries"),
    ])
    def test_bad_input_is_named(self, kwargs, match):
        with pytest.raises(ValueError, match=match):
            nearest_neighbour_decode(**kwargs)

    def test_bad_p_is_named(self):
        with pytest.raises(ValueError, match="p must"):
            nearest_neighbour_decode(torch.zeros(1, 2), torch.zeros(1, 2), torch.zeros(1, 2), p=0.0)
