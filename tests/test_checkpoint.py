"""Resume that checks what it resumes: a resumed run's metrics.json is byte-identical to an
uninterrupted run of the same config, and every other resume is refused in one line naming the cause."""

import shutil

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hypothesis import given, settings
from hypothesis import strategies as st

from torchgf.experiments import register_configs, run_experiment
from torchgf.experiments.checkpoint import Checkpoint
from torchgf.experiments.run_folder import RunRefused, identity_difference
from torchgf.resources import config_dir

BASE = ["experiment=frame_transform", "debug=frame_transform", "experiment.epochs=4", "threads=1", "seed=3"]
INTERRUPTED_AT = 2


def compose_cfg(overrides):
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=overrides)


class Interrupted(Exception):
    pass


@pytest.fixture(autouse=True)
def _restore_threads():
    threads = torch.get_num_threads()
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory):
    """A run folder of BASE interrupted (an exception) right after its checkpoint of epoch 2."""
    run_dir = tmp_path_factory.mktemp("interrupted") / "run"
    original = Checkpoint.maybe_save

    def save_then_stop(self, step, state):
        saved = original(self, step, state)
        if step == INTERRUPTED_AT:
            raise Interrupted
        return saved

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Checkpoint, "maybe_save", save_then_stop)
        threads = torch.get_num_threads()
        with pytest.raises(Interrupted):
            run_experiment(compose_cfg(BASE), run_dir)
        torch.set_num_threads(threads)
    assert not (run_dir / "metrics.json").exists()
    assert torch.load(run_dir / "checkpoint.pt", weights_only=True)["step"] == INTERRUPTED_AT
    return run_dir


def copy_of(run_dir, tmp_path):
    return shutil.copytree(run_dir, tmp_path / "run")


def test_resumed_metrics_are_byte_identical_to_an_uninterrupted_run(interrupted, tmp_path):
    resumed = copy_of(interrupted, tmp_path)
    run_experiment(compose_cfg(BASE + ["resume=true"]), resumed)
    run_experiment(compose_cfg(BASE), tmp_path / "straight")
    assert (resumed / "metrics.json").read_bytes() == (tmp_path / "straight" / "metrics.json").read_bytes()
    assert not (resumed / "checkpoint.pt").exists()


@pytest.mark.parametrize("override,named", [
    ("experiment.optimizer.lr=5.0", "experiment.optimizer.lr 2.0 -> 5.0"),
    ("seed=4", "seed 3 -> 4"),
    ("experiment.epochs=1", "experiment.epochs 4 -> 1"),
    ("experiment.layer.mode=diagonal", "experiment.layer.mode 'full' -> 'diagonal'"),
])
@pytest.mark.parametrize("record", ["run_info.json", "checkpoint"])
def test_resume_under_another_config_or_seed_is_refused_naming_the_keys(interrupted, tmp_path, override, named, record):
    run_dir = copy_of(interrupted, tmp_path)
    if record == "checkpoint":  # the checkpoint's own record refuses too, without the folder's
        (run_dir / "run_info.json").unlink()
    with pytest.raises(RunRefused, match="another") as info:
        run_experiment(compose_cfg(BASE + ["resume=true", override]), run_dir)
    assert named in str(info.value) and "\n" not in str(info.value)
    assert not (run_dir / "metrics.json").exists()


def _edit(run_dir, change):
    """Change the checkpoint and seal it again (a new content hash): what the checks after the
    artifact's own (kind, hash, finite values) see."""
    from torchgf.artifacts import ARTIFACT, save_artifact

    path = run_dir / "checkpoint.pt"
    state = torch.load(path, weights_only=True)
    header = state.pop(ARTIFACT)
    change(state)
    save_artifact(path, state, kind=header["kind"], key=header["key"])


def _other_model(state):
    from torchgf.nn import GainField

    state["model"] = GainField(15, 15, 29, mode="diagonal").state_dict()


@pytest.mark.parametrize("change,message", [
    (lambda s: s.update(step=10**6), "step 1000000 lies beyond the schedule of 4 steps"),
    (lambda s: s.update(step=0), "step must be an int >= 1, got 0"),
    (lambda s: s.pop("model"), "it lacks the entry 'model'"),
    (lambda s: s.update(losses=torch.zeros(2)), "entry 'losses' is a Tensor, expected list"),
    (_other_model, "entry 'model' does not fit this run's GainField"),
    (lambda s: s.update(generator=torch.zeros(3, dtype=torch.uint8)), "entry 'generator' does not fit"),
    (lambda s: s.update(torchgf_version="0.0.0"), "torchgf_version '0.0.0' -> "),
    (lambda s: [s.pop(k) for k in ("format", "identity", "torchgf_version", "total_steps")], "it lacks format, identity"),
])
def test_a_checkpoint_that_does_not_fit_is_refused_by_name(interrupted, tmp_path, change, message):
    run_dir = copy_of(interrupted, tmp_path)
    _edit(run_dir, change)
    with pytest.raises(RunRefused, match="cannot resume from") as info:
        run_experiment(compose_cfg(BASE + ["resume=true"]), run_dir)
    assert message in str(info.value) and "\n" not in str(info.value)


def _flip_exponent_byte(path):
    """Flip the high (sign and exponent) byte of the first float32 weight in the archive's data."""
    state = torch.load(path, weights_only=True)
    first = bytes(state["model"]["weight"].untyped_storage())[:64]  # the stored weights' first bytes
    data = bytearray(path.read_bytes())
    at = data.find(first)
    assert at > 0 and data.find(first, at + 1) < 0
    data[at + 3] ^= 0x40  # the exponent's top bit of the first weight: x -> about x * 2**128 or x / 2**128
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("damage", ["scaled", "nan_resealed", "exponent_byte"])
def test_a_damaged_or_non_finite_checkpoint_is_refused_in_one_line(interrupted, tmp_path, damage):
    """torch.load does not check the archive's CRC: the content hash in the header does."""
    from torchgf.artifacts import ARTIFACT, save_artifact

    run_dir = copy_of(interrupted, tmp_path)
    path = run_dir / "checkpoint.pt"
    if damage == "exponent_byte":
        _flip_exponent_byte(path)
        message = "does not match its SHA-256"
    else:
        state = torch.load(path, weights_only=True)
        if damage == "scaled":  # edited and saved with torch.save: the header's hash is stale
            state["model"]["weight"].mul_(1.5)
            torch.save(state, path)
            message = "does not match its SHA-256"
        else:  # sealed again with a NaN weight: the hash matches, the value is refused
            header = state.pop(ARTIFACT)
            state["model"]["weight"][(0,) * state["model"]["weight"].ndim] = float("nan")
            torch.save({**state, ARTIFACT: {**header, "sha256": __import__("torchgf.artifacts").artifacts.content_hash(state)}}, path)
            message = "model.weight (1 NaN, 0 inf"
    with pytest.raises(RunRefused, match="cannot resume from") as info:
        run_experiment(compose_cfg(BASE + ["resume=true"]), run_dir)
    assert message in str(info.value) and "\n" not in str(info.value)
    assert not (run_dir / "metrics.json").exists()


def test_a_finished_run_is_not_resumed_or_rerun(interrupted, tmp_path):
    run_dir = copy_of(interrupted, tmp_path)
    (run_dir / "metrics.json").write_text("{}\n")
    for extra in (["resume=true"], []):
        with pytest.raises(RunRefused, match="holds a finished run"):
            run_experiment(compose_cfg(BASE + extra), run_dir)
    assert (run_dir / "metrics.json").read_text() == "{}\n"


def test_an_interrupted_run_is_not_restarted_without_resume(interrupted, tmp_path):
    run_dir = copy_of(interrupted, tmp_path)
    before = (run_dir / "checkpoint.pt").read_bytes()
    with pytest.raises(RunRefused, match="pass resume=true to continue it"):
        run_experiment(compose_cfg(BASE), run_dir)
    assert (run_dir / "checkpoint.pt").read_bytes() == before


def test_an_experiment_without_checkpoints_refuses_resume(tmp_path):
    with pytest.raises(RunRefused, match="experiment gating_light_dark keeps no checkpoint, so it cannot resume"):
        run_experiment(compose_cfg(["experiment=gating_light_dark", "debug=gating_light_dark", "resume=true"]), tmp_path / "g")
    assert not (tmp_path / "g").exists()


_values = st.one_of(st.integers(), st.floats(allow_nan=False), st.text(max_size=5), st.booleans(), st.none(),
                    st.lists(st.integers(), max_size=3))
_keys = st.text(alphabet="ab._", min_size=1, max_size=6)  # dotted config keys


@settings(max_examples=60, deadline=None)
@given(saved=st.dictionaries(_keys, _values, max_size=8), changed=st.dictionaries(_keys, _values, max_size=4),
       dropped=st.sets(_keys, max_size=3))
def test_identity_difference_names_exactly_the_differing_keys(saved, changed, dropped):
    current = {k: v for k, v in {**saved, **changed}.items() if k not in dropped}
    named = {line.split(" ")[0] for line in identity_difference(saved, current)}
    expected = {k for k in set(saved) | set(current) if saved.get(k, dropped) != current.get(k, dropped)}
    assert named == expected


def test_checkpoint_round_trip_records_its_run(tmp_path):
    path = tmp_path / "c.pt"
    identity = {"experiment.lr": 2.0, "seed": 1}
    writer = Checkpoint(path, identity=identity)
    writer.load(total_steps=5)  # records the schedule; nothing to resume yet
    assert writer.maybe_save(3, {"x": torch.arange(3)})
    state = Checkpoint(path, resume=True, identity=identity).load(total_steps=5, entries={"x": torch.Tensor})
    assert state["step"] == 3 and state["total_steps"] == 5 and state["identity"] == identity
    torch.testing.assert_close(state["x"], torch.arange(3))
    with pytest.raises(RunRefused, match=r"seed 1 -> 2"):
        Checkpoint(path, resume=True, identity={**identity, "seed": 2}).load()
    with pytest.raises(ValueError, match="reserved keys"):
        writer.maybe_save(4, {"step": 1})
    with pytest.raises(ValueError, match="every must be an int >= 0"):
        Checkpoint(path, every=-1)
