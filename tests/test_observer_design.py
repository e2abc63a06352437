"""The core's observer design (``RunConfig::observer``, exposed as
``_drillcore.observer_design``) against Python's independent scipy design
(``drillstring.observer.design_observer``): the same A, B, C, w exactly and the same Kalman
gain L to 1e-9 relative, continuous and for sample periods; and the run paths use the core's
gains bit for bit."""

from __future__ import annotations

import drillstring as ds
import numpy as np
import pytest
from drillstring import _drillcore
from drillstring.observer import design_observer, observer_drift

RTOL = 1e-9


def _config(period: float, **params: float) -> ds.Config:
    cfg = ds.Config.paper("lqr_observer")
    changes = {"controller.period": period, **{f"params.{k}": v for k, v in params.items()}}
    return cfg.replace(changes)


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


PARAMS = [{}, {"c_rt": 50.0, "omega_d": 8.0}, {"k_c": 1e8, "l_3": 3000.0}]


@pytest.mark.parametrize("period", [0.0, 0.001, 0.002, 0.01, 0.05])
@pytest.mark.parametrize("params", PARAMS)
def test_core_design_equals_scipy(period, params):
    cfg = _config(period, **params)
    core = _drillcore.observer_design(cfg.to_core_dict())
    a, b, c, gain = design_observer(cfg.params, period=period or None)
    np.testing.assert_array_equal(core["A"], a)
    np.testing.assert_array_equal(core["B"], b)
    np.testing.assert_array_equal(core["C"], c)
    np.testing.assert_allclose(core["w"], observer_drift(cfg.params), rtol=1e-15, atol=0)
    assert _relative(core["L"], gain) < RTOL
    # Column by column too: the gains of the four measurements differ by orders of magnitude.
    for j in range(4):
        assert _relative(core["L"][:, j], gain[:, j]) < RTOL, j
    assert ("period" in core) == (period > 0)
    if period > 0:
        assert core["period"] == period


def test_the_designs_are_stable_observers():
    cont = _drillcore.observer_design(_config(0.0).to_core_dict())
    assert np.linalg.eigvals(cont["A"] - cont["L"] @ cont["C"]).real.max() < 0
    import scipy.linalg

    for period in (0.002, 0.01):
        d = _drillcore.observer_design(_config(period).to_core_dict())
        phi = scipy.linalg.expm(d["A"] * period)
        assert np.abs(np.linalg.eigvals(phi - d["L"] @ d["C"])).max() < 1


def test_the_python_run_uses_the_core_gains_bit_for_bit():
    cfg = _config(0.01)
    arrays = cfg.observer_arrays()
    core = _drillcore.observer_design(cfg.to_core_dict())
    assert sorted(arrays) == sorted(core)
    for key, value in core.items():
        np.testing.assert_array_equal(arrays[key], value)


def test_other_kinds_have_no_observer():
    assert _drillcore.observer_design(ds.Config.paper("lqr").to_core_dict()) == {}
