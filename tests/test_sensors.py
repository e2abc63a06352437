"""The observer-based LQR on noisy, sampled, delayed measurements (issue 12, Must show 4), and
a study of it with a schedule through the batch engine (Must show 6)."""

from __future__ import annotations

from pathlib import Path

import drillstring as ds
import numpy as np
import pandas as pd
import pytest
from drillstring.formation import LogNormal, TruncatedNormal
from drillstring.study import Study, load_study, run_study

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "observer_sensors.toml"
NOISY = ("table_angle", "table_speed", "current", "top_torque")


def _noisy(scale: float, seed: int = 1) -> ds.Config:
    """examples/observer_sensors.toml with its noise standard deviations times ``scale``."""
    cfg = ds.load(EXAMPLE)
    return cfg.replace(
        {f"sensors.{s}_noise": scale * getattr(cfg.sensors, f"{s}_noise") for s in NOISY}
        | {"sensors.seed": seed}
    )


def _rms_estimate_error(res: ds.Result) -> float:
    return float(np.sqrt(np.mean((res["bit_speed_estimate"] - res["bit_speed"]) ** 2)))


def test_noise_degrades_the_estimate_and_the_loop_still_holds():
    runs = {scale: ds.simulate(_noisy(scale).replace({"run.dt": 0.01})) for scale in (0, 1, 5)}
    errors = {scale: _rms_estimate_error(r) for scale, r in runs.items()}
    assert errors[0] < errors[1] < errors[5], errors
    # Without noise the sampled observer's error is about the continuous observer's (the
    # transient after the bit is put on bottom dominates both).
    continuous = ds.simulate(ds.Config.paper("lqr_observer").replace({"run.dt": 0.01}))
    assert errors[0] == pytest.approx(_rms_estimate_error(continuous), rel=0.25)
    for scale, res in runs.items():
        assert res.failure is None, scale
        assert not res.verdicts["stick_slip"] and res.verdicts["n_lift_offs"] == 0, scale
    # The law saw the noise: the applied voltage differs from the noise-free run's.
    assert not np.array_equal(runs[0]["v_c"], runs[1]["v_c"])


def test_the_same_seed_gives_the_same_run():
    a, b = ds.simulate(_noisy(5, seed=11)), ds.simulate(_noisy(5, seed=11))
    c = ds.simulate(_noisy(5, seed=12))
    for name in ("bit_speed", "v_c", "bit_speed_estimate"):
        np.testing.assert_array_equal(a[name], b[name])
    assert not np.array_equal(a["v_c"], c["v_c"])


def test_what_the_sampled_law_sees_is_noisy_delayed_and_held():
    cfg = ds.Config.paper("pi").replace(
        {
            "controller.period": 0.01,
            "sensors.table_speed_noise": 0.05,
            "sensors.wob_delay": 0.03,
            "sensors.seed": 3,
            "run.t_end": 2.0,
        }
    )
    sim = ds.Simulator(cfg, recording="summary")
    wob, noise = [], []
    for k in range(1, 101):
        sim.advance_to(0.01 * k)
        seen, now = sim.sensed(), sim.measurement()
        noise.append(seen.table_speed - now.table_speed)
        wob.append((seen.wob, now.wob))
    assert 0.03 < np.std(noise) < 0.07
    # The WOB seen at sample k is the exact WOB of sample k - 3.
    np.testing.assert_allclose([w for w, _ in wob[3:]], [w for _, w in wob[:-3]], rtol=1e-12)


@pytest.mark.parametrize("t_end", [10.0])
def test_a_1000_case_observer_study_with_a_schedule_is_thread_independent(tmp_path, t_end):
    base = ds.load(EXAMPLE).replace(
        {
            "run.t_end": t_end,
            "run.dt": 0.01,
            "setpoint.omega_d": [[0.0, 6.0], [5.0, 11.6]],
        }
    )
    study = Study(
        base=base,
        n_cases=1000,
        seed=2026,
        chunk_size=250,
        distributions={
            "k_c": LogNormal(median=2.5e7, sigma=0.5),
            "mu": TruncatedNormal(mean=0.3, std=0.06, low=0.15, high=0.45),
        },
    )
    run_study(study, tmp_path / "t1", threads=1, progress=False)
    run_study(study, tmp_path / "t2", threads=2, progress=False)
    one, two = load_study(tmp_path / "t1"), load_study(tmp_path / "t2")
    pd.testing.assert_frame_equal(one, two, check_exact=True)
    assert len(one) == 1000 and one["ok"].all()
    # The cases ran the sampled observer on the schedule: a row is the single run of its inputs.
    row = one.iloc[17]
    single = ds.simulate(
        base.replace(
            {"k_c": row["params.k_c"], "mu": row["params.mu"],
             "sensors.seed": int(row["sensors.seed"])}
        )
    )  # fmt: skip
    # Equal up to round-off: the study designs the observer gain once for its base, the single
    # run for its own configuration (the same gain to the last few bits).
    for name in ("mean_bit_speed_last_half", "stick_fraction", "rms_top_torque"):
        assert row[name] == pytest.approx(single.summary[name], rel=1e-9, abs=1e-12), name
    assert row["n_lift_offs"] == single.summary["n_lift_offs"]


def test_study_cases_draw_their_own_sensor_noise(tmp_path):
    base = ds.load(EXAMPLE).replace({"run.t_end": 2.0, "run.dt": 0.01})
    mu = TruncatedNormal(mean=0.3, std=0.06, low=0.15, high=0.45)
    study = Study(base=base, n_cases=6, seed=5, chunk_size=3, distributions={"mu": mu})
    seeds = study.inputs(range(6))["sensors.seed"]
    assert len(set(seeds)) == 6 and all(0 <= s < 2**32 and s == int(s) for s in seeds)
    np.testing.assert_array_equal(study.inputs(range(3, 6))["sensors.seed"], seeds[3:])
    run_study(study, tmp_path / "s", progress=False)
    df = load_study(tmp_path / "s")
    np.testing.assert_array_equal(df["sensors.seed"], seeds)
    row = df.iloc[4]
    single = ds.simulate(
        base.replace({"mu": row["params.mu"], "sensors.seed": int(row["sensors.seed"])})
    )
    assert row["rms_top_torque"] == pytest.approx(single.summary["rms_top_torque"], rel=1e-9)
    # Ideal sensors draw nothing.
    ideal = Study(base=ds.Config.paper("lqr"), n_cases=2, seed=5)
    assert "sensors.seed" not in ideal.inputs(range(2))


def _noisy_pi(t_end: float = 2.0) -> ds.Config:
    return ds.Config.paper("pi").replace(
        {"controller.period": 0.01, "sensors.table_speed_noise": 0.05,
         "sensors.table_speed_delay": 0.02, "sensors.seed": 9, "run.t_end": t_end}
    )  # fmt: skip


def test_a_controller_run_in_pieces_is_one_long_run():
    """Calling run again with the controller in the loop goes on as one run (no second call at
    the joint); another controller taking over at a sample instant sees the same sensor
    streams (noise and delay go on, they do not restart from the seed)."""
    cfg = _noisy_pi()
    calls: list[float] = []

    def law(m: ds.Measurement) -> float:
        calls.append(m.t)
        return 501.12 - 50.0 * (m.table_speed - m.omega_d)

    whole = ds.Simulator(cfg)
    whole.run(law, period=0.01)
    n_whole, calls[:] = len(calls), []
    pieces = ds.Simulator(cfg)
    pieces.run(law, period=0.01, until=0.5)
    pieces.run(law, period=0.01, until=1.25)
    pieces.run(law, period=0.01)
    assert len(calls) == n_whole == 201
    a, b = whole.finish(), pieces.finish()
    np.testing.assert_array_equal(a["v_c"], b["v_c"])
    # Another controller object with the same law takes over at t = 0.5 s.
    handover = ds.Simulator(cfg)
    handover.run(law, period=0.01, until=0.5)
    handover.run(lambda m: law(m), period=0.01)
    np.testing.assert_array_equal(a["v_c"], handover.finish()["v_c"])
