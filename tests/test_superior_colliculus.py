"""Eqs. (2)-(4): the Hebbian rule and its fixed point, unimodal and multimodal rates against hand
computations, the sparse growing synapses, cell creation on strong simultaneous input, state_dict."""

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import tolerance
from torchgf.functional.hebbian import hebbian_update, reward_modulated_hebbian_update, weighted_mean_rate
from torchgf.nn.hebbian import HebbianSynapses
from torchgf.nn.superior_colliculus import (
    MultimodalCells,
    SuperiorColliculus,
    SuperiorColliculusActivity,
    UnimodalCells,
    multimodal_rate,
)


def _naive_hebbian(w, pre, post):
    """sum_b post_bi (pre_bij - w_ij), one synapse at a time."""
    n, k = w.shape
    out = torch.zeros_like(w)
    for b in range(post.shape[0]):
        for i in range(n):
            for j in range(k):
                x = pre[b, j] if pre.ndim == 2 else pre[b, i, j]
                out[i, j] += post[b, i] * (x - w[i, j])
    return out


class TestEquation2:
    def test_hand_computation(self):
        w = torch.tensor([[0.2, 0.8], [0.5, 0.0]], dtype=torch.float64)
        pre = torch.tensor([[[1.0, 0.4], [0.1, 0.3]]], dtype=torch.float64)
        post = torch.tensor([[0.5, 2.0]], dtype=torch.float64)
        expected = [[0.5 * (1.0 - 0.2), 0.5 * (0.4 - 0.8)], [2.0 * (0.1 - 0.5), 2.0 * 0.3]]
        torch.testing.assert_close(hebbian_update(w, pre, post), torch.tensor(expected, dtype=torch.float64))

    @pytest.mark.parametrize("shared", [False, True])
    def test_equals_a_naive_loop(self, shared, dtype):
        torch.manual_seed(0)
        w = torch.rand(3, 4, dtype=dtype)
        pre = torch.rand(5, 4, dtype=dtype) if shared else torch.rand(5, 3, 4, dtype=dtype)
        post = torch.randn(5, 3, dtype=dtype)
        torch.testing.assert_close(hebbian_update(w, pre, post), _naive_hebbian(w, pre, post), **tolerance(dtype))
        q = torch.randn(5, dtype=dtype)
        torch.testing.assert_close(reward_modulated_hebbian_update(w, pre, post, q),
                                   _naive_hebbian(w, pre, post * q[:, None]), **tolerance(dtype))

    @settings(max_examples=30, deadline=None)
    @given(st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(0.2, 1.0), st.floats(0.1, 0.9))
    def test_fixed_point_is_the_presynaptic_rate(self, w0, r_pre, r_post, lr):
        """Repeated eq. (2) with constant rates: w_n = r_j + (w0 - r_j)(1 - lr r_i)^n -> r_j."""
        w = torch.tensor([[w0]], dtype=torch.float64)
        pre = torch.tensor([[[r_pre]]], dtype=torch.float64)
        post = torch.tensor([[r_post]], dtype=torch.float64)
        for _ in range(50):
            w = w + lr * hebbian_update(w, pre, post)
        closed_form = r_pre + (w0 - r_pre) * (1 - lr * r_post) ** 50
        assert w.item() == pytest.approx(closed_form, abs=1e-12)
        for _ in range(2000):
            w = w + lr * hebbian_update(w, pre, post)
        assert w.item() == pytest.approx(r_pre, abs=1e-9)

    def test_silent_postsynaptic_cell_does_not_learn(self):
        w = torch.rand(3, 4)
        assert hebbian_update(w, torch.rand(2, 3, 4), torch.zeros(2, 3)).abs().max() == 0

    def test_errors(self):
        with pytest.raises(ValueError, match="post must have shape"):
            hebbian_update(torch.zeros(2, 3), torch.zeros(1, 2, 3), torch.zeros(1, 3))
        with pytest.raises(ValueError, match="do not fit"):
            hebbian_update(torch.zeros(2, 3), torch.zeros(2, 2, 3), torch.zeros(1, 2))
        with pytest.raises(ValueError, match="lr must lie in"):
            HebbianSynapses(2).learn_(torch.zeros(1, 2), torch.zeros(1, 0), -0.1)
        with pytest.raises(ValueError, match="lr must be a finite number"):
            HebbianSynapses(2).learn_(torch.zeros(1, 2), torch.zeros(1, 0), float("nan"))


class TestEquation3:
    def test_weighted_mean_hand_computation(self):
        index = torch.tensor([[0, 1], [2, 2]])
        w = torch.tensor([[1.0, 3.0], [0.0, 0.0]], dtype=torch.float64)
        pre = torch.tensor([[0.2, 0.6, 0.9]], dtype=torch.float64)
        r = weighted_mean_rate(pre, index, w)
        assert r[0, 0].item() == pytest.approx((1.0 * 0.2 + 3.0 * 0.6) / 4.0)
        assert r[0, 1].item() == 0.0  # no weight: no rate

    def test_equals_a_naive_loop(self, dtype):
        torch.manual_seed(1)
        index, w, pre = torch.randint(7, (4, 3)), torch.rand(4, 3, dtype=dtype), torch.rand(2, 7, dtype=dtype)
        naive = torch.tensor([[sum(w[i, j] * pre[b, index[i, j]] for j in range(3)) / w[i].sum() for i in range(4)]
                              for b in range(2)], dtype=dtype)
        torch.testing.assert_close(weighted_mean_rate(pre, index, w), naive, **tolerance(dtype))

    def test_unimodal_cell_rate(self):
        cells = UnimodalCells(fan_in=3)
        sensory = torch.tensor([0.1, 0.9, 0.0, 0.5, 0.7], dtype=torch.float32)
        cells.create(sensory)  # links to cells 1, 4, 3 with weights 0.9, 0.7, 0.5
        assert sorted(cells.synapses.pre_index[0].tolist()) == [1, 3, 4]
        now = torch.tensor([[0.3, 0.2, 1.0, 0.4, 0.6]])
        expected = (0.9 * 0.2 + 0.7 * 0.6 + 0.5 * 0.4) / (0.9 + 0.7 + 0.5)
        assert cells(now)[0, 0].item() == pytest.approx(expected, rel=1e-6)


class TestEquation4:
    def test_hand_computation(self):
        uv = torch.tensor([[0.5, 0.0, 1.0]])
        ut = torch.tensor([[0.8, 1.0, 0.0]])
        expected = torch.tensor([[math.tanh(3.0 * 0.5 * 0.8), 0.0, 0.0]])
        torch.testing.assert_close(multimodal_rate(uv, ut, 3.0), expected)

    def test_multimodal_cell_needs_both_modalities(self):
        mm = MultimodalCells(k=2.0, fan_in=2)
        mm.create(torch.tensor([1.0, 0.5]), torch.tensor([0.25, 1.0]))
        uv = torch.tensor([[0.6, 0.2]])
        ut = torch.tensor([[0.4, 0.8]])
        visual = (1.0 * 0.6 + 0.5 * 0.2) / 1.5
        tactile = (1.0 * 0.8 + 0.25 * 0.4) / 1.25
        assert mm(uv, ut)[0, 0].item() == pytest.approx(math.tanh(2.0 * visual * tactile), rel=1e-6)
        assert mm(uv, torch.zeros(1, 2))[0, 0].item() == 0.0
        assert mm(torch.zeros(1, 2), ut)[0, 0].item() == 0.0

    def test_errors(self):
        with pytest.raises(ValueError, match="same shape"):
            multimodal_rate(torch.zeros(1, 2), torch.zeros(1, 3), 1.0)
        with pytest.raises(ValueError, match=r"k must lie in \(0, inf\)"):
            multimodal_rate(torch.zeros(1, 2), torch.zeros(1, 2), 0.0)


class TestHebbianSynapses:
    def test_connect_most_active_with_rate_floor(self):
        syn = HebbianSynapses(fan_in=3, capacity=1, min_rate=0.3)
        rates = torch.tensor([0.2, 0.9, 0.35, 0.1])
        syn.connect(rates)
        assert syn.mask[0].tolist() == [True, True, False]  # only 0.9 and 0.35 exceed 0.3
        assert syn.pre_index[0, :2].tolist() == [1, 2]
        torch.testing.assert_close(syn.weight[0, :2], torch.tensor([0.9, 0.35]))
        # nothing above the floor: the single most active cell still connects
        syn.connect(torch.tensor([0.1, 0.2, 0.05, 0.0]))
        assert syn.mask[1].tolist() == [True, False, False] and syn.pre_index[1, 0].item() == 1
        assert syn.capacity >= 2

    def test_connecting_a_batch_equals_connecting_one_by_one(self):
        """S cells at once (rows with ties, with nothing above the floor, growth past capacity):
        the same buffers, bit for bit, as S single calls."""
        torch.manual_seed(0)
        rates = torch.rand(7, 10).mul_(0.6).round(decimals=1)  # ties, and rows below min_rate
        rates[3] = 0.1
        one, batch = HebbianSynapses(fan_in=4, capacity=2, min_rate=0.3), HebbianSynapses(fan_in=4, capacity=2, min_rate=0.3)
        first = torch.rand(10)
        one.connect(first)
        batch.connect(first)
        assert [one.connect(r) for r in rates] == batch.connect(rates) == list(range(1, 8))
        for name, buf in one.state_dict().items():
            assert torch.equal(buf, batch.state_dict()[name]), name
        assert one.n_presynaptic == batch.n_presynaptic and one.capacity == batch.capacity == 8

    @staticmethod
    def _twin_banks(seed, cells, presynaptic):
        """Two banks of ``cells`` cells (fan-in 3) connected to random rates, in one state."""
        torch.manual_seed(seed)
        a, b = HebbianSynapses(fan_in=3), HebbianSynapses(fan_in=3)
        for _ in range(cells):
            a.connect(torch.rand(presynaptic))
        b.load_state_dict(a.state_dict())
        return a, b

    def test_learning_reuses_a_gather(self):
        """``gathered=`` gives the update the plain call gives; the shapes are checked always, and
        a NaN rate is refused (the step's result is looked at) before a weight moves."""
        a, b = self._twin_banks(seed=1, cells=4, presynaptic=6)
        pre, post = torch.rand(2, 6), torch.rand(2, 4)
        gathered = b.gather(pre)
        torch.testing.assert_close(b.gathered_mean(gathered), b.weighted_mean(pre), rtol=0, atol=0)
        a.learn_(pre, post, 0.3)
        b.learn_(pre, post, 0.3, gathered=gathered)
        assert torch.equal(a.weight, b.weight) and not torch.equal(a.weight, HebbianSynapses(3).weight)
        with pytest.raises(ValueError, match="non-finite"):
            a.learn_(torch.full((1, 6), float("nan")), torch.rand(1, 4), 0.3)
        with pytest.raises(ValueError, match="post_rates must have shape"):
            a.learn_(pre, torch.rand(2, 3), 0.3, gathered=gathered)
        with pytest.raises(ValueError, match="gathered must have shape"):
            a.learn_(pre, post, 0.3, gathered=gathered[:, :2])

    def test_learning_row_by_row_is_learn_one_row_at_a_time(self):
        """learn_rows_ gathers once for all rows and checks them once: the weights of T one-row
        learn_ calls, bit for bit; a non-finite row anywhere is refused before a weight moves."""
        a, b = self._twin_banks(seed=3, cells=5, presynaptic=7)
        pre, post = torch.rand(6, 7), torch.rand(6, 5)
        for t in range(6):
            a.learn_(pre[t:t + 1], post[t:t + 1], 0.2)
        b.learn_sequence_(pre, post, 0.2)
        assert torch.equal(a.weight, b.weight)
        bad = post.clone()
        bad[-1, 0] = float("nan")
        with pytest.raises(ValueError, match="post_rates holds non-finite"):
            b.learn_sequence_(pre, bad, 0.2)
        with pytest.raises(ValueError, match="post_rates must have shape"):
            b.learn_sequence_(pre, post[:, :4], 0.2)
        assert torch.equal(a.weight, b.weight)

    def test_learning_touches_only_real_synapses(self):
        syn = HebbianSynapses(fan_in=3, min_rate=0.5)
        syn.connect(torch.tensor([1.0, 0.0, 0.0]))
        syn.learn_(torch.tensor([[0.5, 1.0, 1.0]]), torch.tensor([[1.0]]), lr=0.5)
        assert syn.weight[0].tolist() == [0.75, 0.0, 0.0]

    def test_state_dict_round_trip_of_a_grown_bank(self):
        torch.manual_seed(0)
        syn = HebbianSynapses(fan_in=4, capacity=2)
        for _ in range(9):
            syn.connect(torch.rand(12))
        fresh = HebbianSynapses(fan_in=4, capacity=1)
        fresh.load_state_dict(syn.state_dict())
        pre = torch.rand(3, 12)
        assert fresh.n_cells == 9
        torch.testing.assert_close(fresh.weighted_mean(pre), syn.weighted_mean(pre))

    def test_too_few_presynaptic_cells(self):
        syn = HebbianSynapses(fan_in=2)
        syn.connect(torch.tensor([0.1, 0.2, 0.9]))
        with pytest.raises(ValueError, match="at least 3 presynaptic cells"):
            syn.weighted_mean(torch.rand(1, 2))


class TestSuperiorColliculus:
    @staticmethod
    def _rates(n, hot):
        r = torch.full((n,), 0.05)
        r[hot] = 1.0
        return r

    def test_cells_are_created_only_on_strong_simultaneous_input(self):
        sc = SuperiorColliculus(visual_threshold=0.2, tactile_threshold=0.1, novelty_threshold=0.5)
        vc, tc = self._rates(6, [1, 2]), self._rates(5, [3])
        assert not sc.explore(vc, tc, visual_strength=0.1, tactile_strength=0.9)  # dark
        assert not sc.explore(vc, tc, visual_strength=0.6, tactile_strength=0.0)  # open field
        assert sc.multimodal.n_cells == 0
        assert sc.explore(vc, tc, visual_strength=0.6, tactile_strength=0.4)
        assert (sc.unimodal_visual.n_cells, sc.unimodal_tactile.n_cells, sc.multimodal.n_cells) == (1, 1, 1)
        # the same situation again is no longer new: no second set of cells
        assert not sc.explore(vc, tc, visual_strength=0.6, tactile_strength=0.4)
        assert sc.multimodal.n_cells == 1
        # a different view-touch pair is new
        assert sc.explore(self._rates(6, [4]), self._rates(5, [0]), 0.6, 0.4)
        assert sc.multimodal.n_cells == 2

    def test_rates_and_means(self):
        sc = SuperiorColliculus(k=3.0, unimodal_fan_in=2)
        vc, tc = self._rates(4, [0, 1]), self._rates(4, [2, 3])
        sc.explore(vc, tc, 0.6, 0.4)
        act = sc(vc[None], tc[None])
        assert isinstance(act, SuperiorColliculusActivity)
        uv, ut = act.unimodal_visual[0, 0].item(), act.unimodal_tactile[0, 0].item()
        assert act.multimodal[0, 0].item() == pytest.approx(math.tanh(3.0 * uv * ut), rel=1e-6)
        means = act.means()
        assert means.shape == (1, 3)
        torch.testing.assert_close(means[0], torch.tensor([uv, ut, act.multimodal[0, 0].item()]))
        assert SuperiorColliculus()(vc[None], tc[None]).means().tolist() == [[0.0, 0.0, 0.0]]

    def test_state_dict_round_trip(self):
        torch.manual_seed(1)
        sc = SuperiorColliculus(novelty_threshold=0.99)
        for _ in range(5):
            sc.explore(torch.rand(10), torch.rand(7), 0.6, 0.4)
        fresh = SuperiorColliculus()
        fresh.load_state_dict(sc.state_dict())
        vc, tc = torch.rand(2, 10), torch.rand(2, 7)
        for a, b in zip(fresh(vc, tc), sc(vc, tc)):
            torch.testing.assert_close(a, b)
        sc.reset_state()
        assert sc.multimodal.n_cells == 0

    def test_bad_arguments(self):
        with pytest.raises(ValueError, match="visual_threshold"):
            SuperiorColliculus(visual_threshold=2.0)
        with pytest.raises(ValueError, match="non-finite"):
            SuperiorColliculus().explore(torch.full((3,), float("nan")), torch.zeros(3), 0.5, 0.5)

    @pytest.mark.parametrize("bad", ["device", "width"])
    def test_tactile_rates_are_checked_before_the_visual_cells_learn(self, bad):
        """Found by the fuzz test: tactile rates on another device (or narrower than the UT cells
        read) were refused only after the UV weights had learned; now before any weight moves."""
        torch.manual_seed(0)
        sc = SuperiorColliculus()
        sc.explore(torch.rand(5), torch.rand(4), 0.6, 0.4)
        before = {k: v.clone() for k, v in sc.state_dict().items()}
        tc = torch.zeros(0, device="meta") if bad == "device" else torch.rand(0)
        with pytest.raises(ValueError, match="tc_rates"):
            sc.explore(torch.rand(5), tc, 0.6, 0.4)
        for k, v in sc.state_dict().items():
            assert torch.equal(v, before[k]), k


def test_fused_weighted_means_equal_the_banks_one_by_one():
    from torchgf.nn.hebbian import FusedWeightedMean

    torch.manual_seed(3)
    a, b, c = HebbianSynapses(3), HebbianSynapses(5), HebbianSynapses(2)
    for _ in range(4):
        a.connect(torch.rand(7))
        b.connect(torch.rand(9))
        c.connect(torch.rand(7))
    fused = FusedWeightedMean([a, b, c], [0, 1, 0])
    x, y = torch.rand(2, 7), torch.rand(2, 9)
    for got, want in zip(fused([x, y]), [a.weighted_mean(x), b.weighted_mean(y), c.weighted_mean(x)]):
        torch.testing.assert_close(got, want)
    # learning changes the weights: the fused read-out follows
    b.learn_(y, torch.ones(2, 4), lr=0.5)
    a.connect(torch.rand(7))
    got = fused([x, y])
    torch.testing.assert_close(got[0], a.weighted_mean(x))
    torch.testing.assert_close(got[1], b.weighted_mean(y))
    # the sizes are checked
    with pytest.raises(ValueError, match="pre_rates"):
        fused([x[:, :3], y])


# -- issue 15: hyper-parameters finite and in range; learning refuses NaN before a weight moves ----

@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
@pytest.mark.parametrize("arg", ["lr", "k", "visual_threshold", "tactile_threshold", "novelty_threshold"])
def test_non_finite_hyper_parameters_are_refused(arg, bad):
    with pytest.raises(ValueError, match=f"{arg} must be a finite number"):
        SuperiorColliculus(**{arg: bad})


def test_multimodal_learning_refuses_nan_before_a_weight_moves():
    cells = MultimodalCells(fan_in=2)
    cells.create(torch.rand(3), torch.rand(2))
    before = cells.visual.weight.clone(), cells.tactile.weight.clone()
    with pytest.raises(ValueError, match="ut_rates holds non-finite"):
        cells.learn_(torch.rand(1, 3), torch.full((1, 2), float("nan")), 0.1)
    assert torch.equal(cells.visual.weight, before[0]) and torch.equal(cells.tactile.weight, before[1])
