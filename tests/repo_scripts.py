"""The repository's scripts and benchmarks as modules, for the tests that check the docs quote
their output (``benches/`` and ``scripts/`` are not packages)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parent.parent


def load_script(relpath: str) -> ModuleType:
    """``ROOT / relpath`` imported under its stem (registered in ``sys.modules``: dataclasses
    look their module up there)."""
    path = ROOT / relpath
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[path.stem] = module
    spec.loader.exec_module(module)
    return module
