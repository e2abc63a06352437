"""Optional dependencies, grouped into the package's extras (``pip install 'drillstring[plot]'``).

The core install (numpy, scipy, tomli-w) runs :func:`drillstring.simulate` and designs
controllers; tables, Parquet and studies need the ``study`` extra (pandas, pyarrow), figures
the ``plot`` extra (matplotlib), distributed studies the ``dask`` extra.
"""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["EXTRAS", "require"]

#: Extra -> the importable modules it provides.
EXTRAS = {
    "plot": ("matplotlib",),
    "study": ("pandas", "pyarrow"),
    "dask": ("dask", "distributed"),
}


def require(module: str, extra: str, what: str) -> ModuleType:
    """Imports ``module`` (e.g. ``"pandas"``), or raises an :class:`ImportError` saying that
    ``what`` needs it and which extra installs it."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        top = module.partition(".")[0]
        raise ImportError(
            f"{what} needs {top}, which is not installed: pip install 'drillstring[{extra}]'"
            " (or 'drillstring[all]')",
            name=top,
        ) from exc
