"""Random formation models for stochastic studies: per-case distributions of formation
properties and a random layered field, drawn reproducibly from a study seed and a case index.

A study varies flat configuration keys (those of :meth:`drillstring.config.Config.to_core_dict`,
e.g. ``"params.k_c"``) from case to case. Each random quantity has a distribution:

=================  ==========================================  ============================
``kind``           parameters                                  draw
=================  ==========================================  ============================
``normal``         ``mean``, ``std`` (>= 0)                    mean + std Z
``lognormal``      ``median`` (> 0), ``sigma`` (>= 0, of log)  median exp(sigma Z)
``uniform``        ``low`` < ``high``                          low + (high - low) U
``truncnormal``    ``mean``, ``std`` (> 0), ``low`` < ``high``  normal conditioned on
                                                               [low, high] (inverse CDF)
=================  ==========================================  ============================

**Reproducibility.** Every random quantity of case ``i`` is drawn from its own generator,
``numpy.random.Generator(PCG64(SeedSequence(seed, spawn_key=(i, tag))))`` with ``tag`` a
CRC-32 of the quantity's name. A draw therefore depends only on the study seed, the case index
and the name: not on the chunking, the number of threads or workers, the order of the
quantities, or which other quantities the study varies (adding a distribution does not change
the draws of the others).

**Random layered field** (:class:`RandomLayers`): the bit starts at the top of layer 0 and
drills down through ``n_layers - 1`` interfaces at random thicknesses (the core advances the
bit at each layer's ROP, Eq. 13); each layer's properties are drawn independently. A case's
layers are the core's ``formation.thickness``, ``formation.k_c``, ... sequences (one entry per
layer, top first; the last layer is infinitely thick).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, ClassVar

import numpy as np
from scipy import special

from .errors import ConfigError, ConfigTypeError
from .streams import case_draws, case_rng

__all__ = [
    "DISTRIBUTION_KINDS",
    "LAYER_PROPERTIES",
    "Distribution",
    "LogNormal",
    "Normal",
    "RandomLayers",
    "TruncatedNormal",
    "Uniform",
    "case_rng",
    "distribution_from_dict",
]

#: Per-layer formation properties (the Rust layered formation's fields, Params names).
LAYER_PROPERTIES = ("k_c", "s_0", "mu", "zeta", "n_b", "c_1", "c_2")


def _real(where: str, value: object) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise ConfigTypeError(
            f"{where} must be a real number, got {type(value).__name__} {value!r}",
            field=where,
            value=value,
            allowed="a real number",
        )
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(
            f"{where} = {v!r} is out of range: allowed a finite number",
            field=where,
            value=v,
            allowed="a finite number",
        )
    return v


def _require(ok: bool, where: str, value: float, allowed: str) -> None:
    if not ok:
        raise ConfigError(
            f"{where} = {value!r} is out of range: allowed {allowed}",
            field=where,
            value=value,
            allowed=allowed,
        )


@dataclass(frozen=True)
class Distribution:
    """Base class: a distribution of one real quantity. Subclasses define ``kind``, their
    parameters as fields, and :meth:`draw`. ``name`` (keyword only) is the dotted key used in
    error messages."""

    kind: ClassVar[str] = ""
    name: str = field(default="", compare=False, kw_only=True)

    def draw(self, rng: np.random.Generator) -> float:
        """One draw from ``rng``."""
        raise NotImplementedError

    def to_dict(self) -> dict[str, Any]:
        """The TOML table of this distribution (``kind`` and its parameters)."""
        out: dict[str, Any] = {"kind": self.kind}
        for f in self.__dataclass_fields__.values():
            if f.name != "name":
                out[f.name] = getattr(self, f.name)
        return out

    def _where(self, param: str) -> str:
        return f"{self.name}.{param}" if self.name else param


@dataclass(frozen=True)
class Normal(Distribution):
    """Normal distribution N(mean, std^2)."""

    kind: ClassVar[str] = "normal"
    mean: float = 0.0
    std: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "mean", _real(self._where("mean"), self.mean))
        object.__setattr__(self, "std", _real(self._where("std"), self.std))
        _require(self.std >= 0.0, self._where("std"), self.std, ">= 0")

    def draw(self, rng: np.random.Generator) -> float:
        return self.mean + self.std * float(rng.standard_normal())


@dataclass(frozen=True)
class LogNormal(Distribution):
    """Log-normal distribution: ``median * exp(sigma Z)``, Z standard normal (``sigma`` is the
    standard deviation of the natural logarithm; the mean is ``median exp(sigma^2 / 2)``)."""

    kind: ClassVar[str] = "lognormal"
    median: float = 1.0
    sigma: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "median", _real(self._where("median"), self.median))
        object.__setattr__(self, "sigma", _real(self._where("sigma"), self.sigma))
        _require(self.median > 0.0, self._where("median"), self.median, "> 0")
        _require(self.sigma >= 0.0, self._where("sigma"), self.sigma, ">= 0")

    def draw(self, rng: np.random.Generator) -> float:
        return self.median * math.exp(self.sigma * float(rng.standard_normal()))


@dataclass(frozen=True)
class Uniform(Distribution):
    """Uniform distribution on [low, high)."""

    kind: ClassVar[str] = "uniform"
    low: float = 0.0
    high: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "low", _real(self._where("low"), self.low))
        object.__setattr__(self, "high", _real(self._where("high"), self.high))
        _require(self.high > self.low, self._where("high"), self.high, f"> low = {self.low:g}")

    def draw(self, rng: np.random.Generator) -> float:
        return self.low + (self.high - self.low) * float(rng.random())


@dataclass(frozen=True)
class TruncatedNormal(Distribution):
    """Normal N(mean, std^2) conditioned on [low, high], drawn by the inverse CDF
    (``ndtri(Phi(a) + U (Phi(b) - Phi(a)))``): one uniform per draw, no rejection loop. The
    bounds should lie within about 8 standard deviations of the mean on the side of the
    distribution's mass (further out the normal CDF rounds to 0 or 1 and the draw to a bound)."""

    kind: ClassVar[str] = "truncnormal"
    mean: float = 0.0
    std: float = 1.0
    low: float = -math.inf
    high: float = math.inf

    def __post_init__(self) -> None:
        for p in ("mean", "std"):
            object.__setattr__(self, p, _real(self._where(p), getattr(self, p)))
        for p in ("low", "high"):
            v = getattr(self, p)
            if not (isinstance(v, float) and math.isinf(v)):
                object.__setattr__(self, p, _real(self._where(p), v))
        _require(self.std > 0.0, self._where("std"), self.std, "> 0")
        _require(self.high > self.low, self._where("high"), self.high, f"> low = {self.low:g}")
        a, b = self._cdf_bounds
        _require(
            b > a,
            self._where("low"),
            self.low,
            "a range [low, high] carrying probability under N(mean, std^2)",
        )

    @cached_property
    def _cdf_bounds(self) -> tuple[float, float]:
        """Phi((low - mean) / std), Phi((high - mean) / std), computed once."""
        a = float(special.ndtr((self.low - self.mean) / self.std))
        b = float(special.ndtr((self.high - self.mean) / self.std))
        return a, b

    def draw(self, rng: np.random.Generator) -> float:
        a, b = self._cdf_bounds
        z = float(special.ndtri(a + (b - a) * float(rng.random())))
        return min(max(self.mean + self.std * z, self.low), self.high)


_KINDS: dict[str, type[Distribution]] = {
    cls.kind: cls for cls in (Normal, LogNormal, Uniform, TruncatedNormal)
}
DISTRIBUTION_KINDS = tuple(_KINDS)


def distribution_from_dict(name: str, table: object) -> Distribution:
    """Build a distribution from its TOML table ``{kind = "...", <parameters>}``; errors name
    ``name`` (e.g. ``distributions.params.k_c.sigma``)."""
    if isinstance(table, Distribution):
        return table
    if not isinstance(table, Mapping):
        raise ConfigTypeError(
            f"{name} must be a table {{kind = ..., ...}}, got {type(table).__name__} {table!r}",
            field=name,
            value=table,
            allowed="a table",
        )
    kind = table.get("kind")
    if not isinstance(kind, str) or kind not in _KINDS:
        raise ConfigError(
            f"{name}.kind = {kind!r} is not allowed: allowed one of {DISTRIBUTION_KINDS}",
            field=f"{name}.kind",
            value=kind,
            allowed=f"one of {DISTRIBUTION_KINDS}",
        )
    cls = _KINDS[kind]
    params = {k: v for k, v in table.items() if k != "kind"}
    allowed = [f for f in cls.__dataclass_fields__ if f != "name"]
    for key in params:
        if key not in allowed:
            raise ConfigError(
                f"unknown key {name}.{key!r} for a {kind} distribution; allowed: "
                + ", ".join(allowed),
                field=f"{name}.{key}",
                value=params[key],
                allowed=", ".join(allowed),
            )
    return cls(name=name, **params)


@dataclass(frozen=True)
class RandomLayers:
    """A random layered formation: ``n_layers`` layers along the depth drilled by the bit.

    Attributes
    ----------
    n_layers : int
        Number of layers, >= 1 (layer 0 is where the bit starts; ``n_layers - 1`` interfaces).
    thickness : Distribution
        Thickness of each layer, m (the last layer extends to infinity and its thickness is
        not drawn): ``lognormal``, or ``uniform`` / ``truncnormal`` with ``low > 0``.
    properties : mapping of str to Distribution
        Per-layer formation properties, keys among :data:`LAYER_PROPERTIES`; a property not
        listed keeps the base configuration's value in every layer.
    """

    n_layers: int
    thickness: Distribution
    properties: Mapping[str, Distribution] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if isinstance(self.n_layers, bool) or not isinstance(self.n_layers, (int, np.integer)):
            raise ConfigTypeError(
                f"layers.n_layers must be an integer >= 1, got {self.n_layers!r}",
                field="layers.n_layers",
                value=self.n_layers,
                allowed="an integer >= 1",
            )
        _require(self.n_layers >= 1, "layers.n_layers", self.n_layers, "an integer >= 1")
        thickness = distribution_from_dict("layers.thickness", self.thickness)
        low = getattr(thickness, "low", None)
        if not (isinstance(thickness, LogNormal) or (low is not None and low > 0.0)):
            raise ConfigError(
                "layers.thickness must be a distribution of positive values: lognormal, or"
                f" uniform / truncnormal with low > 0; got {thickness.to_dict()}",
                field="layers.thickness",
                value=thickness.to_dict(),
                allowed="lognormal, or uniform / truncnormal with low > 0",
            )
        object.__setattr__(self, "thickness", thickness)
        props = {}
        for key, dist in self.properties.items():
            if key not in LAYER_PROPERTIES:
                raise ConfigError(
                    f"layers.properties.{key} is not a layer property; allowed: "
                    + ", ".join(LAYER_PROPERTIES),
                    field=f"layers.properties.{key}",
                    value=key,
                    allowed=", ".join(LAYER_PROPERTIES),
                )
            props[key] = distribution_from_dict(f"layers.properties.{key}", dist)
        object.__setattr__(self, "properties", props)

    @classmethod
    def from_dict(cls, table: Mapping[str, Any]) -> RandomLayers:
        allowed = ("n_layers", "thickness", "properties")
        for key in table:
            if key not in allowed:
                raise ConfigError(
                    f"unknown key layers.{key!r}; allowed: {', '.join(allowed)}",
                    field=f"layers.{key}",
                    value=table[key],
                    allowed=", ".join(allowed),
                )
        if "thickness" not in table:
            raise ConfigError("layers.thickness is required", field="layers.thickness")
        return cls(
            n_layers=table.get("n_layers", 1),
            thickness=table["thickness"],
            properties=dict(table.get("properties", {})),
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "n_layers": int(self.n_layers),
            "thickness": self.thickness.to_dict(),
            "properties": {k: d.to_dict() for k, d in self.properties.items()},
        }

    def draw(self, seed: int, case: int) -> dict[str, np.ndarray]:
        """The layers of one case, top first: ``{"thickness": (n_layers,), m, the last
        infinite; <property>: (n_layers,)}`` -- the core's ``formation.<field>`` sequences.
        Thicknesses and each property have their own stream (:func:`case_rng` with names
        ``formation.thickness``, ``formation.<property>``)."""
        return {k: v[0] for k, v in self.draw_cases(seed, [case]).items()}

    def draw_cases(self, seed: int, cases: Sequence[int] | np.ndarray) -> dict[str, np.ndarray]:
        """:meth:`draw` for many cases: each entry an array ``(len(cases), n_layers)``."""
        n = int(self.n_layers)

        def layers(dist: Distribution, count: int):
            return lambda rng: [dist.draw(rng) for _ in range(count)]

        thickness = np.array(
            case_draws(seed, cases, "formation.thickness", layers(self.thickness, n - 1)),
            dtype=float,
        ).reshape(len(cases), n - 1)
        out = {"thickness": np.hstack([thickness, np.full((len(cases), 1), math.inf)])}
        for key, dist in self.properties.items():
            out[key] = np.array(
                case_draws(seed, cases, f"formation.{key}", layers(dist, n)), dtype=float
            ).reshape(len(cases), n)
        return out
