"""torchgf.envs: the two worlds behind the Gymnasium API.

References: Gymnasium's own checker (check_env, with no warning), a second environment run with
the same seed and actions (bit for bit), a single environment against the vector environments'
sub-environments, the world's own geometry (``distance_to_skin``) against the info's PyBullet gap,
the skin sensor against the ground-truth touch.
"""

from __future__ import annotations

import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import torchgf.envs  # noqa: E402  (registers the ids)
from gymnasium.utils.env_checker import check_env  # noqa: E402
from torchgf.envs import JacoSkinEnv, KheperaArenaEnv  # noqa: E402

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"
IDS = ["torchgf/JacoSkin-v0", "torchgf/KheperaArena-v0"]


def client_id(env) -> int:
    """The PyBullet physics-client id of an environment's world."""
    client = env.unwrapped.world.client
    return client if isinstance(client, int) else client._client  # pybullet_utils.BulletClient


def trajectory(env, seed: int, actions) -> list:
    """``[(observation, info) at reset, (observation, reward, terminated, info) per step]``."""
    out = [env.reset(seed=seed)]
    for action in actions:
        observation, reward, terminated, truncated, info = env.step(action)
        out.append((observation, reward, terminated, info))
    return out


def assert_same(a, b) -> None:
    """Bit-for-bit equality of nested observations/infos (dicts, tuples, arrays, numbers)."""
    assert type(a) is type(b)
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            assert_same(a[k], b[k])
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            assert_same(x, y)
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape
        assert np.array_equal(a, b)
    else:
        assert a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))


# -- packaging ------------------------------------------------------------------------------------
def test_gymnasium_is_imported_only_by_torchgf_envs_and_its_absence_names_the_extra():
    """One fresh interpreter (imports are slow on these machines): ``import torchgf`` leaves
    gymnasium out; with gymnasium missing, ``import torchgf.envs`` says how to install it."""
    code = (
        "import sys\n"
        "import torchgf\n"
        "print('gymnasium' in sys.modules)\n"
        "sys.modules['gymnasium'] = None  # as if it were not installed\n"
        "try:\n"
        "    import torchgf.envs\n"
        "except ImportError as e:\n"
        "    print(e)\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    imported, message = result.stdout.strip().split("\n", 1)
    assert imported == "False"
    assert 'pip install "torchgf[envs]"' in message


def test_ids_are_registered():
    for env_id in IDS:
        assert env_id in gymnasium.registry
        assert gymnasium.registry[env_id].max_episode_steps is not None


# -- Gymnasium's checker --------------------------------------------------------------------------
def test_the_warning_capture_sees_gymnasium_warnings():
    """The capture of the next test does catch what check_env's logger emits (an infinite Box)."""
    from gymnasium.utils.env_checker import check_space_limit

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_space_limit(gymnasium.spaces.Box(-np.inf, np.inf, (2,)), "observation")
    assert any("infinity" in str(w.message) for w in caught)


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_passes_without_warnings(env_id):
    env = gymnasium.make(env_id)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env.unwrapped)
    finally:
        env.close()
    assert [str(w.message) for w in caught] == []


# -- seeding ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("env_id", IDS)
def test_the_same_seed_gives_the_same_trajectory_bit_for_bit(env_id):
    first, second = gymnasium.make(env_id), gymnasium.make(env_id)
    try:
        first.action_space.seed(3)
        actions = [first.action_space.sample() for _ in range(6)]
        a = trajectory(first, 11, actions)
        second.reset(seed=99)  # a different history before the seeded reset changes nothing
        second.step(actions[0])
        b = trajectory(second, 11, actions)
        assert_same(a, b)
        c = trajectory(second, 12, actions)  # and another seed does change the episode
        assert not np.array_equal(a[0][0]["camera"], c[0][0]["camera"])
    finally:
        first.close()
        second.close()


def test_a_seed_fixes_the_world_noise():
    """With sensor noise on, the seed (through the rebuilt world) fixes the noise too."""
    kwargs = {"world_kwargs": {"skin_noise_std": 0.05, "joint_noise_deg": 0.5}, "reward": None}
    first, second = JacoSkinEnv(**kwargs), JacoSkinEnv(**kwargs)
    try:
        actions = [np.array([0.5], np.float32)] * 4
        a, b = trajectory(first, 5, actions), trajectory(second, 5, actions)
        assert_same(a, b)
        assert a[-1][0]["skin"].std() > 0  # the noise is there
        c = trajectory(second, 6, actions)
        assert not np.array_equal(a[-1][0]["joint_angles"], c[-1][0]["joint_angles"])
    finally:
        first.close()
        second.close()


# -- actions ------------------------------------------------------------------------------------------
BAD_ACTIONS = [
    (np.zeros(3, np.float32), ValueError, "shape"),
    (np.zeros((1, 2), np.float32), ValueError, "shape"),
    ("left", TypeError, "action"),
    (None, TypeError, "real numbers"),
    (np.array([0.5 + 0.5j, 0.0]), TypeError, "complex"),  # the imaginary part is not dropped
    ([0.5j, 0.0], TypeError, "complex"),
    (np.array(["0.5", "0.1"]), TypeError, "real numbers"),  # numbers as text are not numbers
    (np.array([True, False]), TypeError, "bool"),
    ([[0.1], [0.2, 0.3]], TypeError, "real numbers"),
]


@pytest.fixture(scope="module")
def arena():
    env = gymnasium.make("torchgf/KheperaArena-v0")
    env.reset(seed=0)
    yield env
    env.close()


@pytest.mark.parametrize("action, error, words", BAD_ACTIONS + [
    (np.array([0.1, np.nan], np.float32), ValueError, "finite"),
    (np.array([np.inf, 0.0]), ValueError, "finite"),
    (np.array([1.5, 0.0], np.float32), ValueError, "action space"),
    (np.array([0.0, -1.01]), ValueError, "action space"),
])
def test_bad_actions_are_refused_by_name(arena, action, error, words):
    with pytest.raises(error, match="action") as raised:
        arena.step(action)
    assert words in str(raised.value)


def test_the_bounds_of_the_action_space_are_accepted(arena):
    for action in ([-1.0, 1.0], [1.0, -1.0], np.array([1.0, 1.0], np.float32)):
        obs, reward, terminated, truncated, info = arena.step(action)
        assert arena.observation_space.contains(obs), f"action {action}: the observation left its space"


def test_jaco_bad_actions_are_refused():
    env = JacoSkinEnv(target_control=True)
    try:
        env.reset(seed=0)
        with pytest.raises(ValueError, match=r"shape \(4,\)"):
            env.step(np.zeros(1, np.float32))
        with pytest.raises(ValueError, match="finite"):
            env.step(np.array([0.0, 0.0, np.nan, 0.0]))
        with pytest.raises(ValueError, match="action space"):
            env.step(np.array([0.0, 0.0, 2.0, 0.0]))
    finally:
        env.close()


@pytest.mark.parametrize("kwargs, words", [
    ({"world_kwargs": {"seed": 1}}, "reset"),
    ({"dt": 0.0}, "dt"),
    ({"max_joint_speed_deg": math.nan}, "max_joint_speed_deg"),
    ({"reward": "reach"}, "reward"),
    ({"render_mode": "ansi"}, "render_mode"),
])
def test_jaco_bad_settings_are_refused(kwargs, words):
    with pytest.raises(ValueError, match=words):
        JacoSkinEnv(**kwargs)


@pytest.mark.parametrize("kwargs, words", [
    ({"world_kwargs": {"seed": 1}}, "reset"),
    ({"world_kwargs": {"render": False}}, "render"),
    ({"observation": "ir", "world_kwargs": {"render": True}}, "render"),
    ({"max_wheel_speed": -0.1}, "max_wheel_speed"),
    ({"max_wheel_speed": 2.0}, "max_wheel_speed"),
    ({"max_wheel_speed": math.inf}, "max_wheel_speed"),
    ({"render_size": 10**5}, "4096"),
    ({"render_size": 8}, "render_size"),
    ({"observation": "lidar"}, "observation"),
])
def test_arena_bad_settings_are_refused(kwargs, words):
    with pytest.raises(ValueError, match=words):
        KheperaArenaEnv(**kwargs)


@pytest.mark.parametrize("cls, kwargs, words", [
    (KheperaArenaEnv, {"render_size": 2.5}, "render_size must be an int"),
    (KheperaArenaEnv, {"render_size": 240.0}, "render_size must be an int"),
    (KheperaArenaEnv, {"render_size": "240"}, "render_size"),
    (KheperaArenaEnv, {"render_size": None}, "render_size"),
    (KheperaArenaEnv, {"render_size": True}, "render_size"),
    (KheperaArenaEnv, {"max_wheel_speed": 0.05 + 0j}, "max_wheel_speed"),
    (KheperaArenaEnv, {"max_wheel_speed": "0.05"}, "max_wheel_speed"),
    (KheperaArenaEnv, {"max_wheel_speed": None}, "max_wheel_speed"),
    (KheperaArenaEnv, {"observation": None}, "observation"),
    (KheperaArenaEnv, {"world_kwargs": "office"}, "world_kwargs"),
    (JacoSkinEnv, {"dt": "0.03"}, "dt"),
    (JacoSkinEnv, {"dt": None}, "dt"),
    (JacoSkinEnv, {"max_joint_speed_deg": 36 + 1j}, "max_joint_speed_deg"),
    (JacoSkinEnv, {"target_control": "yes"}, "target_control"),
    (JacoSkinEnv, {"world_kwargs": ["image_width"]}, "world_kwargs"),
])
def test_wrong_types_are_named_before_any_world_is_built(cls, kwargs, words):
    with pytest.raises(TypeError, match=words):
        cls(**kwargs)


@pytest.mark.parametrize("kwargs, words", [
    ({"dt": 1e6}, r"dt must be a finite number in \(0.0, 10.0\]"),
    ({"max_target_speed": 1e9}, "max_target_speed"),
])
def test_jaco_sizes_past_their_limit_are_refused(kwargs, words):
    with pytest.raises(ValueError, match=words):
        JacoSkinEnv(**kwargs)


@pytest.mark.parametrize("env_id", IDS + ["torchgf/KheperaArenaIR-v0"])
def test_a_closed_env_refuses_every_call_by_name(env_id):
    env = gymnasium.make(env_id).unwrapped
    env.reset(seed=0)
    action = env.action_space.sample()
    env.close()
    for call in (lambda: env.step(action), lambda: env.reset(seed=1), env.render):
        with pytest.raises(RuntimeError, match=r"after close\(\)"):
            call()
    env.close()  # closing twice stays fine


@pytest.mark.parametrize("cls", [JacoSkinEnv, KheperaArenaEnv])
def test_a_step_before_reset_is_refused_by_name(cls):
    env = cls()
    try:
        with pytest.raises(RuntimeError, match=r"step\(\) before reset\(\)"):
            env.step(env.action_space.sample())
        env.reset(seed=0)
        env.step(env.action_space.sample())
    finally:
        env.close()


def test_observations_stay_in_their_space_under_a_large_joint_noise():
    env = JacoSkinEnv(world_kwargs={"joint_noise_deg": 1e4}, reward=None)
    try:
        observations = [env.reset(seed=0)[0]] + [env.step(np.array([1.0], np.float32))[0] for _ in range(3)]
        assert any(np.abs(o["joint_angles"]).max() == np.float32(2 * math.pi) for o in observations)  # it saturated
        for observation in observations:
            assert env.observation_space.contains(observation)
    finally:
        env.close()


def test_unknown_reset_options_are_refused(arena):
    with pytest.raises(ValueError, match="unknown reset options"):
        arena.reset(options={"lights": False})


# -- the worlds behind the environments -----------------------------------------------------------
def test_world_settings_pass_through():
    jaco = JacoSkinEnv(world_kwargs={"image_width": 80, "image_height": 60, "taxel_rows": 4})
    arena = KheperaArenaEnv(world_kwargs={"image_width": 32, "image_height": 24})
    try:
        assert jaco.observation_space["camera"].shape == (60, 80, 3)
        assert jaco.observation_space["skin"].shape == (jaco.world.num_taxels,)
        assert jaco.reset(seed=0)[0]["camera"].shape == (60, 80, 3)
        assert arena.observation_space["camera"].shape == (24, 32)
        assert arena.reset(seed=0)[0]["camera"].shape == (24, 32)
    finally:
        jaco.close()
        arena.close()


def test_jaco_target_distance_is_the_worlds_distance_to_skin():
    """The info's gap (PyBullet's closest points) against the world's own sleeve geometry."""
    radius = 0.03  # m, set here: the world's default has changed before
    env = JacoSkinEnv(world_kwargs={"target_radius": radius})
    try:
        env.reset(seed=0)
        world = env.world
        for angle in (10.0, 55.0, 95.0):
            world.set_arm_angle(angle)
            positions, normals = world.arm.taxels(world.joint_positions[None])
            for taxel in (0, 5, 14):
                for offset in (-0.002, 0.0, 0.01, 0.05):
                    centre = positions[0, taxel] + (radius + offset) * normals[0, taxel]
                    world.place_target(centre)
                    reference = float(world.distance_to_skin(centre).distance) - radius
                    assert env.target_gap() == pytest.approx(reference, abs=5e-5)
    finally:
        env.close()


def test_jaco_touch_reward_ends_the_episode_where_the_skin_feels_it():
    env = JacoSkinEnv()
    try:
        for seed in (0, 1):
            observation, info = env.reset(seed=seed)
            assert not info["touching"] and observation["skin"].max() == 0.0
            terminated, steps, direction = False, 0, 1.0
            while not terminated and steps < 400:
                angle = info["arm_angle_deg"]
                if angle >= env.sweep_deg or angle <= 0.0:
                    direction = -1.0 if angle >= env.sweep_deg else 1.0
                observation, reward, terminated, _, info = env.step(np.array([direction], np.float32))
                steps += 1
                assert reward == (1.0 if terminated else 0.0)
            assert terminated and info["touching"] and info["target_distance"] <= env.world.skin.tolerance
            # the skin reading of this step (a new reading at 40 Hz every 1/30 s step) feels the touch
            assert info["new_skin"] and observation["skin"].max() > 0.05
    finally:
        env.close()


def test_jaco_without_reward_is_a_plain_simulator():
    env = JacoSkinEnv(reward=None)
    try:
        env.reset(seed=0, options={"arm_angle_deg": 10.0})
        for _ in range(3):
            _, reward, terminated, truncated, info = env.step(np.array([1.0], np.float32))
            assert reward == 0.0 and not terminated and not truncated
        # 3 steps of 1/30 s at 36 deg/s
        assert info["arm_angle_deg"] == pytest.approx(10.0 + 3 * 36.0 / 30.0)
    finally:
        env.close()


def test_jaco_target_control_moves_the_target():
    env = JacoSkinEnv(target_control=True, reward=None)
    try:
        _, info = env.reset(seed=0, options={"target_position": (0.1, 0.3, 0.4)})
        _, _, _, _, moved = env.step(np.array([0.0, 1.0, 0.0, -1.0], np.float32))
        step = 0.1 / 30.0  # max_target_speed * dt
        np.testing.assert_allclose(moved["target_position"] - info["target_position"], [step, 0.0, -step], atol=1e-12)
        with pytest.raises(ValueError, match="hidden"):
            env.reset(options={"target_position": "hidden"})
    finally:
        env.close()


def test_jaco_silhouettes_on_request():
    env = JacoSkinEnv(silhouettes=True, reward=None)
    try:
        observation, info = env.reset(seed=0)
        height, width = env.world.image_size
        for name in ("arm_silhouette", "skin_silhouette", "target_silhouette"):
            assert info[name].shape == (height, width) and info[name].dtype == bool
        assert info["skin_silhouette"].sum() > 0 and not (info["skin_silhouette"] & ~info["arm_silhouette"]).any()
        x, y = np.rint(info["target_pixel"]).astype(int)
        assert info["target_silhouette"][y, x]  # the target is seen where it projects
    finally:
        env.close()


def test_arena_reset_options_set_the_pose_and_the_light():
    env = KheperaArenaEnv()
    try:
        lit, lit_info = env.reset(seed=0, options={"pose": (0.1, -0.2, 4.0)})
        np.testing.assert_allclose(lit_info["pose"], [0.1, -0.2, 4.0 - 2 * math.pi], atol=1e-6)
        np.testing.assert_allclose(lit["odometry"], lit_info["pose"], atol=1e-6)
        assert lit_info["light_on"]
        dark, dark_info = env.reset(seed=0, options={"pose": (0.1, -0.2, 4.0), "light_on": False})
        assert not dark_info["light_on"]
        assert dark_info["brightness"] < 0.5 * lit_info["brightness"]
        assert dark["camera"].mean() < 0.5 * lit["camera"].mean()
        with pytest.raises(ValueError, match="light_on"):
            env.reset(options={"light_on": "dark"})
    finally:
        env.close()


def test_arena_odometry_is_the_dead_reckoning_and_the_reward_is_none(arena):
    observation, info = arena.reset(seed=2)
    np.testing.assert_allclose(observation["odometry"], info["pose"], atol=1e-6)
    for _ in range(5):
        observation, reward, terminated, truncated, info = arena.step(np.array([0.5, 0.5], np.float32))
        assert reward == 0.0 and not terminated
    # driving straight at 0.05 m/s for 5 x 0.2 s: the odometry counts about 5 cm (encoder pulses, slip)
    assert np.hypot(*(observation["odometry"][:2] - info["pose"][:2])) < 0.01
    assert observation in arena.observation_space


# -- rendering and closing -----------------------------------------------------------------------------
def test_rgb_array_rendering():
    jaco = gymnasium.make("torchgf/JacoSkin-v0", render_mode="rgb_array")
    arena = gymnasium.make("torchgf/KheperaArena-v0", render_mode="rgb_array", render_size=64)
    try:
        observation, _ = jaco.reset(seed=0)
        frame = jaco.render()
        assert frame.dtype == np.uint8 and np.array_equal(frame, observation["camera"])
        frame[:] = 0  # a copy: the next render is not affected
        assert jaco.render().any()
        arena.reset(seed=0)
        top = arena.render()
        assert top.shape == (64, 64, 3) and top.dtype == np.uint8 and top.std() > 0
    finally:
        jaco.close()
        arena.close()


@pytest.mark.parametrize("cls", [JacoSkinEnv, KheperaArenaEnv])
def test_human_mode_without_a_display_is_refused(cls, monkeypatch):
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match="needs a display"):
        cls(render_mode="human")
    env = cls()
    try:
        assert env.metadata["render_modes"] == ["rgb_array"]  # what works here
        assert "human" in cls.metadata["render_modes"]  # what gymnasium.make accepts
    finally:
        env.close()


def test_human_mode_needs_an_interactive_backend(monkeypatch):
    import matplotlib

    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setenv("DISPLAY", ":99")  # a display is named, but matplotlib draws off screen
    backend = matplotlib.get_backend()
    matplotlib.use("Agg")
    try:
        with pytest.raises(RuntimeError, match="interactive matplotlib backend"):
            KheperaArenaEnv(render_mode="human")
    finally:
        matplotlib.use(backend)


@pytest.mark.parametrize("env_id", IDS)
def test_close_releases_the_pybullet_client(env_id):
    import pybullet

    env = gymnasium.make(env_id)
    env.reset(seed=0)
    client = client_id(env)
    assert pybullet.getConnectionInfo(physicsClientId=client)["isConnected"] == 1
    env.close()
    assert pybullet.getConnectionInfo(physicsClientId=client)["isConnected"] == 0
    env.close()  # twice is fine


def test_a_seeded_reset_releases_the_previous_client():
    """A seeded reset closes the old world before it builds the new one: PyBullet hands the new
    world the id just freed (it gives the lowest free id), where a leak would take a new one."""
    import pybullet

    env = KheperaArenaEnv()
    try:
        env.reset(seed=0)
        first = client_id(env)
        for seed in (1, 2, 3):
            env.reset(seed=seed)
            assert client_id(env) == first
        assert pybullet.getConnectionInfo(physicsClientId=first + 1)["isConnected"] == 0
    finally:
        env.close()


# -- vector environments ----------------------------------------------------------------------------------
@pytest.mark.parametrize("mode", ["sync", "async"])
@pytest.mark.parametrize("env_id", IDS)
def test_vector_envs_step_like_single_envs(env_id, mode):
    """Each sub-environment (its own PyBullet client) runs the trajectory a single env runs."""
    kwargs = {"reward": None} if "Jaco" in env_id else {}
    seeds = [3, 4]
    vector = gymnasium.make_vec(env_id, len(seeds), vectorization_mode=mode, **kwargs)
    single = gymnasium.make(env_id, **kwargs)
    try:
        single.action_space.seed(0)
        actions = [np.stack([single.action_space.sample() for _ in seeds]) for _ in range(3)]
        batch = [vector.reset(seed=seeds)[0]] + [vector.step(a)[0] for a in actions]
        if mode == "sync":
            clients = {client_id(e) for e in vector.envs}
            assert len(clients) == len(seeds)
        for i, seed in enumerate(seeds):
            alone = [single.reset(seed=seed)[0]] + [single.step(a[i])[0] for a in actions]
            for step, observation in enumerate(alone):
                for key, value in observation.items():
                    assert np.array_equal(batch[step][key][i], value), (seed, step, key)
    finally:
        vector.close()
        single.close()


# -- the example and the benchmark -----------------------------------------------------------------
@pytest.fixture
def scripts_on_path(monkeypatch):
    if not SCRIPTS.is_dir():
        pytest.skip("scripts/ is not shipped with an installed wheel")
    monkeypatch.syspath_prepend(str(SCRIPTS))


def test_the_example_runs(scripts_on_path, capsys):
    import example_envs

    results = example_envs.main(["--steps", "4", "--seed", "1"])
    assert results["KheperaArena"]["steps"] == 4
    assert results["JacoSkin"]["touches"] >= 0
    out = capsys.readouterr().out
    assert "JacoSkin:" in out and "KheperaArena:" in out


def test_the_benchmark_records(scripts_on_path, monkeypatch):
    from benchmarks import envs as bench

    monkeypatch.setattr(bench, "ENVS", {"KheperaArena": bench.ENVS["KheperaArena"]})
    monkeypatch.setattr(bench, "NUM_ENVS", 2)
    monkeypatch.setattr(bench, "QUICK_STEPS", (3, 1))
    monkeypatch.setattr(bench, "IR_NUM_ENVS", 3)
    records = bench.run(quick=True)
    assert {(r["env"], r["case"], r["num_envs"]) for r in records} == {
        ("KheperaArena", "camera", 1), ("KheperaArena", "env", 1), ("KheperaArena", "sync", 2),
        ("KheperaArena", "async", 2), ("KheperaArenaIR", "env", 1), ("KheperaArenaIR", "sync", 3),
        ("KheperaArenaIR", "vector", 3)}
    for r in records:
        assert set(bench.columns) <= r.keys()
        assert r["env_steps_per_s"] > 0 and math.isfinite(r["ms_per_step"])
    text = bench.summary(records)
    cpu_ms = next(r["cpu_ms_per_step"] for r in records if r["case"] == "env" and r["env"] == "KheperaArena")
    assert f"KheperaArena, one environment: {cpu_ms:.2f} ms CPU per step = {1e3 / cpu_ms:.0f} steps/s on a free core" in text
    ir = {r["case"]: r for r in records if r["env"] == "KheperaArenaIR"}
    ratio = ir["sync"]["cpu_ms_per_step"] / ir["vector"]["cpu_ms_per_step"]
    assert f"= {ratio:.1f}x (target >= 5x" in text


# -- the arena without its camera, and its native vector environment ---------------------------------------
IR_ID = "torchgf/KheperaArenaIR-v0"


def test_the_ir_arena_passes_check_env_and_renders_no_frame():
    env = gymnasium.make(IR_ID)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env.unwrapped)
        assert [str(w.message) for w in caught] == []
        assert sorted(env.observation_space) == ["ir", "odometry"]
        assert env.unwrapped.world.render is False
        observation, info = env.reset(seed=0)
        assert env.observation_space.contains(observation) and info["brightness"] == 0.0
    finally:
        env.close()


def test_the_ir_observation_is_the_camera_observation_without_its_frame():
    """The camera has its own noise stream: leaving it out changes no IR reading, no odometry, no pose."""
    camera, ir = KheperaArenaEnv(), KheperaArenaEnv(observation="ir")
    try:
        camera.action_space.seed(5)
        actions = [camera.action_space.sample() for _ in range(40)]
        a, b = trajectory(camera, 7, actions), trajectory(ir, 7, actions)
        for x, y in zip(a, b):
            assert x[0].pop("camera").shape == (48, 64)
            x[-1].pop("brightness"), y[-1].pop("brightness")
            assert_same(x, y)
    finally:
        camera.close()
        ir.close()


def _run_vector(env, seeds, actions, options=None):
    out = [env.reset(seed=seeds, options=options)]
    out += [env.step(a) for a in actions]
    return out


@pytest.mark.parametrize("world_kwargs", [{}, {"light_switch_probability": 0.2, "ir_rays": 1, "scene": "textured"}])
def test_the_vector_env_robots_run_the_single_envs_episodes(world_kwargs):
    """The reference: Gymnasium's SyncVectorEnv of single environments (each its own PyBullet client,
    TimeLimit and next-step autoreset), with the same seeds and actions, bit for bit: observations,
    rewards, terminations, truncations and infos, across truncations and autoresets."""
    seeds = [0, 3, 11, 12, 40]
    steps = 25
    vector = gymnasium.make_vec(IR_ID, len(seeds), max_episode_steps=steps, world_kwargs=world_kwargs)
    sync = gymnasium.make_vec(IR_ID, len(seeds), vectorization_mode="sync", max_episode_steps=steps,
                              world_kwargs=world_kwargs)
    try:
        assert type(vector).__name__ == "KheperaArenaVectorEnv"
        assert vector.observation_space == sync.observation_space and vector.action_space == sync.action_space
        rng = np.random.default_rng(1)
        actions = [rng.uniform(-1, 1, (len(seeds), 2)).astype(np.float32) for _ in range(2 * steps + 10)]
        actions[5][:] = 1.0  # full speed ahead for a while: some robots reach a wall
        for a in actions[6:20]:
            a[:] = 1.0
        got, expected = _run_vector(vector, seeds, actions), _run_vector(sync, seeds, actions)
        assert_same(got, expected)
        collided = np.stack([g[-1]["collided"] for g in got[1:]])
        truncated = np.stack([g[3] for g in got[1:]])
        assert collided.any() and truncated.any()  # the test went through collisions and autoresets
        assert max(g[0]["ir"].max() for g in got[1:]) > 100  # and IR readings of walls
        # a second, unseeded reset continues each robot's streams as a single env does
        assert_same(_run_vector(vector, None, actions[:5]), _run_vector(sync, None, actions[:5]))
    finally:
        vector.close()
        sync.close()


def test_the_vector_env_reset_options_set_each_pose_and_the_light():
    vector = gymnasium.make_vec(IR_ID, 2)
    try:
        poses = np.array([[0.1, 0.2, 0.3], [-0.2, 0.1, -1.0]])
        _, info = vector.reset(seed=0, options={"pose": poses, "light_on": False})
        assert np.allclose(info["pose"], poses, atol=1e-7) and not info["light_on"].any()
        with pytest.raises(ValueError, match="inside a wall"):
            vector.reset(options={"pose": [[0.17, -0.12, 0.0], [0.0, 0.0, 0.0]]})
        with pytest.raises(ValueError, match="unknown reset options"):
            vector.reset(options={"lights": False})
    finally:
        vector.close()


def test_the_vector_env_refuses_bad_calls_by_name():
    from torchgf.envs import KheperaArenaVectorEnv

    for kwargs, error, words in [({"num_envs": 2.5}, TypeError, "num_envs"), ({"num_envs": "4"}, TypeError, "num_envs"),
                                 ({"num_envs": 0}, ValueError, "num_envs"), ({"num_envs": 10**6}, ValueError, "4096"),
                                 ({"num_envs": 2, "observation": "camera"}, ValueError, "'ir'"),
                                 ({"num_envs": 2, "max_episode_steps": 2.0}, TypeError, "max_episode_steps")]:
        with pytest.raises(error, match=words):
            KheperaArenaVectorEnv(**kwargs)
    vector = KheperaArenaVectorEnv(2)
    with pytest.raises(RuntimeError, match="before reset"):
        vector.step(np.zeros((2, 2), np.float32))
    vector.reset(seed=0)
    for action, error, words in [(np.zeros(2), ValueError, "shape"), (np.full((2, 2), 0.5j), TypeError, "complex"),
                                 (np.full((2, 2), 1.5), ValueError, "action space")]:
        with pytest.raises(error, match=words):
            vector.step(action)
    vector.close()
    with pytest.raises(RuntimeError, match=r"after close\(\)"):
        vector.step(np.zeros((2, 2), np.float32))
    with pytest.raises(RuntimeError, match=r"after close\(\)"):
        vector.reset(seed=0)
