"""One stick-slip verdict: a run's verdicts, a comparison's table and a safe map's indicators
read a summary with the same rule and the core's threshold (they disagreed on a bit that turned
backwards between two samples without a sample in the stick band)."""

from __future__ import annotations

import numpy as np
import pandas as pd
from drillstring import _drillcore, result, safemap


def _summary(stick_fraction: float, min_bit_speed: float) -> dict[str, float]:
    return {
        "stick_fraction": stick_fraction,
        "min_bit_speed": min_bit_speed,
        "n_lift_offs": 0,
        "off_bottom_fraction": 0.0,
        "n_impacts": 0,
        "wall_contact_fraction": 0.0,
    }


def test_the_threshold_is_the_cores():
    assert result.STICK_SPEED == _drillcore.STICK_SPEED
    assert safemap.STICK_SPEED == _drillcore.STICK_SPEED


def test_a_run_a_map_and_a_comparison_read_stick_slip_alike():
    cases = [(0.0, 5.0), (0.0, -0.5), (0.01, 0.05), (0.0, 0.2), (0.0, np.nan)]
    rows = pd.DataFrame(
        {
            "stick_fraction": [c[0] for c in cases],
            "min_bit_speed": [c[1] for c in cases],
            "n_lift_offs": 0,
            "n_impacts": 0,
        }
    )
    mapped = safemap.indicators(rows)["stick_slip"].tolist()
    run = [result.verdicts(_summary(*c))["stick_slip"] for c in cases]
    assert run == mapped == [False, True, True, False, False]
