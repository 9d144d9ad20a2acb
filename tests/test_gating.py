"""The gating network: eq. (6) against a hand computation, the reward-modulated Hebbian rule
(reward 0 -> no change, hand values), the network's forward, a toy task it must learn, state_dict."""

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from torchgf.nn.gating import GATING_INPUTS, GatingNetwork, PlaceCodeReward, gating_inputs, gating_reward
from torchgf.functional.hebbian import reward_modulated_hebbian_update


class TestEquation6:
    def test_hand_computation(self):
        kw = dict(sigma_opt=0.05, sigma_size=0.1, d_size=0.3, act_opt=0.2, sigma_act=0.05, d_act=0.1)
        q = gating_reward(torch.tensor([0.15], dtype=torch.float64), torch.tensor([0.1], dtype=torch.float64), **kw)
        size = math.exp(-(0.15 - 0.05) ** 2 / (2 * 0.1**2)) - 0.3
        act = math.exp(-(0.1 - 0.2) ** 2 / (2 * 0.05**2)) - 0.1
        assert q.item() == pytest.approx(size * act, rel=1e-12)
        # at the optimum the reward is (1 - d_size)(1 - d_act)
        assert gating_reward(torch.tensor([0.05]), torch.tensor([0.2]), **kw).item() == pytest.approx(0.7 * 0.9)

    def test_as_written_two_negative_brackets_make_a_positive_reward(self):
        kw = dict(sigma_opt=0.05, sigma_size=0.01, d_size=0.5, act_opt=0.2, sigma_act=0.01, d_act=0.5)
        q = gating_reward(torch.tensor([0.5]), torch.tensor([0.9]), **kw)  # very disperse, far too active
        assert q.item() == pytest.approx(0.25, rel=1e-6)

    def test_module_equals_function(self):
        reward = PlaceCodeReward(0.05, 0.1, 0.3, 0.2, 0.05, 0.1)
        s, a = torch.rand(5), torch.rand(5)
        torch.testing.assert_close(reward(s, a), gating_reward(s, a, sigma_opt=0.05, sigma_size=0.1, d_size=0.3,
                                                               act_opt=0.2, sigma_act=0.05, d_act=0.1))

    def test_errors(self):
        with pytest.raises(ValueError, match="sigma_size"):
            PlaceCodeReward(sigma_size=0.0)
        with pytest.raises(ValueError, match="one shape"):  # eq. (6) is internal: shapes, not values
            PlaceCodeReward()(torch.zeros(2), torch.zeros(3))
        with pytest.raises(TypeError, match="activity must be a floating-point tensor"):
            PlaceCodeReward()(torch.zeros(6), torch.zeros(6, dtype=torch.bool))
        with pytest.raises(ValueError, match="spread is on meta but activity is on cpu"):
            PlaceCodeReward()(torch.zeros(6, device="meta"), torch.zeros(6))


class TestRewardModulatedHebbianRule:
    def test_hand_computation(self):
        w = torch.tensor([[0.5, 0.1]], dtype=torch.float64)
        pre = torch.tensor([[0.2, 0.9]], dtype=torch.float64)
        post = torch.tensor([[0.4]], dtype=torch.float64)
        dw = reward_modulated_hebbian_update(w, pre, post, torch.tensor([-0.5], dtype=torch.float64))
        expected = [[-0.5 * 0.4 * (0.2 - 0.5), -0.5 * 0.4 * (0.9 - 0.1)]]
        torch.testing.assert_close(dw, torch.tensor(expected, dtype=torch.float64))

    @settings(max_examples=30, deadline=None)
    @given(st.lists(st.floats(0, 1), min_size=5, max_size=5), st.lists(st.floats(0, 2), min_size=2, max_size=2),
           st.sampled_from(["rate", "fluctuation"]))
    def test_zero_reward_changes_no_weight(self, x, emitted, post):
        net = GatingNetwork(post=post)
        net.weight.uniform_(-1, 1)
        before = net.weight.clone()
        net.learn_(torch.tensor([x]), torch.tensor([emitted]), 0.0)
        assert torch.equal(net.weight, before)
        assert reward_modulated_hebbian_update(before, torch.tensor([x]), torch.rand(1, 2), torch.zeros(1)).abs().max() == 0

    def test_no_exploration_no_learning_with_fluctuation_credit(self):
        net = GatingNetwork(post="fluctuation")
        x = torch.tensor([[0.1, 0.2, 0.3, 0.4, 0.5]])
        g = net(x)
        before = net.weight.clone()
        net.learn_(x, g, 1.0, g)
        assert torch.equal(net.weight, before)

    def test_an_overflowing_update_is_refused_and_changes_nothing(self):
        """Finite but huge reward and gate (found by the fuzz test): the step would be NaN."""
        net = GatingNetwork(post="rate")
        before = net.weight.clone()
        with pytest.raises(FloatingPointError, match="refused: no weight was changed"):
            net.learn_(torch.zeros(1, 5), torch.tensor([[0.0, 1e30]]), 1e30)
        assert torch.equal(net.weight, before) and int(net.n_updates) == 0

    def test_a_learning_step_by_hand(self):
        net = GatingNetwork(initial_weight=0.2, lr=0.5, post="rate", decay="modulated")
        x = torch.tensor([[1.0, 0.0, 0.0, 0.5, 0.0]])
        emitted = torch.tensor([[0.3, 0.1]])
        net.learn_(x, emitted, 2.0)
        expected = 0.2 + 0.5 * 2.0 * emitted[0][:, None] * (x[0][None] - 0.2)
        torch.testing.assert_close(net.weight, expected)

    @pytest.mark.parametrize("decay", ["modulated", "bounded", "none"])
    def test_each_decay_by_hand(self, decay):
        """c = (e - g) (q - q0) per output; dw = lr (c x - d w) with d = c, |c| or 0."""
        net = GatingNetwork(initial_weight=0.2, lr=0.5, decay=decay, min_weight=-5.0).double()
        x = torch.tensor([[1.0, 0.0, 0.0, 0.5, 0.0]], dtype=torch.float64)
        g = net(x)
        emitted = g + torch.tensor([[0.1, -0.05]], dtype=torch.float64)
        net.learn_(x, emitted, torch.tensor([0.7], dtype=torch.float64), g,
                   baseline=torch.tensor([0.4], dtype=torch.float64))
        c = 0.3 * torch.tensor([0.1, -0.05], dtype=torch.float64)[:, None]
        d = {"modulated": c, "bounded": c.abs(), "none": 0 * c}[decay]
        torch.testing.assert_close(net.weight, 0.2 + 0.5 * (c * x[0][None] - d * 0.2))

    def test_a_negative_modulation_moves_the_gate_down_only_without_the_modulated_decay(self):
        """A weight above its input: eq. (2) times a negative c raises the gate (the runaway
        ``decay="modulated"`` has), the other two forms lower it."""
        x = torch.tensor([[0.1, 0.0, 0.0, 0.1, 0.0]], dtype=torch.float64)
        moved = {}
        for decay in ("modulated", "bounded", "none"):
            net = GatingNetwork(initial_weight=0.5, decay=decay).double()
            g = net(x)
            net.learn_(x, g + 0.05, torch.tensor([-1.0], dtype=torch.float64), g,
                       baseline=torch.zeros(1, dtype=torch.float64))
            moved[decay] = float((net(x) - g)[0, 0])
        assert moved["modulated"] > 0 and moved["bounded"] < 0 and moved["none"] < 0

    def test_the_lower_bound_keeps_a_gate_above_the_rectifier(self):
        """With min_weight=0 and inputs >= 0 the gate's drive is >= 0 whatever the rewards, so
        exploration can still raise it; with a negative bound a run of negative rewards sinks it
        below 0 where the noise no longer reaches."""
        gen = torch.Generator().manual_seed(0)
        x = torch.tensor([[0.2, 0.1, 0.0, 0.8, 0.1]])
        for low, dead in ((0.0, False), (-5.0, True)):
            net = GatingNetwork(min_weight=low)
            for _ in range(300):
                g = net(x)
                e = net.explore(g, gen)
                net.learn_(x, e, -(e - g).sum(1).clamp_min(0), g, baseline=torch.zeros(1))  # any rise punished
            drive = float((x @ net.weight.T)[0, 0]) * net.gain
            assert (drive < -3 * net.exploration_std) == dead, (low, drive)

    def test_baseline_subtracts_the_running_mean_reward(self):
        net = GatingNetwork(baseline_rate=0.5, post="rate", lr=0.1)
        x = torch.rand(1, 5)
        first = net.learn_(x, torch.ones(1, 2), 1.0)  # baseline 0 -> modulation 1
        second = net.learn_(x, torch.ones(1, 2), 1.0)  # baseline 0.5 -> modulation 0.5
        assert first.item() == pytest.approx(1.0) and second.item() == pytest.approx(0.5)
        assert net.reward_baseline.item() == pytest.approx(0.75)

    def test_a_given_baseline_replaces_the_running_mean(self):
        """The reward of the noise-free gates, passed as baseline: dw = lr (q - q0) (e - g) (x - w)."""
        net = GatingNetwork(initial_weight=0.2, lr=0.5, post="fluctuation", baseline_rate=0.5, decay="modulated",
                            min_weight=-5.0)
        x = torch.tensor([[1.0, 0.0, 0.0, 0.5, 0.0]], dtype=torch.float64)
        net = net.double()
        g = net(x)
        emitted = g + torch.tensor([[0.1, -0.05]], dtype=torch.float64)
        modulation = net.learn_(x, emitted, torch.tensor([0.7], dtype=torch.float64), g,
                                baseline=torch.tensor([0.4], dtype=torch.float64))
        assert modulation.item() == pytest.approx(0.3)
        expected = 0.2 + 0.5 * 0.3 * torch.tensor([0.1, -0.05], dtype=torch.float64)[:, None] * (x[0][None] - 0.2)
        torch.testing.assert_close(net.weight, expected)
        assert net.reward_baseline.item() == 0.0  # the running mean did not move
        with pytest.raises(ValueError, match="baseline"):
            net.learn_(x, emitted, 1.0, g, baseline=torch.ones(3, dtype=torch.float64))

    @pytest.mark.parametrize("baseline", [True, False])
    def test_the_sequence_is_the_checked_step_row_by_row(self, baseline):
        """learn_sequence_ (its stream checked once, the rows unchecked) is T checked learn_ calls:
        the same weights, running mean, gates and rewards, bit for bit."""
        torch.manual_seed(2)
        a, b = GatingNetwork(baseline_rate=0.3), GatingNetwork(baseline_rate=0.3)
        x = torch.rand(4, 5)
        rewards, bases = torch.rand(4), torch.rand(4)
        gen_a, gen_b = torch.Generator().manual_seed(5), torch.Generator().manual_seed(5)
        steps = []
        for t in range(4):
            g = a(x[t:t + 1])
            emitted = a.explore(g, gen_a)
            a.learn_(x[t:t + 1], emitted, rewards[t:t + 1], g, bases[t:t + 1] if baseline else None)
            steps.append((g, emitted))
        gates, emitted, reward = b.learn_sequence_(
            x, lambda t, e, g: (rewards[t:t + 1], bases[t:t + 1] if baseline else None), gen_b)
        assert torch.equal(gates, torch.cat([g for g, _ in steps])) and torch.equal(emitted, torch.cat([e for _, e in steps]))
        assert torch.equal(reward, rewards)
        for name, value in a.state_dict().items():
            assert torch.equal(value, b.state_dict()[name]), name
        assert not torch.equal(a.weight, GatingNetwork().weight)


class TestGatingNetwork:
    def test_forward_is_clamped_linear(self):
        net = GatingNetwork(max_gate=1.0, gain=1.0)
        net.weight.copy_(torch.tensor([[1.0, 0, 0, 2.0, 0], [0, -1.0, 0, 0, 1.0]]))
        x = torch.tensor([[0.1, 0.5, 0.0, 0.3, 0.2], [0.0, 0.0, 0.0, 0.9, 0.0]])
        torch.testing.assert_close(net(x), torch.tensor([[0.7, 0.0], [1.0, 0.0]]))

    def test_inputs_in_the_papers_order(self):
        assert GATING_INPUTS == ("mUV", "mUT", "mMM", "rV", "rT")
        x = gating_inputs(torch.tensor([[0.2, 0.4]]), torch.zeros(1, 0), torch.tensor([[1.0]]), torch.tensor([0.6]),
                          torch.tensor([[0.8, 0, 0, 0, 0, 0, 0, 0]]))
        torch.testing.assert_close(x, torch.tensor([[0.3, 0.0, 1.0, 0.6, 0.1]]))

    @pytest.mark.parametrize("seed", [0, 1])
    def test_learns_the_optimal_context_dependent_gate(self, seed):
        """A toy world with a concave reward: in context A (light) the vision gate should be 0.5
        and touch 0, in B (dark) touch 0.5 and vision 0; q = -(good - 0.5)^2 - bad. The weights
        are shared across contexts, so the optimum, worked out by hand over w >= 0, is
        light (0.4375, 0), dark (0.0547, 0.5). The default rule with the unperturbed baseline
        reaches it within 0.1; eq. (2) times q as written with negative weights allowed (the
        earlier default) runs the dark touch gate into max_gate, climbing against the reward."""
        def reward(e, light):
            good, bad = (e[:, 0], e[:, 1]) if light else (e[:, 1], e[:, 0])
            return -(good - 0.5) ** 2 - bad
        contexts = torch.tensor([[0.1, 0.0, 0.0, 0.1, 0.6], [0.1, 0.0, 0.0, 0.8, 0.0]])  # dark, light
        optimum = torch.tensor([[0.0547, 0.5], [0.4375, 0.0]])
        for decay, low in (("none", 0.0), ("modulated", -5.0)):
            gen = torch.Generator().manual_seed(seed)
            net = GatingNetwork(decay=decay, min_weight=low)
            for step in range(4000):
                x = contexts[step % 2:step % 2 + 1]
                g = net(x)
                e = net.explore(g, gen)
                net.learn_(x, e, reward(e, step % 2), g, baseline=reward(g, step % 2))
            if decay == "none":
                torch.testing.assert_close(net(contexts), optimum, atol=0.1, rtol=0)
            else:
                assert net(contexts)[0, 1] == net.max_gate

    def test_state_dict_round_trip(self):
        net = GatingNetwork(baseline_rate=0.1)
        net.learn_(torch.rand(3, 5), torch.rand(3, 2), torch.rand(3))
        fresh = GatingNetwork(baseline_rate=0.1)
        fresh.load_state_dict(net.state_dict())
        x = torch.rand(4, 5)
        torch.testing.assert_close(fresh(x), net(x))
        assert fresh.n_updates.item() == 1
        net.reset_state()
        assert torch.all(net.weight == net.initial_weight)

    def test_errors(self):
        with pytest.raises(ValueError, match="post"):
            GatingNetwork(post="gradient")
        with pytest.raises(ValueError, match=r"\(B, 5\)"):
            GatingNetwork()(torch.zeros(1, 4))
        with pytest.raises(ValueError, match="one value per sample"):
            GatingNetwork().learn_(torch.zeros(2, 5), torch.zeros(2, 2), torch.zeros(3))
        with pytest.raises(ValueError, match="non-finite"):
            GatingNetwork().learn_(torch.zeros(1, 5), torch.zeros(1, 2), float("nan"))


def test_batch_update_is_the_mean_of_the_papers_rule_per_sample():
    torch.manual_seed(4)
    net = GatingNetwork(lr=0.3, post="rate", decay="modulated", min_weight=-100, max_weight=100)
    net.weight.uniform_(-1, 1)
    w0 = net.weight.clone()
    x, emitted, q = torch.rand(4, 5), torch.rand(4, 2), torch.randn(4)
    net.learn_(x, emitted, q)
    expected = w0 + sum(0.3 * q[b] * emitted[b][:, None] * (x[b][None] - w0) for b in range(4)) / 4  # eq. (2) x q
    torch.testing.assert_close(net.weight, expected)


# -- boundary fuzzing: only named errors, and nothing that passes the checks leaves non-finite weights
from fuzz_strategies import FUZZ, call, shaped, special, tensors  # noqa: E402
from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from torchgf.nn import PlaceCodeReward  # noqa: E402


@FUZZ
@given(data=st.data())
def test_fuzz_gating_network(data):
    net = GatingNetwork()
    before = net.weight.detach().clone()
    inputs = data.draw(st.one_of(tensors(), shaped((None, 5))))
    gates = call(net, inputs)  # the forward checks shapes, dtypes and devices, not values
    if gates is not None:
        assert gates.shape == (inputs.shape[0], 2)
    emitted = data.draw(st.one_of(tensors(), shaped((inputs.shape[0] if inputs.ndim else 1, 2))))
    reward = data.draw(st.one_of(st.floats(-2, 2), special, tensors(max_dims=1)))
    if call(net.learn_, inputs, emitted, reward) is None:
        assert torch.equal(net.weight, before)  # a refused update changes nothing
    assert bool(torch.isfinite(net.weight).all())
    spread, activity = data.draw(tensors(max_dims=1)), data.draw(tensors(max_dims=1))
    q = call(PlaceCodeReward(), spread, activity)
    if q is not None:
        assert q.shape == spread.shape


# -- issue 15: every hyper-parameter finite and in range -------------------------------------------

@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
@pytest.mark.parametrize("arg", ["initial_weight", "gain", "lr", "exploration_std", "max_gate", "baseline_rate",
                                 "min_weight", "max_weight"])
def test_non_finite_hyper_parameters_are_refused(arg, bad):
    with pytest.raises(ValueError, match=f"{arg} must be a finite number"):
        GatingNetwork(**{arg: bad})


@pytest.mark.parametrize("arg, value", [("lr", -0.1), ("gain", 0.0), ("max_gate", 0.0), ("exploration_std", -1.0),
                                        ("baseline_rate", 1.5), ("initial_weight", 10.0)])
def test_out_of_range_hyper_parameters_are_refused(arg, value):
    with pytest.raises(ValueError, match=f"{arg} must lie in"):
        GatingNetwork(**{arg: value})


@pytest.mark.parametrize("arg", ["sigma_opt", "sigma_size", "d_size", "act_opt", "sigma_act", "d_act"])
def test_reward_constants_must_be_finite(arg):
    with pytest.raises(ValueError, match=f"{arg} must be a finite number"):
        PlaceCodeReward(**{arg: float("nan")})


def test_path_integration_agreement_against_a_hand_computation():
    from torchgf.functional import path_integration_agreement

    allo = torch.tensor([[0.0, 0.0], [0.3, 0.4]])
    idio = torch.tensor([[0.0, 0.0], [0.0, 0.0]])
    torch.testing.assert_close(path_integration_agreement(allo, idio, 0.05), torch.tensor([0.0, -0.5 / 0.05]))


def test_calibrated_reward_constants_against_a_hand_computation():
    """Two idiothetic cells at (0, 0) and (1, 0) both at rate 1: the code's spread is 0.5 m and its
    activity 1; four place cells on the unit square spread sqrt(0.5) m when all fire alike, so
    sigma_size = (sqrt(0.5) - 0.5) / 2 and d_size = exp(-2); a given constant wins."""
    from torchgf.functional.gating import calibrated_reward_constants

    rates = torch.ones(1, 2, dtype=torch.float64)
    centres = torch.tensor([[0.0, 0.0], [1.0, 0.0]], dtype=torch.float64)
    square = torch.tensor([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]], dtype=torch.float64)
    c = calibrated_reward_constants(rates, centres, square, d_act=0.0)
    assert c["sigma_opt"] == pytest.approx(0.5) and c["act_opt"] == pytest.approx(1.0)
    assert c["uniform_spread"] == pytest.approx(math.sqrt(0.5))
    assert c["sigma_size"] == pytest.approx((math.sqrt(0.5) - 0.5) / 2)
    assert c["d_size"] == pytest.approx(math.exp(-2.0)) and c["sigma_act"] == pytest.approx(0.5) and c["d_act"] == 0.0
    given = calibrated_reward_constants(rates, centres, square, sigma_opt=0.2, d_act=0.1)
    assert given["sigma_opt"] == 0.2 and given["d_act"] == 0.1
    assert given["sigma_size"] == pytest.approx((math.sqrt(0.5) - 0.2) / 2)
