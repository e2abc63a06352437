"""drillstring: coupled axial, lateral and torsional drillstring vibrations with active control.

A fast simulator of the lumped model of "Fully coupled vibrations of actively controlled
drillstrings" (bit bounce, stick–slip, collar/wall impacts, a DC rotary drive and LQR
control), integrated in Rust. SI units throughout.

>>> import drillstring as ds
>>> res = ds.simulate(ds.Config.paper("lqr"))        # doctest: +SKIP
>>> res.summary["n_lift_offs"], res["bit_speed"].max()  # doctest: +SKIP
"""

from importlib import import_module
from typing import TYPE_CHECKING, Any

from .config import Config, load, loads, preset
from .errors import ConfigError, ConfigTypeError, IntegrationError
from .params import Derived, Params

if TYPE_CHECKING:  # what a type checker sees; at run time they come from __getattr__ below
    from .result import Result
    from .simulation import derivative, derived, initial_state, simulate
    from .simulator import Measurement, Simulator

    __version__: str

__all__ = [
    "Config",
    "ConfigError",
    "ConfigTypeError",
    "Derived",
    "IntegrationError",
    "Measurement",
    "Params",
    "Result",
    "Simulator",
    "__version__",
    "derivative",
    "derived",
    "initial_state",
    "load",
    "loads",
    "preset",
    "simulate",
]

# Names served by the compiled core; imported on first use so that the pure-Python modules
# (configuration, LQR and observer design) work without the extension.
_LAZY = {
    "simulate": "simulation",
    "derived": "simulation",
    "derivative": "simulation",
    "initial_state": "simulation",
    "Result": "result",
    "Simulator": "simulator",
    "Measurement": "simulator",
}


def __getattr__(name: str) -> Any:
    if name == "__version__":
        return import_module("._drillcore", __name__).__version__
    if name in _LAZY:
        return getattr(import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'drillstring' has no attribute {name!r}")
