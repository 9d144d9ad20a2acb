"""The tool-use study without the simulator: the reach of a field along an axis against an
analytic value, and the two tool-map variants on a synthetic planar three-link arm drawn in a
small image (each taxel seen at a known pixel, the stick along the hand)."""

import math
from types import SimpleNamespace

import pytest
import torch

from torchgf.experiments import tool_reach as U
from torchgf.models import MultiJointBodySchema, ReadoutSettings

H, W = 40, 50
LINKS = (16.0, 12.0, 5.0)  # px
TAXELS = {"upper_arm": 4, "forearm": 3, "hand": 2}
PX_PER_M = 50.0
SEE = lambda event: (event.target_px, event.seen)  # noqa: E731  the synthetic world's events carry where the target is


def capsule(a, b, sigma, h=H, w=W):
    """exp(-d^2 / 2 sigma^2), d the distance to the segment a-b: a field whose 0.5 level lies
    sigma sqrt(2 ln 2) beyond the segment's ends."""
    ys, xs = torch.meshgrid(torch.arange(h, dtype=torch.float64), torch.arange(w, dtype=torch.float64), indexing="ij")
    ab = b - a
    t = (((xs - a[0]) * ab[0] + (ys - a[1]) * ab[1]) / ab.dot(ab)).clamp(0, 1)
    d = torch.hypot(xs - (a[0] + t * ab[0]), ys - (a[1] + t * ab[1]))
    return torch.exp(-d**2 / (2 * sigma**2))


@pytest.mark.parametrize("angle_deg", [0.0, 33.0, 90.0, 200.0])
def test_extent_along_axis_matches_the_analytic_edge(angle_deg):
    u = torch.tensor([math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))], dtype=torch.float64)
    a, b = torch.tensor([25.0, 20.0]) - 6 * u, torch.tensor([25.0, 20.0]) + 9 * u
    sigma = 3.0
    field = capsule(a, b, sigma)[None]
    grip = (a + 2 * u)[None]  # 2 px in from the segment's near end
    far, extent = U.extent_along_axis(field, grip, (grip + 5 * u), level=0.5)
    half = sigma * math.sqrt(2 * math.log(2))
    assert float(far) == pytest.approx(13.0 + half, abs=0.05)
    assert float(extent) == pytest.approx(15.0 + 2 * half, abs=0.1)
    # a grip outside the field: no reach
    far, extent = U.extent_along_axis(field, torch.tensor([[2.0, 2.0]]), torch.tensor([[3.0, 2.0]]))
    assert float(far) == 0.0 and float(extent) == 0.0


class PlanarWorld:
    """Three planar links from a shoulder, taxels evenly along each, the stick along the hand."""

    joint_ranges_deg = ((-30.0, 30.0), (20.0, 80.0), (-30.0, 30.0))
    height, width = H, W

    def __init__(self):
        self.parts, start = {}, 0
        for name, n in TAXELS.items():
            self.parts[name] = slice(start, start + n)
            start += n
        self.n_taxels, self.tool_length = start, None
        self.set_pose(torch.tensor([0.0, 45.0, 0.0]))

    def random_pose(self, generator):
        low = torch.tensor([r[0] for r in self.joint_ranges_deg])
        high = torch.tensor([r[1] for r in self.joint_ranges_deg])
        return low + torch.rand(3, generator=generator) * (high - low)

    def set_pose(self, angles):
        self.angles = torch.as_tensor(angles, dtype=torch.float64)
        points, direction, heading = [torch.tensor([8.0, 20.0], dtype=torch.float64)], [], 0.0
        for length, a in zip(LINKS, self.angles.tolist()):
            heading += math.radians(a)
            d = torch.tensor([math.cos(heading), math.sin(heading)], dtype=torch.float64)
            points.append(points[-1] + length * d)
            direction.append(d)
        self.joints, self.directions = points, direction
        self.taxel_px = torch.cat([torch.stack([points[k] + (i + 0.5) / n * (points[k + 1] - points[k]) for i in range(n)])
                                   for k, n in enumerate(TAXELS.values())])

    def hide_target(self):
        pass

    def touch_event(self, part, generator):
        sl = self.parts[part]
        taxel = sl.start + int(torch.randint(sl.stop - sl.start, (), generator=generator))
        touch = torch.zeros(self.n_taxels)
        touch[taxel] = 1.0
        return SimpleNamespace(touch=touch, target_px=self.taxel_px[taxel].float(), seen=True)

    def attach_tool(self, length_m):
        self.tool_length = length_m * PX_PER_M

    def detach_tool(self):
        self.tool_length = None

    def tool_axis_px(self):
        return self.joints[-1].clone(), self.joints[-1] + self.tool_length * self.directions[-1]

    def tool_silhouette(self):
        """The stick drawn as the pixels within 1 px of its axis."""
        grip, tip = self.tool_axis_px()
        return capsule(grip, tip, 1.0) > math.exp(-0.5)

    # the camera sees the plane as it is: a point (x, y, 0) px at pixel (x, y)
    camera = SimpleNamespace(project=lambda xyz: torch.as_tensor(xyz)[..., :2].clone())

    def tool_contact(self, along):
        """A touch of the stick at ``along``: seen exactly on its axis."""
        grip, tip = self.tool_axis_px()
        point = torch.cat([grip + along * (tip - grip), torch.zeros(1, dtype=grip.dtype)])
        return point, point

    def tool_touch_event(self, generator):
        grip, tip = self.tool_axis_px()
        along = float(torch.rand((), generator=generator))
        touch = torch.zeros(self.n_taxels)
        touch[self.parts["hand"].stop - 1] = 1.0  # the grip taxel
        return SimpleNamespace(touch=touch, target_px=(grip + along * (tip - grip)).float(), seen=True)


def learned_model(world, n_events=300):
    parts = {name: (sl.stop - sl.start, tuple(range(k + 1))) for k, (name, sl) in enumerate(world.parts.items())}
    model = MultiJointBodySchema(parts, H, W, joint_ranges_deg=world.joint_ranges_deg, units_by_depth=(12, 6, 4),
                                 teaching_sigma_px=1.5, readout=ReadoutSettings(mask_sigma_px=3.0, large_filter=3))
    U.learn_from(U.teacher(model), U.touch_events(world, n_events, torch.Generator().manual_seed(0), see=SEE), 32, "cpu")
    return model


@pytest.fixture(scope="module")
def world_and_model():
    world = PlanarWorld()
    return world, learned_model(world)


class HeldStill(PlanarWorld):
    """The same world with the arm at one pose for every event after the body schema is learned."""

    def __init__(self, pose):
        super().__init__()
        self.pose = pose

    def random_pose(self, generator):
        torch.rand((), generator=generator)  # the stream draws on as in PlanarWorld
        return self.pose.clone()


def test_the_separate_tool_map_extends_the_field_to_the_tip_and_leaves_the_bare_arm_as_it_was(world_and_model):
    _, model = world_and_model
    before = [p.clone() for p in model.parameters()]
    pose = torch.tensor([-20.0, 40.0, -20.0])  # the stick horizontal, its tip inside the image
    world = HeldStill(pose)
    # at one pose every tool touch reads the same joint code: the tool map learns the mean of the
    # teaching fields along the stick, a line from the grip to the tip
    r = U.run_variant(world, model, "separate", pose[None], length_m=0.16, n_tool_touches=60, n_bare_touches=8, eval_every=30,
                      tool_outputs="separable",
                      batch_size=4, level=0.5, seed=1, see=SEE)
    m = U.variant_metrics(r, 0.9)
    assert m["pps_far_over_length_before"] < 0.6
    assert m["pps_far_over_length_holding"] >= 0.9
    assert m["tool_touches_to_reach"] in (30, 60)
    assert m["iou_with_pre_tool_at_removal"] == 1.0  # the body schema was not written
    assert all(torch.equal(a, b) for a, b in zip(before, model.parameters()))  # the caller's model untouched
    assert [c["touches"] for c in m["tool_curve"]] == [0, 30, 60]
    assert [c["touches"] for c in m["bare_curve"]] == [0, 8]


def test_extent_on_axis_is_the_spread_of_the_fields_pixels_along_the_axis():
    mask = torch.zeros(1, H, W, dtype=torch.bool)
    mask[0, 5, 10:30] = True  # a bar of 20 pixels along x: its centres span 19 px
    grip, tip = torch.tensor([[10.0, 5.0]]), torch.tensor([[30.0, 5.0]])
    assert float(U.extent_on_axis(mask, grip, tip)) == pytest.approx(19.0)
    mask[0, 5:25, 10] = True  # a bar across the axis adds nothing along it
    assert float(U.extent_on_axis(mask, grip, tip)) == pytest.approx(19.0)
    assert math.isnan(float(U.extent_on_axis(torch.zeros(1, H, W, dtype=torch.bool), grip, tip)))


def test_reached_and_stayed_counts_only_a_reach_that_every_later_checkpoint_keeps():
    def curve(fars):
        return {"tool_curve": [{"touches": 20 * k, "pps_far_over_length": [f], "pps_extent_over_length": [f],
                                "schema_far_over_length": [f]} for k, f in enumerate(fars)],
                "bare_curve": [{"touches": 0, "iou_with_pre_tool": [1.0], "pps_far_over_length": [0.4]}],
                "stick_to_peak_ratio": [0.1]}

    transient = U.variant_metrics(curve([0.4, 0.95, 0.7, 0.92, 0.93]), 0.9)
    assert transient["tool_touches_to_reach"] == 20 and transient["tool_touches_to_reach_and_stay"] == 60
    assert U.variant_metrics(curve([0.4, 0.95, 0.7]), 0.9)["tool_touches_to_reach_and_stay"] is None


def test_a_pixel_tool_map_learns_a_field_along_the_stick_where_separable_outputs_learn_its_box(world_and_model):
    """At one pose with the stick diagonal, every tool touch reads the same joint code: a map
    learns the mean of the teaching fields along the stick. Pixel outputs hold that line; the
    separable outputs hold their row and column marginals' outer product, the stick's bounding box."""
    _, model = world_and_model
    pose = torch.tensor([-20.0, 40.0, 30.0])  # the hand, and the stick along it, at 50 degrees to the x axis
    world = HeldStill(pose)
    shapes = {}
    for outputs in ("separable", "pixels"):
        r = U.run_variant(world, model, "separate", pose[None], length_m=0.3, n_tool_touches=80, n_bare_touches=4,
                          eval_every=40, batch_size=4, level=0.5, seed=1, see=SEE, tool_outputs=outputs)
        shapes[outputs] = U.variant_metrics(r, 0.9)
    pixels, separable = shapes["pixels"], shapes["separable"]
    grip, tip = world.tool_axis_px() if world.attach_tool(0.3) is None else None
    world.detach_tool()
    assert abs(float((tip - grip)[0])) > 5 and abs(float((tip - grip)[1])) > 5  # a diagonal stick
    # along the stick, not its bounding box's diagonal; the denoising trims the line's ends, where
    # the mean of the teaching fields falls to half
    assert 0.6 <= pixels["tool_field_extent_over_length_holding"] <= 1.3
    assert pixels["tool_field_iou_with_stick_holding"] > 0.35
    assert pixels["tool_field_iou_with_stick_holding"] > separable["tool_field_iou_with_stick_holding"] + 0.1
    assert pixels["iou_with_pre_tool_at_removal"] == 1.0


@pytest.mark.parametrize("step", ["running_mean", "fixed"])
def test_the_pixel_tool_maps_running_mean_step_learns_the_mean_of_what_it_saw(world_and_model, step):
    """At one pose, touches seen at random points: the running-mean step's field is exactly the
    mean of their teaching fields; the fixed step's leans to the last ones."""
    _, model = world_and_model
    tool = U.PixelToolMap(model, step=step)
    g = torch.Generator().manual_seed(5)
    px = torch.rand(12, 2, generator=g) * torch.tensor([W - 1.0, H - 1.0])
    angles = torch.tensor([[-20.0, 40.0, 30.0]]).expand(12, 3)
    touch = torch.zeros(12, TAXELS["hand"])
    touch[:, -1] = 1.0
    fields = tool.teaching_field(px)
    for start in (0, 5):  # two batches: the step carries across them
        sl = slice(start, 12 if start else 5)
        tool.learn_(angles[sl], touch[sl], fields[sl])
    learned = tool.body_schema(angles[:1])[0]
    mean = fields.double().mean(0)
    if step == "running_mean":
        torch.testing.assert_close(learned.double(), mean, rtol=1e-4, atol=1e-5)
    else:
        assert (learned.double() - mean).abs().max() > 0.05
    with pytest.raises(ValueError, match="step must be one of"):
        U.PixelToolMap(model, step="adam")


def test_an_unknown_tool_output_is_refused(world_and_model):
    with pytest.raises(ValueError, match="tool_outputs must be one of"):
        U.ToolUse(world_and_model[1], "separate", tool_outputs="voxels")


def test_the_shared_map_writes_the_tool_into_the_body_schema(world_and_model):
    world, model = world_and_model
    poses = torch.stack([world.random_pose(torch.Generator().manual_seed(k + 10)) for k in range(2)])
    study = U.ToolUse(model, "shared")
    angles = poses.float()
    pre = study.denoised(angles, holding=False).clone()
    shared = U.ToolUse(__import__("copy").deepcopy(model), "shared")
    world.attach_tool(0.3)
    rows = U.touch_events(world, 60, torch.Generator().manual_seed(3), tool=True, see=SEE)
    U.learn_from(shared.learn_tool_touch, rows, 4, "cpu")
    world.detach_tool()
    hand = model.fields["hand"]
    grip = world.parts["hand"].stop - 1 - world.parts["hand"].start
    rows_of = slice(grip * hand.n_code, (grip + 1) * hand.n_code)
    assert not torch.equal(shared.model.fields["hand"].weight[rows_of], hand.weight[rows_of])  # the grip taxel learned
    assert torch.equal(shared.model.fields["hand"].weight[: grip * hand.n_code], hand.weight[: grip * hand.n_code])
    assert torch.equal(shared.model.fields["upper_arm"].weight, model.fields["upper_arm"].weight)
    assert torch.equal(study.denoised(angles, holding=False), pre)


def test_an_unknown_variant_is_refused(world_and_model):
    with pytest.raises(ValueError, match="tool_map must be one of"):
        U.ToolUse(world_and_model[1], "borrowed")


def test_tool_use_debug_end_to_end(tmp_path):
    """``experiment=tool_use`` in its debug size through the Hydra config tree: both variants
    measured, and the separate tool map, which never writes the body schema, leaves the bare arm's
    field exactly as it was and can only add reach while the tool is held."""
    import json

    pytest.importorskip("pybullet")
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from torchgf.experiments import register_configs, run_experiment
    from torchgf.resources import config_dir

    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["experiment=tool_use", "debug=tool_use", "threads=1"])
    run_experiment(cfg, run_dir=tmp_path)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["experiment"] == "tool_use" and set(metrics["variants"]) == {"shared", "separate"}
    for name, variant in metrics["variants"].items():
        curve = variant["tool_curve"]
        assert [c["touches"] for c in curve] == list(range(0, cfg.experiment.n_tool_touches + 1, cfg.experiment.eval_every))
        assert curve[0]["pps_far_over_length"] == variant["pps_far_over_length_before"], name
    separate = metrics["variants"]["separate"]
    assert separate["iou_with_pre_tool_at_removal"] == 1.0 and separate["iou_with_pre_tool_at_removal_min"] == 1.0
    assert all(c["pps_far_over_length"] >= separate["pps_far_over_length_before"] for c in separate["tool_curve"])
    for fig in ("tool_fields", "tool_reach_curves"):
        assert (tmp_path / f"{fig}.png").stat().st_size > 10_000


class TrueFrameSchema(MultiJointBodySchema):
    """The synthetic arm's body schema as it would be learned perfectly for the frame's purpose:
    each part's field a Gaussian blob at its link's true midpoint (PlanarWorld's geometry)."""

    def body_schema(self, angles_deg, parts=None):
        world = PlanarWorld()
        link = {"upper_arm": 0, "forearm": 1, "hand": 2}
        names = self._parts(parts)
        fields = []
        for pose in angles_deg:
            world.set_pose(pose.double())
            f = torch.zeros(H, W, dtype=torch.float64)
            for name in names:
                k = link[name]
                f = f + capsule((world.joints[k] + world.joints[k + 1]) / 2, (world.joints[k] + world.joints[k + 1]) / 2 + 1e-6, 2.0)
            fields.append(f.float())
        return torch.stack(fields)


def test_a_hand_frame_tool_map_holds_the_stick_at_poses_it_was_never_touched_at(world_and_model):
    """Tool touches at random poses, the field read at held-out ones: in the hand's frame the stick
    is where it always is, so the field lies along it; the separable map, whose code generalises
    between poses, does not."""
    _, learned = world_and_model
    model = TrueFrameSchema({n: (f.n_taxels, f.joints) for n, f in learned.fields.items()}, H, W,
                            joint_ranges_deg=PlanarWorld.joint_ranges_deg, units_by_depth=(12, 6, 4),
                            teaching_sigma_px=1.5, readout=ReadoutSettings(mask_sigma_px=3.0, large_filter=3))
    for name, part in learned.fields.items():
        model.fields[name].weight.copy_(part.weight)  # the separable map's start: the learned schema
    world = PlanarWorld()
    frame = U.HandFrameToolMap(model)
    origin, axis = frame.frames(torch.tensor([[0.0, 45.0, 0.0]]))
    world.set_pose(torch.tensor([0.0, 45.0, 0.0]))
    torch.testing.assert_close(origin[0].double(), (world.joints[2] + world.joints[3]) / 2, atol=1e-3, rtol=0)
    g = torch.Generator().manual_seed(7)
    poses = torch.stack([world.random_pose(g) for _ in range(4)])
    shapes = {}
    for outputs in ("separable", "hand_frame"):
        r = U.run_variant(world, model, "separate", poses, length_m=0.16, n_tool_touches=160, n_bare_touches=4,
                          eval_every=80, batch_size=8, level=0.5, seed=1, see=SEE, tool_outputs=outputs)
        shapes[outputs] = U.variant_metrics(r, 0.9)
    frame_map, separable = shapes["hand_frame"], shapes["separable"]
    assert 0.6 <= frame_map["tool_field_extent_over_length_holding"] <= 1.4
    assert frame_map["tool_field_iou_with_stick_holding"] > separable["tool_field_iou_with_stick_holding"] + 0.15
    assert frame_map["iou_with_pre_tool_at_removal"] == 1.0


def test_a_hand_frame_tool_map_needs_the_part_before_the_hand(world_and_model):
    _, model = world_and_model
    one = MultiJointBodySchema({"hand": (2, (0, 1, 2))}, H, W, joint_ranges_deg=PlanarWorld.joint_ranges_deg,
                               units_by_depth=(12, 6, 4))
    with pytest.raises(ValueError, match="needs a part over the joints"):
        U.HandFrameToolMap(one)


def test_the_tool_fields_ceiling_reaches_the_tip_and_narrows_with_the_teaching_field(world_and_model):
    """The oracle tool field (the mean of the teaching fields of touches all along the stick,
    denoised): that mean crosses half its plateau at the segment's ends (erf(0) = 1/2) and the
    larger filter, symmetric, keeps that edge; the smaller one (3 px, on a binary line) can take a
    pixel off each end of a thin line, so its extent along the stick is the stick's length to
    within 2 px; and a wider teaching field gives a wider line, so a lower IoU with the stick's
    silhouette."""
    _, learned = world_and_model
    world = PlanarWorld()
    poses = torch.tensor([[-30.0, 80.0, -30.0], [-20.0, 60.0, 0.0]])  # the stick inside the image
    ious = {}
    for sigma in (1.0, 3.0):
        model = MultiJointBodySchema({n: (f.n_taxels, f.joints) for n, f in learned.fields.items()}, H, W,
                                     joint_ranges_deg=PlanarWorld.joint_ranges_deg, units_by_depth=(12, 6, 4),
                                     teaching_sigma_px=sigma, readout=ReadoutSettings(mask_sigma_px=3.0, large_filter=3))
        oracle = U.tool_field_oracle(world, model, poses, length_m=0.24)
        lengths = []
        for pose in poses:
            world.set_pose(pose)
            world.attach_tool(0.24)
            grip, tip = world.tool_axis_px()
            world.detach_tool()
            lengths.append(float((tip - grip).norm()))
        for extent, length in zip(oracle["tool_field_extent_over_length"], lengths):
            assert abs(extent * length - length) <= 2.0, (sigma, extent, length)
        ious[sigma] = oracle["tool_field_iou_with_stick"]
        assert len(oracle["denoised_stick_iou"]) == 2 and all(0.0 < v <= 1.0 for v in oracle["denoised_stick_iou"])
    assert all(wide < narrow for wide, narrow in zip(ious[3.0], ious[1.0])), ious


def test_the_share_of_a_stick_in_view_is_its_clipped_length_over_its_length():
    """Hand-computed: inside, half out of the top, out along one axis only, and wholly out."""
    grip = torch.tensor([[10.0, 10.0], [10.0, 10.0], [5.0, 5.0], [-5.0, -5.0]])
    tip = torch.tensor([[18.0, 15.0], [10.0, -11.0], [25.0, 5.0], [-1.0, -9.0]])
    got = U.in_view_over_length(grip, tip, height=40, width=20)
    # all in; y from 10 to -0.5 of 10 to -11: 10.5 / 21; x from 5 to 19.5 of 5 to 25: 14.5 / 20; none
    assert got == pytest.approx([1.0, 10.5 / 21.0, 14.5 / 20.0, 0.0])


def test_a_hand_frame_tool_maps_own_wrist_code_keeps_the_schemas_range_and_width_in_spacings(world_and_model):
    _, model = world_and_model
    schema = model.fields["hand"].codes[-1]
    same = U.HandFrameToolMap(model)
    assert same.wrist_code.n_units == schema.n_units and torch.equal(same.wrist_code.centers, schema.centers)
    fine = U.HandFrameToolMap(model, wrist_units=4 * schema.n_units - 3)  # a unit between each two of the schema's, and two more
    assert (fine.wrist_code.low, fine.wrist_code.high) == (schema.low, schema.high)
    assert fine.wrist_code.spacing == pytest.approx(schema.spacing / 4)
    assert fine.wrist_code.sigma / fine.wrist_code.spacing == pytest.approx(schema.sigma / schema.spacing)
    assert fine.weight.shape[0] == fine.wrist_code.n_units == fine.visits.shape[0]
    with pytest.raises(ValueError, match="wrist_units must be an int >= 3"):
        U.HandFrameToolMap(model, wrist_units=2)
    with pytest.raises(ValueError, match="tool_outputs='pixels' has none"):
        U.tool_map_for(model, outputs="pixels", wrist_units=20)
