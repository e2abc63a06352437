"""The Gymnasium environment (issue 12, the ``gym`` extra): it passes Gymnasium's checker; a
random episode runs to truncation with finite rewards; the same seed and actions give the same
episode and another seed another formation, drawn as a study draws it; an integration failure
terminates the episode and is reported; bad arguments name themselves; the example of
docs/gym.md prints what the page shows; without gymnasium, ``import drillstring`` works and
``drillstring.gym`` names the extra."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import textwrap
import tomllib
import warnings
from pathlib import Path

import drillstring as ds
import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from drillstring import gym as dgym  # noqa: E402  (after the importorskip)
from drillstring.formation import distribution_from_dict  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
#: Gymnasium's advice for a Box action space that is not [-1, 1] or [0, 1]: the action is a
#: voltage in volts by design (gymnasium.wrappers.RescaleAction normalises it; docs/gym.md).
_VOLTS_ADVICE = "symmetric and normalized space"


def _episode(env, seed: int, actions_seed: int):
    """Runs one episode on a seeded action stream: observations, rewards, last info."""
    env.action_space.seed(actions_seed)
    obs, info = env.reset(seed=seed)
    observations, rewards = [obs], []
    while True:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            return np.array(observations), np.array(rewards), terminated, truncated, info


def test_check_env_passes_with_only_the_advice_about_volts():
    env = gymnasium.make(dgym.ENV_ID, t_end=0.5)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    messages = [str(w.message) for w in caught]
    assert all(_VOLTS_ADVICE in m for m in messages), messages
    assert isinstance(env.unwrapped, dgym.DrillstringEnv)
    assert env.unwrapped.t_end == 0.5


def test_a_random_episode_runs_to_truncation_with_finite_rewards():
    env = dgym.DrillstringEnv(t_end=1.0, period=0.01)
    observations, rewards, terminated, truncated, info = _episode(env, seed=5, actions_seed=5)
    assert truncated and not terminated
    assert len(rewards) == env.n_steps == 100
    assert info["t"] == 1.0
    assert np.isfinite(rewards).all() and (rewards <= 0.0).all()
    assert all(obs in env.observation_space for obs in observations)
    # Well inside the bounds: nothing was clipped (WOB is 0 while the bit is off bottom).
    inside = np.delete(np.arange(7), dgym.OBSERVATION_NAMES.index("wob"))
    assert (np.abs(observations[:, inside]) < 0.1 * dgym.OBSERVATION_HIGH[inside]).all()
    assert observations.dtype == np.float64 and observations.shape == (101, 7)
    assert info["summary"]["n_lift_offs"] >= 0
    assert math.fsum(info["reward_terms"].values()) == pytest.approx(rewards[-1], abs=1e-12)
    assert env.v_min <= info["voltage"] <= env.v_max
    with pytest.raises(RuntimeError, match="reset"):
        env.step(env.action_space.sample())


def test_the_same_seed_gives_the_same_episode_and_another_seed_another_formation():
    env = dgym.DrillstringEnv(t_end=1.0)
    obs_1, rew_1, *_ = _episode(env, seed=11, actions_seed=3)
    first = env.reset(seed=11)[1]["formation"]
    obs_2, rew_2, *_ = _episode(env, seed=11, actions_seed=3)
    np.testing.assert_array_equal(obs_1, obs_2)
    np.testing.assert_array_equal(rew_1, rew_2)
    # A fresh environment, too.
    obs_3, rew_3, *_ = _episode(dgym.DrillstringEnv(t_end=1.0), seed=11, actions_seed=3)
    np.testing.assert_array_equal(obs_1, obs_3)
    np.testing.assert_array_equal(rew_1, rew_3)
    other = env.reset(seed=12)[1]["formation"]
    assert set(first) == set(other) == set(dgym.DEFAULT_DISTRIBUTIONS)
    assert all(first[k] != other[k] for k in first)
    obs_4, *_ = _episode(env, seed=12, actions_seed=3)
    assert not np.array_equal(obs_1, obs_4)
    # Unseeded resets go on drawing new formations from the seeded generator.
    env.reset(seed=11)
    assert env.reset()[1]["formation"] != first


def test_the_formation_is_case_0_of_a_study_with_the_formation_seed():
    study = pytest.importorskip("drillstring.study")
    layers = {
        "n_layers": 3,
        "thickness": {"kind": "uniform", "low": 0.002, "high": 0.003},
        "properties": {"mu": {"kind": "uniform", "low": 0.2, "high": 0.4}},
    }
    distributions = {"k_c": {"kind": "lognormal", "median": 2.5e7, "sigma": 0.5}}
    env = dgym.DrillstringEnv(t_end=2.0, distributions=distributions, layers=layers)
    obs, info = env.reset(seed=3)
    spec = study.Study(
        base=env.base,
        n_cases=1,
        seed=info["formation_seed"],
        distributions=distributions,
        layers=study.random_layers(layers),
    )
    inputs = spec.inputs([0])
    formation = info["formation"]
    assert formation["params.k_c"] == inputs["params.k_c"][0]
    for name in ("thickness", "mu"):
        drawn = [inputs[f"formation.{name}.{j}"][0] for j in range(3)]
        assert formation[f"formation.{name}"] == drawn
    assert math.isinf(formation["formation.thickness"][-1])
    # The bit drills through both interfaces (about 4.4 mm/s) in 2 s.
    changes = 0
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(np.array([501.12]))
        changes += info["events"].get("layer_change", 0)
        done = terminated or truncated
    assert truncated and changes == 2


def test_the_default_distributions_are_those_of_the_formation_study_example():
    path = ROOT / "examples" / "study_formation.toml"
    if not path.exists():
        pytest.skip("examples/ not present")
    table = tomllib.loads(path.read_text())["distributions"]
    example = {f"params.{k}": distribution_from_dict(k, v) for k, v in table.items()}
    ours = {k: distribution_from_dict(k, v) for k, v in dgym.DEFAULT_DISTRIBUTIONS.items()}
    assert ours == example


def test_an_integration_failure_terminates_the_episode_and_is_reported():
    base = ds.Config.paper("open_loop").replace({"solver.max_steps": 50})
    env = dgym.DrillstringEnv(base, t_end=2.0, w_failure=100.0)
    env.reset(seed=0)
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(np.array([501.12]))
        done = terminated or truncated
    assert terminated and not truncated
    failure = info["failure"]
    assert failure["kind"] == "too_many_steps" and 0.0 < failure["t"] < 2.0
    assert "step budget" in failure["message"]
    assert info["t"] == failure["t"] and obs in env.observation_space
    assert info["reward_terms"]["failure"] == -100.0 and reward <= -100.0
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([501.12]))
    env.reset(seed=0)  # a new episode starts afresh


def test_actions_are_clipped_and_rescaling_to_unit_range_works():
    env = dgym.DrillstringEnv(t_end=0.1)
    env.reset(seed=0)
    assert env.step(np.array([5000.0]))[4]["voltage"] == 1000.0
    assert env.step(-3.0)[4]["voltage"] == 0.0  # a scalar is one voltage too
    with pytest.raises(ValueError, match="not finite"):
        env.step(np.array([math.nan]))
    with pytest.raises(ValueError, match="one voltage"):
        env.step(np.array([1.0, 2.0]))
    wrapped = gymnasium.wrappers.RescaleAction(dgym.DrillstringEnv(t_end=0.1), -1.0, 1.0)
    wrapped.reset(seed=0)
    assert wrapped.step(np.array([0.0]))[4]["voltage"] == pytest.approx(500.0)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"period": -0.01}, ValueError, r"^period = -0\.01 must be > 0"),
        ({"period": 0.0}, ValueError, r"^period = 0\.0 must be > 0"),
        ({"period": math.nan}, ValueError, r"^period = nan must be finite"),
        ({"period": "0.01"}, TypeError, r"^period must be a number"),
        ({"period": 2.0, "t_end": 1.0}, ValueError, r"^period = 2\.0 s must be at most t_end"),
        ({"t_end": -1.0}, ValueError, r"^t_end = -1\.0 must be > 0"),
        ({"t_end": True}, TypeError, r"^t_end must be a number"),
        ({"v_min": 600.0, "v_max": 500.0}, ValueError, r"^v_max = 500\.0 V must be > v_min"),
        ({"v_max": math.inf}, ValueError, r"^v_max = inf must be finite"),
        ({"w_tracking": -1.0}, ValueError, r"^w_tracking = -1\.0 must be >= 0"),
        ({"w_stick": math.inf}, ValueError, r"^w_stick = inf must be finite"),
        ({"w_bounce": -2}, ValueError, r"^w_bounce = -2\.0 must be >= 0"),
        ({"w_impact": -1.0}, ValueError, r"^w_impact = "),
        ({"w_failure": -1.0}, ValueError, r"^w_failure = "),
        ({"stick_speed": 0.0}, ValueError, r"^stick_speed = 0\.0 must be > 0"),
        ({"base": {"params.f_0": 1e5}}, TypeError, r"^base must be a drillstring\.Config"),
        ({"distributions": [1, 2]}, TypeError, r"^distributions must be a mapping"),
        ({"distributions": {"k_x": {"kind": "normal"}}}, ValueError, r"^distributions\.k_x:"),
        ({"distributions": {"run.t_end": {"kind": "normal"}}}, ValueError, "set by the env"),
        (
            {"distributions": {"mu": {"kind": "uniform", "low": 1.0, "high": 0.5}}},
            ValueError,
            r"^distributions\.params\.mu\.high",
        ),
        (
            {
                "layers": {
                    "thickness": {"kind": "uniform", "low": 0.01, "high": 0.02},
                    "properties": {"mu": {"kind": "uniform", "low": 0.2, "high": 0.4}},
                }
            },
            ValueError,
            r"params\.mu is varied both per layer and per episode",
        ),
        ({"layers": 3}, TypeError, r"^layers must be a RandomLayers"),
    ],
)
def test_bad_arguments_name_themselves(kwargs, error, match):
    with pytest.raises(error, match=match):
        dgym.DrillstringEnv(**kwargs)


def test_bad_reset_options_and_configurations():
    env = dgym.DrillstringEnv(t_end=0.1)
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"formation": {}})
    with pytest.raises(RuntimeError, match="reset"):
        dgym.DrillstringEnv(t_end=0.1).step(np.array([500.0]))
    # The agent is the controller, whatever the base's.
    assert dgym.DrillstringEnv(ds.Config.paper("lqr")).base.controller.kind == "open_loop"
    # A drawn value out of the configuration's range is the core's error, naming the key.
    wide = dgym.DrillstringEnv(t_end=0.1, distributions={"mu": {"kind": "normal", "std": 1e3}})
    with pytest.raises(ds.ConfigError, match=r"params\.mu"):
        for seed in range(20):
            wide.reset(seed=seed)


def _doc_example() -> tuple[str, str]:
    """The example of docs/gym.md and the output block that follows it."""
    text = (ROOT / "docs" / "gym.md").read_text()
    found = re.search(r"```python\n(.*?)```\s*\nprints\s*\n+```text\n(.*?)```", text, re.S)
    assert found, "docs/gym.md: no python example followed by its printed output"
    return found.group(1), found.group(2)


def test_the_docs_example_prints_what_the_page_shows():
    code, shown = _doc_example()
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=False, cwd=ROOT
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout == shown, f"docs/gym.md is stale; it now prints:\n{out.stdout}"


def test_drillstring_imports_without_gymnasium_and_the_env_names_the_extra():
    code = """\
    import sys
    sys.modules["gymnasium"] = None  # `import gymnasium` raises ImportError
    import drillstring as ds
    ds.simulate(ds.Config.paper().replace({"run.t_end": 0.1}))
    try:
        import drillstring.gym
    except ImportError as exc:
        print(exc)
    """
    out = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, check=False
    )
    assert out.returncode == 0, out.stderr
    assert "drillstring.gym needs gymnasium" in out.stdout
    assert "pip install 'drillstring[gym]'" in out.stdout


def test_a_speed_command_env_passes_the_checker_and_its_controller_tracks_it():
    env = gymnasium.make(dgym.ENV_ID, action="speed", t_end=20.0, distributions={}).unwrapped
    assert env.base.controller.kind == "lqr"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    messages = [str(w.message) for w in caught]
    assert all(_VOLTS_ADVICE in m for m in messages), messages
    means = {}
    for command in (11.6, 14.0):
        obs, _ = env.reset(seed=1)
        speeds = []
        for _ in range(env.n_steps):
            obs, reward, terminated, truncated, info = env.step(np.array([command]))
            speeds.append(info["measurement"]["bit_speed"])
            assert obs[6] == command and info["speed"] == command  # omega_d is the command
        assert truncated and not terminated and info["summary"]["stick_fraction"] == 0.0
        means[command] = np.mean(speeds[-300:])
        # The tracking term measures the base's setpoint (11.6 rad/s), not the command.
        assert info["reward_terms"]["tracking"] == pytest.approx(
            -env.w_tracking * abs(speeds[-1] - 11.6) * env.period, rel=1e-9
        )
    # The base's LQR follows the command (20 s: still settling, within 10 %).
    assert means[14.0] - means[11.6] > 2.0
    assert abs(means[14.0] / 14.0 - 1.0) < 0.1, means
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([14.0]))


def test_a_speed_command_needs_a_closed_loop_base_and_a_valid_range():
    with pytest.raises(ValueError, match="open_loop"):
        dgym.DrillstringEnv(ds.Config.paper("open_loop"), action="speed")
    with pytest.raises(ValueError, match="action"):
        dgym.DrillstringEnv(action="torque")
    with pytest.raises(ValueError, match="omega_max"):
        dgym.DrillstringEnv(action="speed", omega_min=5.0, omega_max=2.0)
    with pytest.raises(ValueError, match="omega_max"):
        dgym.DrillstringEnv(action="speed", omega_max=150.0)
    with pytest.raises(ValueError, match="controller.period"):
        dgym.DrillstringEnv(ds.Config.paper("lqr_observer"), action="speed")


def test_with_sensors_the_agent_observes_what_they_report():
    base = ds.Config.paper("open_loop").replace(
        {"controller.period": 0.01, "sensors.bit_speed_noise": 0.5, "sensors.wob_delay": 0.05,
         "sensors.seed": 4}
    )  # fmt: skip
    env = gymnasium.make(dgym.ENV_ID, base=base, t_end=2.0, distributions={}).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    assert all(_VOLTS_ADVICE in str(w.message) for w in caught)
    runs = []
    for _ in range(2):
        obs, info = env.reset(seed=3)
        noise, wob = [], []
        for _ in range(env.n_steps):
            obs, reward, terminated, truncated, info = env.step(np.array([501.12]))
            noise.append(obs[4] - info["measurement"]["bit_speed"])
            wob.append((obs[5], info["measurement"]["wob"]))
            assert info["sensed"]["bit_speed"] == obs[4]
        runs.append(np.array(noise))
    np.testing.assert_array_equal(runs[0], runs[1])  # the same seed, the same noise
    assert 0.4 < np.std(runs[0]) < 0.6
    # The WOB seen is the exact WOB of five samples before (the 50 ms telemetry delay).
    seen, exact = np.array(wob).T
    np.testing.assert_allclose(seen[5:], exact[:-5], rtol=1e-12)
    with pytest.raises(ValueError, match="whole multiple"):
        dgym.DrillstringEnv(base, period=0.015)


# --- issue 21: an action is a real number, a period is bounded below ---------------------------


@pytest.mark.parametrize(
    "action",
    ["500", b"500", 1 + 1j, np.array([500.0 + 0j]), np.ma.masked_array([500.0], mask=[True]),
     np.ma.masked_array([500.0], mask=[False]), np.array([True]), np.array(["500"]),
     np.array([500.0], dtype=object)],  # fmt: skip
    ids=["str", "bytes", "complex", "complex-array", "masked", "masked-unmasked", "bool",
         "str-array", "object-array"],  # fmt: skip
)
def test_an_action_that_is_not_a_real_number_is_a_type_error(action):
    env = dgym.DrillstringEnv(t_end=0.1, distributions={})
    env.reset(seed=0)
    with pytest.raises(TypeError, match=r"^action must be one real number \(V_c, V\)"):
        env.step(action)  # main: "500" -> 500 V, 1+1j -> 1 V, a masked value -> its data
    obs, *_ = env.step(np.float32(500.0))  # the episode goes on: nothing was applied
    assert np.all(np.isfinite(obs))


@pytest.mark.parametrize("period", [1e-300, 5e-324, 9.9e-7])
def test_a_period_below_a_microsecond_is_refused(period):
    with pytest.raises(ValueError, match=r"^period = .* s is out of range: allowed 1e-06 s"):
        dgym.DrillstringEnv(period=period)  # main: accepted (10 s / 1e-300 s steps)
    assert dgym.DrillstringEnv(period=dgym.MIN_PERIOD, t_end=1e-5).n_steps == 10


def test_the_agent_of_a_sampled_closed_loop_base_keeps_its_period_and_sensors():
    base = ds.Config.paper("lqr").replace(
        {"controller.period": 0.01, "sensors.table_speed_noise": 0.05, "sensors.seed": 1}
    )
    env = dgym.DrillstringEnv(base, t_end=0.1, distributions={})  # main: a ConfigError
    assert env.base.controller.kind == "open_loop" and env.sample_period == 0.01
    assert env.base.sensors == base.sensors
    ideal = dgym.DrillstringEnv(base.replace({"sensors.table_speed_noise": 0.0}), t_end=0.1)
    assert ideal.sample_period == 0.01  # main: 0, the agent saw exact measurements
