"""The fast per-case streams (drillstring.streams.case_draws) are numpy's streams: the same
PCG64 state as ``PCG64(SeedSequence(seed, spawn_key=(case, tag)))`` and the same draws, for
one-word and multi-word seeds and case indices."""

from __future__ import annotations

import numpy as np
import pytest
from drillstring.formation import RandomLayers, TruncatedNormal
from drillstring.streams import case_draws, case_rng, stream_tag

SEEDS = [0, 1, 2026, 2**32 - 1, 2**32, 2**64 + 5, 2**127 + 3, 2**200 + 11]
CASES = [0, 1, 7, 499, 2**31, 2**32 - 1, 2**32, 2**40 + 3, 2**62]
NAMES = ["params.k_c", "formation.thickness", "", "x"]


@pytest.mark.parametrize("seed", SEEDS)
def test_states_equal_numpys_seeding(seed):
    for name in NAMES:
        got = case_draws(seed, CASES, name, lambda rng: rng.bit_generator.state["state"])
        for case, state in zip(CASES, got, strict=True):
            ss = np.random.SeedSequence(seed, spawn_key=(case, stream_tag(name)))
            assert state == np.random.PCG64(ss).state["state"], (seed, case, name)


def test_draws_equal_case_rng_draws():
    def draw(rng):
        z, u = rng.standard_normal(), rng.random()
        return (z, u, rng.integers(0, 1 << 40), rng.standard_normal(3))

    cases = np.arange(300)
    got = case_draws(12345, cases, "params.mu", draw)
    for case, values in zip(cases, got, strict=True):
        want = draw(case_rng(12345, int(case), "params.mu"))
        assert values[:3] == want[:3]
        np.testing.assert_array_equal(values[3], want[3])


def test_a_case_does_not_depend_on_the_others():
    alone = case_draws(9, [41], "k", lambda rng: rng.random())
    among = case_draws(9, [3, 41, 2**33], "k", lambda rng: rng.random())
    assert alone[0] == among[1]
    assert among[0] != among[1]


def test_layers_for_many_cases_equal_one_case_at_a_time():
    layers = RandomLayers.from_dict(
        {
            "n_layers": 3,
            "thickness": {"kind": "lognormal", "median": 0.2, "sigma": 0.3},
            "properties": {"k_c": {"kind": "truncnormal", "mean": 2e7, "std": 5e6, "low": 1e7,
                                   "high": 4e7}},
        }
    )
    many = layers.draw_cases(5, range(20))
    for case in range(20):
        rng = case_rng(5, case, "formation.thickness")
        thickness = [layers.thickness.draw(rng) for _ in range(2)]
        np.testing.assert_array_equal(many["thickness"][case], [*thickness, np.inf])
        rng = case_rng(5, case, "formation.k_c")
        k_c = [layers.properties["k_c"].draw(rng) for _ in range(3)]
        np.testing.assert_array_equal(many["k_c"][case], k_c)


def test_truncated_normal_stays_in_its_bounds_with_cached_cdf():
    d = TruncatedNormal(mean=0.3, std=0.06, low=0.15, high=0.45)
    x = np.array(case_draws(1, range(2000), "mu", d.draw))
    assert x.min() >= 0.15 and x.max() <= 0.45
    assert abs(x.mean() - 0.3) < 0.005


def test_negative_case_is_rejected():
    with pytest.raises(ValueError, match="case indices must be >= 0"):
        case_draws(1, [3, -1], "k", lambda rng: rng.random())
