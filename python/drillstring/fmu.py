"""The plant as an FMI 2.0 Co-Simulation FMU (docs/fmu.md): ``drillstring fmu CONFIG.toml
--out plant.fmu``.

The FMU is a zip of ``modelDescription.xml``, the shared library of the ``drillcore-fmu``
crate as ``binaries/linux64/drillcore_fmu.so`` and the configuration as
``resources/config.toml``. The library is built from a source checkout
(``scripts/build-fmu``, or ``cargo build --release -p drillcore-fmu``) and is not in the wheel;
``modelDescription.xml`` is written by that same library (``drillcore_fmu_model_description``),
from the core's schema, so the XML and the binary can never disagree.
"""

from __future__ import annotations

import ctypes
import os
import platform
import sys
import zipfile
from pathlib import Path
from typing import Any

from .config import Config
from .errors import ConfigError

__all__ = [
    "LIBRARY_ENV",
    "add_fmu_arguments",
    "build_fmu",
    "default_library",
    "fmu_main",
    "model_description",
]

#: Environment variable naming the built library (else ``target/release`` of the checkout).
LIBRARY_ENV = "DRILLSTRING_FMU_LIBRARY"
#: The FMI model identifier: the library's name inside the FMU.
MODEL_IDENTIFIER = "drillcore_fmu"
_BUILT_NAME = f"lib{MODEL_IDENTIFIER}.so"


def default_library() -> Path:
    """``$DRILLSTRING_FMU_LIBRARY``, else ``target/release/libdrillcore_fmu.so`` of the source
    checkout this package runs from (an editable install), else of the current directory."""
    env = os.environ.get(LIBRARY_ENV)
    if env:
        return Path(env)
    checkout = Path(__file__).resolve().parents[2]
    built = checkout / "target" / "release" / _BUILT_NAME
    if (checkout / "crates" / "drillcore-fmu").is_dir():
        return built
    return Path.cwd() / "target" / "release" / _BUILT_NAME


def _load(library: Path) -> ctypes.CDLL:
    if not library.is_file():
        raise ConfigError(
            f"the FMU library {library} does not exist: the FMU is built from a source checkout"
            " (scripts/build-fmu, or cargo build --release -p drillcore-fmu); pass its path"
            f" with --library or ${LIBRARY_ENV}"
        )
    try:
        return ctypes.CDLL(str(library))
    except OSError as exc:
        raise ConfigError(f"cannot load the FMU library {library}: {exc}") from exc


def model_description(config: Config, library: Path | None = None) -> str:
    """``modelDescription.xml`` of ``config``, written by the FMU library ``library``."""
    lib = _load(Path(library) if library is not None else default_library())
    fn = lib.drillcore_fmu_model_description
    fn.argtypes = [
        ctypes.c_char_p,
        ctypes.c_char_p,
        ctypes.c_size_t,
        ctypes.POINTER(ctypes.c_size_t),
    ]
    fn.restype = ctypes.c_int
    text = config.dumps().encode()
    length = ctypes.c_size_t(0)
    fn(text, None, 0, ctypes.byref(length))
    buf = ctypes.create_string_buffer(length.value + 1)
    code = fn(text, buf, len(buf), ctypes.byref(length))
    out = buf.value.decode()
    if code != 0:
        raise ConfigError(out)
    return out


def build_fmu(config: Config, out: str | Path, library: str | Path | None = None) -> Path:
    """Writes the FMU of ``config`` (its values are the parameters' start values) to ``out``
    and returns its path. Linux x86_64 only (``binaries/linux64``)."""
    if not (sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64")):
        raise ConfigError(
            f"drillstring fmu packages binaries/linux64 only; this is {sys.platform}"
            f" {platform.machine()}"
        )
    lib_path = Path(library) if library is not None else default_library()
    xml = model_description(config, lib_path)
    out = Path(out)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", xml)
        z.write(lib_path, f"binaries/linux64/{MODEL_IDENTIFIER}.so")
        z.writestr("resources/config.toml", config.dumps())
    return out


def add_fmu_arguments(parser: Any) -> None:
    """The arguments of ``drillstring fmu CONFIG --out plant.fmu`` (for :func:`fmu_main`)."""
    parser.add_argument("config", metavar="CONFIG", help="TOML file or preset")
    parser.add_argument("--out", metavar="PLANT.fmu", required=True, help="the FMU to write")
    parser.add_argument(
        "--library",
        metavar="PATH",
        help=f"the built {_BUILT_NAME} (default ${LIBRARY_ENV}, else target/release/ of the"
        " source checkout)",
    )


def fmu_main(args: Any) -> int:
    """``drillstring fmu CONFIG --out plant.fmu``: package the FMU, print what it holds."""
    from .cli import _config, output_file

    config = _config(args.config)
    out = output_file(args.out, "--out")
    path = build_fmu(config, out, args.library)
    if not getattr(args, "quiet", False):
        print(
            f"wrote {path}: FMI 2.0 Co-Simulation, inputs v_c (V), omega_d (rad/s), f_0 (N),"
            f" parameters = the configuration's keys and external_v_c (start values from"
            f" {args.config})"
        )
    return 0
