"""Optional dependencies, grouped into the package's extras (``pip install 'drillstring[plot]'``).

The core install (numpy, scipy, tomli-w) runs :func:`drillstring.simulate` and designs
controllers; tables, Parquet and studies need the ``study`` extra (pandas, pyarrow), figures
the ``plot`` extra (matplotlib), distributed studies the ``dask`` extra.
"""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["EXTRAS", "missing_extra", "require"]

#: Extra -> the importable modules it provides.
EXTRAS = {
    "plot": ("matplotlib",),
    "study": ("pandas", "pyarrow"),
    "dask": ("dask", "distributed"),
}


def missing_extra(exc: ImportError, extra: str, what: str) -> ImportError:
    """The error to raise when importing for ``what`` failed with ``exc``: names the missing
    module and the extra that installs it."""
    top = (exc.name or "a dependency").partition(".")[0]
    return ImportError(
        f"{what} needs {top}, which is not installed: pip install 'drillstring[{extra}]'"
        " (or 'drillstring[all]')",
        name=top,
    )


def require(module: str, extra: str, what: str) -> ModuleType:
    """Imports ``module`` (e.g. ``"pandas"``), or raises :func:`missing_extra`'s error."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise missing_extra(exc, extra, what) from exc
