"""The gain-field benchmark's records: the issue's schema, every method, finite numbers.

Tiny cases only (monkeypatched): this checks what the benchmark writes, never how fast it is."""

import json
import math
import sys
from pathlib import Path

import pytest

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"

METHODS = {"torchgf_full", "torchgf_factored", "torchgf_diagonal", "torchgf_sparse", "nn_bilinear", "gemm",
           "torchgf_full_learn", "torchgf_sparse_learn", "dense_floor", "torchgf_full_kept_grad", "torchgf_full_in_place"}


@pytest.fixture(scope="module")
def gain_field_bench():
    if not SCRIPTS.is_dir():
        pytest.skip("scripts/ is not shipped with an installed wheel")
    with pytest.MonkeyPatch.context() as mp:
        mp.syspath_prepend(str(SCRIPTS))
        from benchmarks import gain_field

        mp.setattr(gain_field, "CASES", [(6, 4, 5), (6, 6, 3)])
        mp.setattr(gain_field, "BATCHES", [1, 4])
        mp.setattr(gain_field, "RANK", 2)
        yield gain_field


@pytest.fixture(scope="module")
def quick_records(gain_field_bench):
    """One quick run of the tiny cases, shared by the tests that read its records."""
    return gain_field_bench.run(quick=True)


def test_records_cover_every_case_batch_and_method(quick_records):
    records = quick_records
    keys = {(r["case"], r["batch"], r["method"]) for r in records}
    assert keys == {(c, b, m) for c in ("6x4->5", "6x6->3") for b in (1, 4) for m in METHODS}
    for r in records:
        for field in ("fwd_ms", "fwd_bwd_ms", "peak_mb", "weight_mb"):
            assert math.isfinite(r[field]) and r[field] >= 0, (r["method"], field, r[field])


def test_weight_sizes_are_those_of_the_modes(gain_field_bench, quick_records):
    records = {(r["case"], r["batch"], r["method"]): r for r in quick_records}
    mb = 4 / 2**20  # float32
    assert records[("6x4->5", 1, "torchgf_full")]["weight_mb"] == pytest.approx((5 * 6 * 4 + 5) * mb)
    assert records[("6x4->5", 1, "torchgf_factored")]["weight_mb"] == pytest.approx(((6 + 4 + 5) * 2 + 5) * mb)
    assert records[("6x4->5", 1, "gemm")]["weight_mb"] == pytest.approx((1 * 24 + 24 * 5) * mb)
    summary = gain_field_bench.summary(list(records.values()))
    assert "6x4->5 B=4:" in summary and "bilinear/full fwd+bwd" in summary


def test_bench_script_writes_the_records_atomically(gain_field_bench, tmp_path, monkeypatch, capsys):
    import bench

    out = tmp_path / "gf.json"
    assert bench.main(["gain_field", "--quick", "--json", str(out)]) == 0
    records = json.loads(out.read_text())
    assert {r["method"] for r in records} == METHODS
    assert all(r["allocator"] == "glibc default" for r in records)
    assert not list(tmp_path.glob("*.tmp*"))
    assert "records written to" in capsys.readouterr().out


# -- many agents: torchgf's place-cell stack beside RatInABox ------------------------------------------
@pytest.fixture
def place_cells_ratinabox(monkeypatch):
    if not SCRIPTS.is_dir():
        pytest.skip("scripts/ is not shipped with an installed wheel")
    pytest.importorskip("ratinabox")
    monkeypatch.syspath_prepend(str(SCRIPTS))
    from benchmarks import place_cells_ratinabox

    return place_cells_ratinabox


def test_ratinabox_computes_the_gaussian_place_cells_torchgf_does(place_cells_ratinabox):
    """What both sides compute per agent: RatInABox's PlaceCells rates at each agent's position
    equal torchgf's idiothetic_place_rate of that position (float64, the same centres and width)."""
    import numpy as np
    import torch

    from torchgf.functional import idiothetic_place_rate

    bench = place_cells_ratinabox
    sim = bench.RatInABoxAgents(50, 3)
    for _ in range(5):
        sim.step()
    for agent, cells in sim.pairs:
        position = torch.tensor(np.asarray(agent.pos, dtype=np.float64))[None]
        centres = torch.tensor(cells.place_cell_centres, dtype=torch.float64)
        expected = idiothetic_place_rate(position, centres, bench.WIDTH_M)[0].numpy()
        assert np.allclose(cells.firingrate, expected, rtol=1e-10, atol=1e-12)


def test_place_cells_ratinabox_records_and_summary(place_cells_ratinabox, monkeypatch):
    bench = place_cells_ratinabox
    monkeypatch.setattr(bench, "SIZES", (30,))
    monkeypatch.setattr(bench, "AGENTS", (1, 3))
    records = bench.run(quick=True)
    assert {(r["side"], r["cells"], r["agents"]) for r in records} == {
        (side, 30, b) for side in ("torchgf", "torchgf-idiothetic", "ratinabox") for b in (1, 3)}
    for r in records:
        assert set(bench.columns) <= r.keys()
        assert r["agent_steps_per_s"] > 0 and math.isfinite(r["ms_per_step"]) and r["load_before"] >= 0
    text = bench.summary(records)
    rate = {(r["side"], r["agents"]): r["agent_steps_per_s"] for r in records}
    assert f"{rate[('torchgf', 3)] / rate[('ratinabox', 3)]:.1f}x (target >= 100x" in text


# -- where an experiment's time goes --------------------------------------------------------------------
@pytest.fixture
def experiments_bench(monkeypatch):
    if not SCRIPTS.is_dir():
        pytest.skip("scripts/ is not shipped with an installed wheel")
    monkeypatch.syspath_prepend(str(SCRIPTS))
    from benchmarks import experiments

    return experiments


def test_phase_seconds_pass_a_kernels_time_to_its_callers_phases(experiments_bench):
    """A hand-made profile: a torch kernel called from a learning rule (0.4 s) and from a read-out
    (0.2 s) counts to each; the render call to render; a module body to imports."""

    class Stats:
        learn = ("/x/torchgf/models/body.py", 10, "learn")
        decode = ("/x/torchgf/models/body.py", 20, "decode")
        kernel = ("~", 0, "<method 'sum' of 'torch._C.TensorBase' objects>")
        render = ("~", 0, "<built-in method pybullet.getCameraImage>")
        body = ("/x/torchgf/sim/world.py", 1, "<module>")
        stats = {learn: (1, 1, 0.1, 0.5, {}), decode: (1, 1, 0.05, 0.25, {}),
                 kernel: (2, 2, 0.6, 0.6, {learn: (1, 1, 0.4, 0.4), decode: (1, 1, 0.2, 0.2)}),
                 render: (3, 3, 0.9, 0.9, {learn: (3, 3, 0.9, 0.9)}), body: (1, 1, 0.3, 0.3, {})}

    seconds = experiments_bench.phase_seconds(Stats())
    assert seconds["learning"] == pytest.approx(0.5) and seconds["readout"] == pytest.approx(0.25)
    assert seconds["render"] == pytest.approx(0.9) and seconds["imports"] == pytest.approx(0.3)
    assert sum(seconds.values()) == pytest.approx(0.1 + 0.05 + 0.6 + 0.9 + 0.3)
    assert experiments_bench.phase_seconds(Stats(), experiments_bench._floor_phase)["render"] == pytest.approx(0.9)


def test_experiments_summary_names_the_floor_and_the_load(experiments_bench):
    record = {"experiment": "gating_light_dark", "config": "debug", "wall_s": 40.0, "profiled_s": 60.0, "frames": 1000,
              "render_ms": 3.0, "floor_s": 4.0, "wall_over_floor": 10.0,
              "shares": {p: 1 / len(experiments_bench.PHASES) for p in experiments_bench.PHASES},
              "load_before": 1.5, "load_after": 1.6}
    text = experiments_bench.summary([record])
    assert "40.0 s wall at load 1.5, 10.0x its sensor floor (4.0 s: 1000 frames at 3.00 ms" in text


def test_experiment_threads_summary_gives_each_count_against_one_thread(monkeypatch):
    if not SCRIPTS.is_dir():
        pytest.skip("scripts/ is not shipped with an installed wheel")
    monkeypatch.syspath_prepend(str(SCRIPTS))
    from benchmarks import experiment_threads

    records = [{"experiment": "exp1_body_schema", "n_events": 400, "threads": t, "round": r, "wall_s": w, "cpu_s": c,
                "load_before": load, "load_after": load}
               for t, r, w, c, load in [(1, 0, 10.0, 9.0, 2.0), (2, 0, 30.0, 20.0, 3.0), (2, 1, 20.0, 18.0, 2.5),
                                        (1, 1, 12.0, 10.0, 2.2)]]
    text = experiment_threads.summary(records)
    assert "load 2.0-3.0" in text
    assert "threads=1: median 11.0 s wall (1.00x threads=1), 9.5 s CPU" in text
    assert "threads=2: median 25.0 s wall (2.27x threads=1), 19.0 s CPU" in text


def test_body_schema_batch_records_the_learners_weights_and_a_fixed_share(monkeypatch):
    """One batch of Exp. 1's own stream: each learner's weights are its GainField's (100 motor
    units x taxels x pixels, float32: counted here from the sizes, not the tensors), at both
    images, and the fixed share is the tiny image's step over the default one's."""
    if not SCRIPTS.is_dir():
        pytest.skip("scripts/ is not shipped with an installed wheel")
    monkeypatch.syspath_prepend(str(SCRIPTS))
    from benchmarks import body_schema_batch

    monkeypatch.setattr(body_schema_batch, "N_EVENTS", 64)  # --quick: 16 events, one batch
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(2)  # not the benchmark's one, so that a count it kept would show
    try:
        records = {(r["learner"], r["image"]): r for r in body_schema_batch.run(quick=True)}
        assert torch.get_num_threads() == 2  # the benchmark's one thread is given back
    finally:
        torch.set_num_threads(threads)
    assert set(records) == {(l, i) for l in ("gated", "ungated") for i in ("160x120", "8x1")}
    n_taxels = 96  # the default sleeve's 8 x 12
    for image, pixels in (("160x120", 160 * 120), ("8x1", 8)):
        assert records["gated", image]["weights_mb"] == pytest.approx(100 * n_taxels * pixels * 4 / 1e6)
        assert records["ungated", image]["weights_mb"] == pytest.approx(100 * 1 * pixels * 4 / 1e6)
    for learner in ("gated", "ungated"):
        full, tiny = records[learner, "160x120"], records[learner, "8x1"]
        assert full["batches"] == tiny["batches"] == 1
        assert full["fixed_share"] == pytest.approx(tiny["ms_per_batch"] / full["ms_per_batch"])
        assert tiny["fixed_share"] is None and math.isfinite(full["ms_per_batch"]) and full["ms_per_batch"] > 0
    assert "a seed batch could share" in body_schema_batch.summary(list(records.values()))
