"""MultiJointBodySchema against naive references on small sizes: the full Kronecker product of the
joints' codes with every taxel, built with Python loops; the go-signal delta rule written out
sample by sample; and the readout it shares with BodySchema."""

import inspect
import itertools
import math

import pytest
import torch

from conftest import tolerance
from torchgf.models import BodySchema, MultiJointBodySchema, ReadoutSettings
from torchgf.models.multi_joint_body_schema import allot_units, separable_marginals

H, W = 6, 8
RANGES = ((0.0, 100.0), (-50.0, 50.0), (-90.0, 90.0))
# the forearm's and the hand's image speeds (px per degree of each joint) allot them unequal units per joint
PARTS = {"upper_arm": (3, (0,)), "forearm": (2, (0, 1), (1.0, 0.5)), "hand": (2, (0, 1, 2), (1.0, 0.6, 0.3))}


def small_model(device="cpu", dtype=torch.float32, **kw):
    kw = {"units_by_depth": (7, 6, 6), "motor_sigma_units": 0.6, "motor_truncate": 2.0, **kw}
    return MultiJointBodySchema(PARTS, H, W, joint_ranges_deg=RANGES, device=device, dtype=dtype, **kw)


def naive_code(value: float, low: float, high: float, n: int, sigma_units: float, truncate: float) -> list[float]:
    """A truncated Gaussian population code, unit length, by hand."""
    spacing = (high - low) / (n - 1)
    raw = []
    for i in range(n):
        d = (value - (low + i * spacing)) / (sigma_units * spacing)
        raw.append(math.exp(-0.5 * d * d) if abs(d) <= truncate else 0.0)
    norm = math.sqrt(sum(v * v for v in raw))
    return [v / norm for v in raw]


def naive_outputs(model, angles, part_name, weight_table):
    """Every taxel's separable output of one part, (T_part, H + W), by looping over the full
    product of the joints' codes: sum over (i_0, i_1, ...) of prod_m c_m[i_m] * W[t, i_0, i_1, ...]."""
    n_taxels, joints = PARTS[part_name][:2]
    ns = model.fields[part_name].n_units
    codes = [naive_code(float(angles[j]), *RANGES[j], n, 0.6, 2.0) for j, n in zip(joints, ns)]
    out = torch.zeros(n_taxels, H + W, dtype=torch.float64)
    for t in range(n_taxels):
        for units in itertools.product(*(range(n) for n in ns)):
            c = math.prod(codes[m][u] for m, u in enumerate(units))
            if c:
                out[t] += c * weight_table[(t,) + units].double()
    return out


def random_weights(model, generator):
    tables = {}
    for name, part in model.fields.items():
        n_taxels = PARTS[name][0]
        table = torch.randn((n_taxels,) + part.n_units + (H + W,), generator=generator, dtype=torch.float64)
        part.weight.copy_(table.reshape(part.weight.shape))
        tables[name] = table
    return tables


def test_composed_gain_field_matches_the_full_product(device, dtype):
    gen = torch.Generator().manual_seed(0)
    model = small_model(device, dtype)
    tables = random_weights(model, gen)
    angles = torch.tensor([[13.0, -20.0, 45.0], [88.0, 41.0, -77.0]], dtype=dtype, device=device)
    schema = model.body_schema(angles).cpu().double()
    for b in range(angles.shape[0]):
        expected = torch.zeros(H, W, dtype=torch.float64)
        for name in PARTS:
            z = naive_outputs(model, angles[b].cpu(), name, tables[name])
            expected += torch.einsum("th,tw->hw", z[:, :H], z[:, H:])
        torch.testing.assert_close(schema[b], expected, **tolerance(dtype))
    # one touched taxel (the forearm's second): the outer product of that taxel's outputs alone
    touch = torch.zeros(2, model.n_taxels, dtype=dtype, device=device)
    touch[:, model.slices["forearm"].start + 1] = 0.8
    field = model.arm_field(angles, touch).cpu().double()
    for b in range(2):
        z = 0.8 * naive_outputs(model, angles[b].cpu(), "forearm", tables["forearm"])[1]
        torch.testing.assert_close(field[b], torch.outer(z[:H], z[H:]), **tolerance(dtype))


def test_a_part_depends_only_on_its_joints():
    model = small_model()
    random_weights(model, torch.Generator().manual_seed(1))
    a = torch.tensor([[30.0, 10.0, 20.0]])
    b = torch.tensor([[30.0, -35.0, -60.0]])  # the upper arm's joint held, the others moved
    torch.testing.assert_close(model.body_schema(a, parts="upper_arm"), model.body_schema(b, parts="upper_arm"))
    assert not torch.allclose(model.body_schema(a, parts="forearm"), model.body_schema(b, parts="forearm"))


def test_learning_is_the_go_signal_delta_rule_and_writes_only_where_go_is_on(dtype):
    gen = torch.Generator().manual_seed(2)
    model = small_model(dtype=dtype)
    random_weights(model, gen)
    before = {name: p.weight.clone() for name, p in model.fields.items()}
    angles = torch.tensor([[20.0, 5.0, 10.0], [70.0, -30.0, 60.0], [50.0, 0.0, 0.0]], dtype=dtype)
    touch = torch.zeros(3, model.n_taxels, dtype=dtype)
    touch[0, 1] = 1.0                              # upper arm
    touch[1, model.slices["hand"].start] = 0.6     # hand
    touch[2, model.slices["forearm"].start] = 1.0  # touched, but its go-signal is off
    target = torch.rand(3, H, W, generator=gen, dtype=dtype)
    go = torch.tensor([1.0, 0.5, 0.0], dtype=dtype)
    loss = model.learn_(angles, touch, target, go)
    d = separable_marginals(target).double()
    expected_loss = 0.0
    for name, part in model.fields.items():
        n_taxels, joints = PARTS[name][:2]
        table = before[name].double().reshape((n_taxels,) + part.n_units + (H + W,)).clone()
        start = model.slices[name].start
        for b in range(2):  # the samples whose go-signal is on
            z = torch.zeros(H + W, dtype=torch.float64)
            for other, o_part in model.fields.items():  # the whole model's output for sample b
                o_table = before[other].double().reshape((PARTS[other][0],) + o_part.n_units + (H + W,))
                y = touch[b, model.slices[other]].double()
                z += (y[:, None] * naive_outputs(model, angles[b], other, o_table)).sum(0)
            if name == "upper_arm":
                expected_loss += 0.5 * float(go[b]) * float((z - d[b]).pow(2).sum())
            codes = [naive_code(float(angles[b, j]), *RANGES[j], n, 0.6, 2.0) for j, n in zip(joints, part.n_units)]
            for t in range(n_taxels):
                y = float(touch[b, start + t])
                for units in itertools.product(*(range(n) for n in part.n_units)):
                    c = math.prod(codes[m][u] for m, u in enumerate(units))
                    table[(t,) + units] -= model.lr * float(go[b]) * y * c * (z - d[b])
        torch.testing.assert_close(part.weight.double(), table.reshape(part.weight.shape), **tolerance(dtype))
    assert float(loss) == pytest.approx(expected_loss, rel=1e-4)
    # the sample with go = 0 wrote nothing: the forearm (touched only there) is unchanged
    assert torch.equal(model.fields["forearm"].weight, before["forearm"])


def test_no_touch_no_learning():
    model = small_model()
    random_weights(model, torch.Generator().manual_seed(3))
    before = [p.clone() for p in model.parameters()]
    touch = torch.full((2, model.n_taxels), model.touch_threshold)  # at the threshold: no touch
    loss = model.learn_(torch.tensor([[10.0, 0.0, 0.0], [90.0, 40.0, 80.0]]), touch, torch.rand(2, H, W))
    assert float(loss) == 0.0
    assert all(torch.equal(a, b) for a, b in zip(before, model.parameters()))


def test_separable_marginals_reconstruct_a_gaussian_bump(dtype):
    model = small_model(dtype=dtype)
    bump = model.teaching_field(torch.tensor([[3.3, 2.6]], dtype=dtype))
    m = separable_marginals(bump)
    torch.testing.assert_close(m[:, :H, None] * m[:, None, H:], bump, **tolerance(dtype))
    # learned at one pose, HE's field for that touch converges to the bump (the rule is exact)
    angles = torch.tensor([[40.0, 10.0, -20.0]], dtype=dtype)
    touch = torch.zeros(1, model.n_taxels, dtype=dtype)
    touch[0, model.slices["hand"].start + 1] = 1.0
    for _ in range(30):  # the error shrinks by (1 - lr) = 0.65 a step: 3e-6 after 30
        model.learn_(angles, touch, bump)
    torch.testing.assert_close(model.arm_field(angles, touch), bump, rtol=1e-3, atol=1e-3)


def test_units_are_allotted_by_image_speed():
    model = small_model()
    assert model.fields["upper_arm"].n_units == (7,)  # one joint: its depth's units
    assert model.fields["forearm"].n_units == (8, 4) and model.fields["hand"].n_units == (9, 5, 5)
    # the allotment keeps about the depth's budget and equalises the image distance of a unit spacing
    ranges = ((20.0, 100.0), (30.0, 120.0), (-45.0, 45.0))
    speed = (1.27, 0.82, 0.23)
    units = allot_units(25, ranges, speed)
    assert 0.9 < math.prod(units) / 25**3 < 1.1
    spacing_px = [(r[1] - r[0]) / (n - 1) * v for r, n, v in zip(ranges, units, speed)]
    assert max(spacing_px) / min(spacing_px) < 1.15
    assert allot_units(25, ranges) == (25, 25, 25)
    assert allot_units(4, ranges, (1.0, 1.0, 1e-3)) [2] == 3  # never under three units


def test_state_dict_round_trip():
    model = small_model()
    random_weights(model, torch.Generator().manual_seed(4))
    other = small_model()
    other.load_state_dict(model.state_dict())
    angles = torch.tensor([[33.0, -12.0, 70.0]])
    assert torch.equal(other.body_schema(angles), model.body_schema(angles))
    with pytest.raises(ValueError, match="saved for"):  # another range would decode the same units to other angles
        MultiJointBodySchema(PARTS, H, W, joint_ranges_deg=((0.0, 90.0),) + RANGES[1:], units_by_depth=(7, 6, 6),
                             motor_sigma_units=0.6, motor_truncate=2.0).load_state_dict(model.state_dict())


def test_shared_defaults_are_body_schemas():
    """The readout's settings have one home (ReadoutSettings, both models' default); the HE settings the
    two models share by name take the same values."""
    ours, theirs = inspect.signature(MultiJointBodySchema).parameters, inspect.signature(BodySchema).parameters
    assert ours["readout"].default == theirs["readout"].default == ReadoutSettings()
    shared = ("motor_sigma_units", "motor_truncate", "teaching_sigma_px", "touch_threshold", "height", "width")
    assert {k: ours[k].default for k in shared} == {k: theirs[k].default for k in shared}
    assert small_model().readout.winner.subpixel == BodySchema(4).readout.winner.subpixel == ReadoutSettings().winner_subpixel


def test_relate_reads_a_touch_and_a_target_as_body_schema_does():
    model = small_model()
    field = torch.zeros(2, H, W)
    field[:, 2:4, 2:5] = 1.0
    touch = torch.zeros(2, model.n_taxels)
    touch[1, 0] = 1.0
    r = model.relate(field, torch.tensor([[3.0, 3.0], [7.0, 5.0]]), touch)
    ref = BodySchema(4, H, W).relate(field, torch.tensor([[3.0, 3.0], [7.0, 5.0]]), torch.tensor([[0.0] * 4, [1.0, 0, 0, 0]]))
    for a, b in zip(r, ref):
        torch.testing.assert_close(a, b, equal_nan=True)


@pytest.mark.parametrize("call, match", [
    (lambda m: m.body_schema(torch.zeros(2, 2)), r"angles_deg must have shape \(B, J=3\)"),
    (lambda m: m.body_schema(torch.tensor([[150.0, 0.0, 0.0]])), "150"),
    (lambda m: m.learn_(torch.zeros(1, 3), torch.zeros(1, 6), torch.zeros(1, H, W)), r"touch must have shape \(B=1, T=7\)"),
    (lambda m: m.learn_(torch.zeros(1, 3), torch.zeros(1, 7), torch.zeros(1, H, W + 1)), r"target_field must have shape"),
    (lambda m: m.learn_(torch.zeros(1, 3), torch.full((1, 7), float("nan")), torch.zeros(1, H, W)), "touch holds non-finite"),
    (lambda m: m.learn_(torch.zeros(1, 3), torch.zeros(1, 7), torch.zeros(1, H, W), torch.tensor([-1.0])), "go must be >= 0"),
    (lambda m: m.body_schema(torch.zeros(1, 3), parts="tail"), "parts must be among"),
])
def test_bad_input_is_refused_by_name(call, match):
    with pytest.raises((ValueError, TypeError), match=match):
        call(small_model())


@pytest.mark.parametrize("kwargs, match", [
    ({"parts": {}}, "parts must be a non-empty dict"),
    ({"parts": {"hand": (2, (0, 5))}}, r"joint indices in \[0, 3\)"),
    ({"joint_ranges_deg": ((0.0, 100.0), (10.0, 10.0), (0.0, 1.0))}, "high > low"),
    ({"units_by_depth": (7, 2, 6)}, "units_by_depth must be ints >= 3"),
    ({"units_by_depth": (7, 6)}, "depends on 3 joints"),
    ({"parts": {"hand": (2, (0, 1), (1.0,))}}, "image_px_per_deg must be 2 finite numbers > 0"),
    ({"parts": {"hand": (2, (0, 1), (1.0, float("nan")))}}, "image_px_per_deg must be 2 finite numbers > 0"),
])
def test_bad_settings_are_refused_by_name(kwargs, match):
    args = {"parts": PARTS, "joint_ranges_deg": RANGES, **kwargs}
    with pytest.raises(ValueError, match=match):
        MultiJointBodySchema(args.pop("parts"), H, W, **args)


def test_part_copy_is_the_named_parts_alone():
    model = small_model()
    random_weights(model, torch.Generator().manual_seed(5))
    hand = model.part_copy(["hand"], keep_weights=True)
    angles = torch.tensor([[33.0, -12.0, 70.0]])
    assert hand.n_taxels == PARTS["hand"][0] and list(hand.fields) == ["hand"]
    torch.testing.assert_close(hand.body_schema(angles), model.body_schema(angles, parts="hand"))
    empty = model.part_copy("hand")
    assert not empty.body_schema(angles).any()
    assert not torch.equal(model.fields["hand"].weight, empty.fields["hand"].weight)  # the model kept its own


def test_denoise_by_part_keeps_a_part_that_peaks_low():
    model = small_model(readout=ReadoutSettings(large_filter=1, small_filter=1))  # no smoothing on the 6 x 8 field
    angles = torch.tensor([[50.0, 0.0, 0.0]])
    bump = model.teaching_field(torch.tensor([[1.5, 1.5]]))
    weak = 0.2 * model.teaching_field(torch.tensor([[6.0, 4.0]]))
    for part, target in (("upper_arm", bump), ("hand", weak)):
        touch = torch.zeros(1, model.n_taxels)
        touch[0, model.slices[part].start] = 1.0
        for _ in range(40):
            model.learn_(angles, touch, target)
    whole = model.denoise(model.body_schema(angles))
    by_part = model.denoise_by_part(angles)
    hand = model.denoise(model.body_schema(angles, "hand"))
    assert hand.any() and not (whole * hand).any()  # the whole field's threshold erases the weak hand
    upper = model.denoise(model.body_schema(angles, "upper_arm"))  # the forearm learned nothing: empty
    assert torch.equal(by_part, torch.maximum(upper, hand))


def test_odd_size_is_the_nearest_odd_integer_ties_upward():
    from torchgf.models.peripersonal_readout import odd_size

    for k in range(1, 400):
        size = k / 8
        nearest = min(range(1, 61, 2), key=lambda n: (abs(n - size), -n))  # naive: every odd size, ties to the larger
        assert odd_size(size) == nearest, size


def test_readout_settings_for_a_finer_camera_cover_the_same_angles():
    settings = ReadoutSettings()
    assert settings.for_camera_scale(1) is settings
    twice = settings.for_camera_scale(2.0)
    assert (twice.target_sigma_px, twice.mask_sigma_px) == (2 * settings.target_sigma_px, 2 * settings.mask_sigma_px)
    assert (twice.large_filter, twice.small_filter) == (15, 7)  # 14 and 6 to the odd size above (ties upward)
    assert (twice.large_threshold, twice.small_threshold, twice.orientation_floor, twice.winner_subpixel) == (
        settings.large_threshold, settings.small_threshold, settings.orientation_floor, settings.winner_subpixel)
    with pytest.raises(ValueError, match="scale"):
        settings.for_camera_scale(0.0)
