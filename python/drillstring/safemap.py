"""Safe-operating maps: a sweep over the rotary speed omega_d and the applied WOB F_0 with Monte
Carlo over the formation at every point, giving per point the probability of stick-slip, bit
bounce and collar/wall impacts, for several controllers side by side.

Indicators (per case, from the summary metrics of the whole run, start-up transient included):

* **stick-slip**: ``stick_fraction > 0`` or ``min_bit_speed < 0.1 rad/s`` -- the bit nearly
  stops or turns backwards at least once (0.1 rad/s is the core's ``STICK_SPEED``, < 1 % of
  omega_d; since a sample with ``|dphi| < 0.1`` also has ``dphi < 0.1`` this is
  ``min_bit_speed < 0.1``);
* **bit bounce**: ``n_lift_offs > 0`` -- the bit leaves the formation at least once;
* **wall impacts**: ``n_impacts > 0`` -- at least one collar/borehole-wall impact.

Probabilities are over the cases of a point that finished (``ok``); failed cases are counted
in ``n_failed`` and left out. Every point sees the same formation draws (common random
numbers, :mod:`drillstring.study`), and so does every controller: the maps differ only by the
operating point and the controller.

Each controller's sweep is one :class:`~drillstring.study.Study` written to
``<out_dir>/<controller>/`` (resumable like any study).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._extras import missing_extra

try:
    import pandas as pd
except ImportError as exc:
    raise missing_extra(exc, "study", "drillstring.safemap") from exc

from .config import CONTROLLER_KINDS, Config, ControllerConfig
from .config import _check_int as _int
from .errors import ConfigError, ConfigTypeError, StudyError, shorten
from .formation import Distribution, RandomLayers
from .result import STICK_SPEED, stick_slip
from .study import (
    STUDY_ENGINE,
    STUDY_RTOL,
    Study,
    StudyReport,
    add_run_arguments,
    base_config,
    check_out_dir,
    dask_client,
    interrupted,
    load_study,
    no_case_ran,
    out_path,
    random_layers,
    real_list,
    run_study,
    study_rtol,
)
from .tomlio import read_toml

__all__ = [
    "INDICATORS",
    "PAPER_POINT",
    "SafeMap",
    "STICK_SPEED",
    "add_map_arguments",
    "controller_title",
    "indicators",
    "load_map",
    "load_map_spec",
    "map_main",
    "map_probabilities",
    "plot_map",
    "run_map",
]

#: The paper's operating point (omega_d rad/s, F_0 N), marked on the maps.
PAPER_POINT = (11.6, 100e3)
#: Indicator name -> title.
INDICATORS = {
    "stick_slip": "stick-slip",
    "bit_bounce": "bit bounce",
    "wall_impact": "wall impacts",
}
#: The study columns a map needs.
_MAP_COLUMNS = (
    "params.omega_d",
    "params.f_0",
    "ok",
    "stick_fraction",
    "min_bit_speed",
    "n_lift_offs",
    "n_impacts",
)
_TITLES = {"open_loop": "open loop", "lqr": "closed loop (LQR, Table 1 gains)"}


@dataclass(frozen=True)
class SafeMap:
    """A safe-operating map (see the module docstring).

    Attributes
    ----------
    base : Config
        The configuration at every point; its controller kind is replaced by each of
        ``controllers`` as :meth:`Config.replace <drillstring.config.Config.replace>` does:
        the base's gains where the kind uses them, else the kind's defaults (Table 1 for
        ``lqr``), and the base's ``controller.period`` and ``[sensors]``.
    omega_d : sequence of float
        Rotary speeds, rad/s.
    f_0 : sequence of float
        Applied WOBs, N.
    cases_per_point : int
        Monte Carlo cases per point.
    seed : int
        Seed of the formation draws.
    controllers : sequence of str
        Controller kinds, one map each; default open loop and LQR.
    distributions, layers
        The formation randomness, as in :class:`~drillstring.study.Study`.
    chunk_size : int
        Cases per chunk.
    rtol : float
        Relative tolerance of every case (``[map] rtol``), as ``rtol`` of
        :class:`~drillstring.study.Study`; default :data:`~drillstring.study.STUDY_RTOL`.
    engine : str
        ``"ensemble"`` or ``"scalar"`` (``[map] engine``), as ``engine`` of
        :class:`~drillstring.study.Study`; default :data:`~drillstring.study.STUDY_ENGINE`.
    """

    base: Config
    omega_d: Sequence[float]
    f_0: Sequence[float]
    cases_per_point: int
    seed: int
    controllers: Sequence[str] = ("open_loop", "lqr")
    distributions: Mapping[str, Distribution] = field(default_factory=dict)
    layers: RandomLayers | None = None
    chunk_size: int = 256
    rtol: float = STUDY_RTOL
    engine: str = STUDY_ENGINE

    def __post_init__(self) -> None:
        object.__setattr__(self, "omega_d", real_list("map.omega_d", self.omega_d))
        object.__setattr__(self, "f_0", real_list("map.f_0", self.f_0))
        for name in ("cases_per_point", "chunk_size"):
            object.__setattr__(self, name, _int(f"map.{name}", getattr(self, name), 1))
        object.__setattr__(self, "seed", _int("map.seed", self.seed, 0))
        controllers = self.controllers
        allowed = f"a non-empty list of distinct kinds among {CONTROLLER_KINDS}"
        if (
            isinstance(controllers, (str, bytes))
            or not isinstance(controllers, (list, tuple))
            or not controllers
            or any(not isinstance(k, str) for k in controllers)
            or len(set(controllers)) != len(controllers)
        ):
            raise ConfigTypeError(
                f"map.controllers must be {allowed}, got {shorten(repr(controllers))}",
                field="map.controllers",
                value=controllers,
                allowed=allowed,
            )
        for kind in controllers:
            if kind not in CONTROLLER_KINDS:
                raise ConfigError(
                    f"map.controllers: {shorten(repr(kind))} is not a controller kind; allowed"
                    f" {CONTROLLER_KINDS}",
                    field="map.controllers",
                    value=kind,
                    allowed=allowed,
                )
        object.__setattr__(self, "controllers", tuple(controllers))
        for kind in self.controllers:  # validate every study now, not half way through the run
            try:
                self.study(kind)
            except ConfigError as exc:
                field = exc.field or ""
                if field.startswith("study."):  # the map's names for the study's settings
                    exc = type(exc)(
                        str(exc).replace("study.", "map.", 1),
                        field="map." + field.removeprefix("study."),
                        value=exc.value,
                        allowed=exc.allowed,
                    )
                raise exc from None

    def titles(self) -> dict[str, str]:
        """Each controller's heading on the maps (:func:`controller_title`)."""
        return {kind: controller_title(self.study(kind).base) for kind in self.controllers}

    def study(self, controller: str) -> Study:
        """The sweep of one controller as a study."""
        base = self.base.replace({"controller.kind": controller})
        n_points = len(self.omega_d) * len(self.f_0)
        return Study(
            base=base,
            n_cases=n_points * self.cases_per_point,
            seed=self.seed,
            chunk_size=self.chunk_size,
            distributions=self.distributions,
            layers=self.layers,
            sweep={"params.omega_d": self.omega_d, "params.f_0": self.f_0},
            rtol=self.rtol,
            engine=self.engine,
        )

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], root: Path | None = None) -> SafeMap:
        """From the TOML layout: ``[map]`` (``omega_d``, ``f_0`` lists, ``cases_per_point``,
        ``seed``, optional ``controllers``, ``chunk_size``, ``rtol``, ``engine``), ``[base]``,
        ``[distributions]``, ``[layers]`` as in a study file (the rtol's precedence too:
        ``map.rtol``, else ``base.solver.rtol`` of this file, else the study default)."""
        allowed = ("map", "base", "distributions", "layers")
        if not isinstance(data, Mapping):
            raise ConfigTypeError("a map specification must be a table", value=data)
        for key in data:
            if key not in allowed:
                raise ConfigError(
                    f"unknown key {shorten(repr(key))}; allowed: {', '.join(allowed)}", field=key
                )
        keys = (
            "omega_d",
            "f_0",
            "cases_per_point",
            "seed",
            "controllers",
            "chunk_size",
            "rtol",
            "engine",
        )
        tables = {name: data.get(name, {}) for name in ("map", "distributions")}
        for name, table in tables.items():
            if not isinstance(table, Mapping):
                raise ConfigTypeError(
                    f"[{name}] must be a table, got {type(table).__name__}",
                    field=name,
                    value=table,
                    allowed="a table",
                )
        head = dict(tables["map"])
        for key in head:
            if key not in keys:
                raise ConfigError(
                    f"unknown key 'map.{shorten(str(key))}'; allowed: {', '.join(keys)}",
                    field=f"map.{key}",
                )
        for key in ("omega_d", "f_0", "cases_per_point", "seed"):
            if key not in head:
                raise ConfigError(f"map.{key} is required", field=f"map.{key}")
        layers = data.get("layers")
        base = base_config(data.get("base", {}), root)
        head["rtol"] = study_rtol(head.get("rtol"), data.get("base", {}))
        return cls(
            base=base,
            distributions=dict(tables["distributions"]),
            layers=None if layers is None else random_layers(layers),
            **head,
        )


def load_map_spec(path: str | Path) -> SafeMap:
    """Read a safe-map specification from a TOML file."""
    path = Path(path)
    return SafeMap.from_dict(read_toml(path, "map"), root=path.parent)


def run_map(
    spec: SafeMap,
    out_dir: str | Path,
    *,
    threads: int = 0,
    client: Any = None,
    progress: bool = True,
) -> dict[str, StudyReport]:
    """Run every controller's sweep into ``<out_dir>/<controller>/`` (resuming)."""
    out_dir = Path(out_dir)
    return {
        kind: run_study(
            spec.study(kind), out_dir / kind, threads=threads, client=client, progress=progress
        )
        for kind in spec.controllers
    }


def indicators(df: pd.DataFrame) -> pd.DataFrame:
    """The per-case indicators (boolean columns of :data:`INDICATORS`) of a study DataFrame."""
    return pd.DataFrame(
        {
            "stick_slip": stick_slip(df["stick_fraction"], df["min_bit_speed"]),
            "bit_bounce": (df["n_lift_offs"] > 0).fillna(False).astype(bool),
            "wall_impact": (df["n_impacts"] > 0).fillna(False).astype(bool),
        },
        index=df.index,
    )


def map_probabilities(df: pd.DataFrame) -> pd.DataFrame:
    """Per point of a sweep study: ``omega_d``, ``f_0``, ``n_ok``, ``n_failed`` and
    ``p_<indicator>`` over the finished cases (NaN where none finished)."""
    flags = indicators(df).astype(float)
    flags.loc[~df["ok"].to_numpy(dtype=bool)] = np.nan  # failed cases are left out
    grouped = pd.concat(
        [df[["point", "params.omega_d", "params.f_0", "ok"]], flags], axis=1
    ).groupby("point", sort=True)
    out = grouped[["params.omega_d", "params.f_0"]].first()
    out.columns = ["omega_d", "f_0"]
    out["n_ok"] = grouped["ok"].sum().astype(int)
    out["n_failed"] = grouped["ok"].count() - out["n_ok"]
    for name in INDICATORS:
        out[f"p_{name}"] = grouped[name].mean()
    return out.reset_index()


def load_map(out_dir: str | Path, controllers: Sequence[str] | None = None) -> pd.DataFrame:
    """The probabilities of every controller in ``out_dir`` (a ``controller`` column added)."""
    out_dir = Path(out_dir)
    if controllers is None:
        controllers = [k for k in CONTROLLER_KINDS if (out_dir / k / "study.toml").exists()]
    frames = []
    for kind in controllers:
        probs = map_probabilities(load_study(out_dir / kind, columns=_MAP_COLUMNS))
        probs.insert(0, "controller", kind)
        frames.append(probs)
    return pd.concat(frames, ignore_index=True)


def _edges(values: np.ndarray) -> np.ndarray:
    """Cell edges around sorted centres (midpoints, ends mirrored)."""
    if values.size == 1:
        return np.array([values[0] - 0.5, values[0] + 0.5])
    mid = 0.5 * (values[1:] + values[:-1])
    return np.concatenate(([2 * values[0] - mid[0]], mid, [2 * values[-1] - mid[-1]]))


def controller_title(config: Config) -> str:
    """The heading of a controller's maps: ``"closed loop (LQR, Table 1 gains)"`` for the
    kind at its defaults, else its law with the gains and sampling that ran
    (:func:`drillstring.display.law_label`)."""
    from .display import law_label

    c = config.controller
    if c.kind in _TITLES and c == ControllerConfig(kind=c.kind):
        return _TITLES[c.kind]
    return law_label(config)


def plot_map(
    probs: pd.DataFrame,
    path: str | Path | None = None,
    title: str | None = None,
    labels: Mapping[str, str] | None = None,
):
    """Heat maps of the probabilities, one row per indicator, one column per controller,
    with the paper's operating point marked; saved to ``path`` if given. Returns the figure.
    ``labels``: controller kind -> heading (default a name of the kind at its defaults; a map
    gives :func:`controller_title` of each study, :meth:`SafeMap.titles`)."""
    from .plot import InlineFigure

    labels = {**_TITLES, **(labels or {})}
    kinds = list(dict.fromkeys(probs["controller"]))
    fig = InlineFigure(
        figsize=(4.6 * len(kinds) + 1.2, 3.3 * len(INDICATORS)), layout="constrained"
    )
    axes = fig.subplots(len(INDICATORS), len(kinds), squeeze=False, sharex=True, sharey=True)
    mesh = None
    for col, kind in enumerate(kinds):
        sub = probs[probs["controller"] == kind]
        omegas = np.unique(sub["omega_d"].to_numpy())
        wobs = np.unique(sub["f_0"].to_numpy())
        for row, (name, heading) in enumerate(INDICATORS.items()):
            grid = (
                sub.pivot(index="f_0", columns="omega_d", values=f"p_{name}")
                .reindex(index=wobs, columns=omegas)
                .to_numpy()
            )
            ax = axes[row, col]
            mesh = ax.pcolormesh(
                _edges(omegas),
                _edges(wobs) / 1e3,
                np.ma.masked_invalid(grid),
                vmin=0.0,
                vmax=1.0,
                cmap="magma_r",
                shading="flat",
            )
            for i, w in enumerate(wobs):
                for j, o in enumerate(omegas):
                    p = grid[i, j]
                    if np.isfinite(p):
                        ax.text(
                            o,
                            w / 1e3,
                            f"{p:.2f}".lstrip("0") if p < 1 else "1",
                            ha="center",
                            va="center",
                            fontsize=6.5,
                            color="white" if p > 0.6 else "black",
                        )
            ax.plot(  # a ring, so that the cell's value stays legible
                PAPER_POINT[0],
                PAPER_POINT[1] / 1e3,
                marker="o",
                markersize=20,
                markerfacecolor="none",
                markeredgecolor="tab:cyan",
                markeredgewidth=2.2,
                linestyle="none",
                label="paper (11.6 rad/s, 100 kN)",
            )
            ax.set_title(f"{heading}: {labels.get(kind, kind)}", fontsize="medium")
            if row == len(INDICATORS) - 1:
                ax.set_xlabel(r"rotary speed $\omega_d$ (rad/s)")
            if col == 0:
                ax.set_ylabel(r"applied WOB $F_0$ (kN)")
    if mesh is not None:
        fig.colorbar(mesh, ax=axes, shrink=0.6, label="probability")
    if title:
        fig.suptitle(title)
    if path is not None:
        fig.savefig(path, dpi=130)
    return fig


# --- command line ---------------------------------------------------------------------------


def add_map_arguments(parser: Any) -> None:
    """The arguments of ``drillstring map CONFIG`` (for :func:`map_main`)."""
    parser.add_argument("config", metavar="CONFIG", help="safe-map specification (TOML)")
    parser.add_argument(
        "--out",
        metavar="DIR",
        help="output directory (default: ./<CONFIG stem>): DIR/<controller>/ studies,"
        " DIR/probabilities.csv, DIR/safe_map.png; rerun with the same DIR to resume",
    )
    parser.add_argument(
        "--figure",
        metavar="PATH",
        help="where to write the heat maps (default DIR/safe_map.png; .pdf/.svg also work)",
    )
    add_run_arguments(parser)


def check_figure_path(path: Path) -> None:
    """Refuse a figure file whose format matplotlib cannot write or whose directory cannot be
    written, before any computation (:class:`ConfigError` naming ``--figure``)."""
    from matplotlib.figure import Figure

    from .cli import output_file

    formats = Figure().canvas.get_supported_filetypes()
    suffix = path.suffix.lower().lstrip(".")
    if suffix not in formats:
        raise ConfigError(
            f"--figure {shorten(str(path))!r}: unsupported figure format"
            f" {shorten(suffix or '(none)')!r}; allowed a file name ending in"
            f" {', '.join('.' + f for f in sorted(formats))}",
            field="--figure",
            value=str(path),
            allowed=", ".join(sorted(formats)),
        )
    output_file(path, "--figure")


def map_main(args: Any) -> int:
    """``drillstring map CONFIG``: run (or resume) every controller's sweep, write the
    probabilities table and the heat maps. Exit code 0, or 2 if an output directory holds
    another study, a file cannot be written or no case of a controller's sweep ran
    (:func:`~drillstring.study.no_case_ran`); :class:`ConfigError` propagates."""
    import sys

    from .cli import reject_url

    spec = load_map_spec(args.config)
    out = out_path(args.out, args.config)
    quiet = getattr(args, "quiet", False)
    if args.figure:
        reject_url(args.figure, "--figure")
    figure = Path(args.figure) if args.figure else out / "safe_map.png"
    check_figure_path(figure)  # before the computation, not after it
    check_out_dir(out)
    try:
        with dask_client(args.scheduler) as client:
            reports = run_map(spec, out, threads=args.threads, client=client, progress=not quiet)
    except StudyError as exc:
        print(f"drillstring: error: {shorten(str(exc), 400)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return interrupted(out, sum(spec.study(k).n_chunks for k in spec.controllers))
    for kind, report in reports.items():
        if report.all_invalid:
            return no_case_ran(report, f"the map's {kind} sweep")
    probs = load_map(out, spec.controllers)
    table = out / "probabilities.csv"
    writes = (
        (table, lambda: probs.to_csv(table, index=False)),
        (figure, lambda: plot_map(probs, figure, labels=spec.titles())),
    )
    for path, write in writes:
        try:
            write()
        except OSError as exc:  # a full disk, ...: the studies are on disk, a rerun resumes
            print(f"drillstring: error: cannot write {shorten(str(path))}:"
                  f" {exc.strerror or exc}", file=sys.stderr)  # fmt: skip
            return 2
    at = probs[(probs["omega_d"] == PAPER_POINT[0]) & (probs["f_0"] == PAPER_POINT[1])]
    for row in at.itertuples():
        print(
            f"{row.controller} at the paper's point: P(stick-slip) = {row.p_stick_slip:.2f},"
            f" P(bit bounce) = {row.p_bit_bounce:.2f}, P(wall impact) = {row.p_wall_impact:.2f}"
        )
    n_failed = int(probs["n_failed"].sum())
    print(
        f"{len(probs)} points x {spec.cases_per_point} cases in {out}/, {n_failed} failed;"
        f" figure {figure}, table {out / 'probabilities.csv'}"
    )
    return 0
