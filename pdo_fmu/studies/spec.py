"""The TOML specification of a design study (``pdo-fmu study SPEC.toml``), validated.

A spec has five tables (every key is checked; a mistake raises :class:`SpecError`
naming the key path, its value and what is allowed, before anything runs):

``[base]``
    The nominal loop, as the CLI takes it: dimensionless (the keys of
    :class:`~pdo_fmu.physics.params.PDOParams`: ``n_modes``, ``gamma``, ``f1`` or
    ``Ts``, ``L``, ``sigma``, ``F0``, ``xi_s``, ``xi_a``, ``x0``, ``xdot0``,
    ``b_pre``, ``pulse_width``, ``offset``, the noise ``kT``, ``comparator_noise``,
    ``pulse_noise`` and its ``seed``, docs/model.md §11; eq. (3) units, docs/design.md §1) or a
    physical beam in SI (the CLI's SI options: ``length``, ``width``,
    ``thickness`` in m, ``E`` in Pa, ``density`` in kg/m³, ``c`` in N·s/m² or
    ``Q``, ``fs`` in Hz, ``impulse`` in N·s or ``force`` in N with
    ``pulse_duration`` in s, ``temperature`` in K instead of ``kT``;
    :mod:`pdo_fmu.physics.units`), which then replaces ``gamma``, ``f1``/``Ts`` and ``F0``.
``[vary.NAME]``
    One table per varied parameter (a scalar of ``[base]``, or a PDOParams default):
    ``dist = "normal"`` with ``sd`` (absolute, or a fraction of the nominal with
    ``relative = true``) and an optional ``truncate = [lo, hi]`` (absolute values
    around the nominal); ``dist = "uniform"`` with ``half_width`` (``relative``
    as for normal) or ``low`` and ``high``; ``dist = "lognormal"`` with ``sd`` of
    ln(value) (median = the nominal) and an optional ``truncate``; or
    ``grid = [v1, v2, …]`` (the only form for the integers ``L``, ``sigma``,
    ``b_pre``). The nominal is always the ``[base]`` value.
``[run]``
    ``samples`` (random draws per grid point, 1 … 10⁷ in total), ``seed``
    (0 … 2⁶⁴ − 1), ``steps`` (the run length N), ``window`` (the final window of
    the amplitudes and bits, default the last quarter), ``chunk`` (samples per
    task).
``[engine]``
    ``kind = "map"`` (the batch map of eq. (13), in chunks) or ``"fmu"`` (one FMU
    co-simulation per sample, docs/design.md §3) with ``backend = "native" |
    "pythonfmu"``, ``fmi = 2 | 3``, ``clocks`` (FMI 3 only).
``[criterion]``
    Pass/fail of a sample: the loop ``state`` (default ``"oscillating"``), the
    intended dominant ``mode`` (1-based) and an ``amplitude = [lo, hi]`` band on that
    mode's amplitude (dimensionless, half peak-to-peak, docs/design.md §4) or, for
    an SI beam, ``amplitude_m`` in metres (the modal amplitude times the length).

Sample i of a study is grid point ``i // samples`` (row-major over the grid
parameters in the spec's order) and random draw ``i % samples``; the draws of a
parameter for sample i come from ``numpy.random.SeedSequence(seed, spawn_key=(i,
crc32(name)))`` alone, so they depend on (seed, i, name) only — not on the chunking,
the worker, nor the other parameters.
"""

from __future__ import annotations

import importlib.resources
import math
import tomllib
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..core.limits import DEFAULTS, FMU_SEED_MAX, LIMITS, MAP_LIMITS, MAX_MODES, Limit
from ..physics.params import PDOParams
from ..physics.pdo_map import MAX_STEPS
from ..physics.units import SI_DERIVED, SI_INPUTS, PhysicalBeam
from .analysis import STATES

__all__ = ["SpecError", "Study", "Varied", "Engine", "Criterion", "load_spec", "parse_spec",
           "example_specs", "STATES", "MAX_SAMPLES"]

#: largest number of samples of one study (grid points × draws)
MAX_SAMPLES = 10**7
MAX_CHUNK = 100_000
#: samples whose loop is built before a study starts (all of a study up to this size)
CHECKED_SAMPLES = 50_000
#: an unbounded distribution (normal, lognormal) needs no truncation when the
#: parameter's limit lies at least this many standard deviations from the nominal
#: (probability below 1e-15); closer, ``truncate`` is required
SAFE_SDS = 8.0
#: smallest probability mass a truncation may keep (rejection sampling stays cheap)
MIN_TRUNCATED_MASS = 1e-3

_POSITIVE = Limit(0.0, 1e30, lo_open=True)
#: the dimensionless loop keys (PDOParams) and their limits (None: checked by PDOParams)
_LOOP: dict[str, Limit | None] = {
    "n_modes": LIMITS["n_modes"], "gamma": LIMITS["gamma"], "f1": _POSITIVE,
    "Ts": LIMITS["Ts"], "L": LIMITS["L"], "sigma": LIMITS["sigma"], "F0": MAP_LIMITS["F0"],
    "xi_s": LIMITS["xi_s"], "xi_a": LIMITS["xi_a"], "x0": None, "xdot0": None,
    "b_pre": LIMITS["b_pre"], "pulse_width": LIMITS["pulse_width"],
    "offset": LIMITS["offset"],
    # the noise (docs/model.md §11); F0 = 0 (the open loop) is the map's too
    "kT": MAP_LIMITS["kT"], "comparator_noise": MAP_LIMITS["comparator_noise"],
    "pulse_noise": MAP_LIMITS["pulse_noise"], "seed": MAP_LIMITS["seed"],
}
#: the SI keys (the CLI's SI options) and their limits, and what a physical beam
#: determines (refused together with one, as by the CLI): physics/units.py
_SI, _SI_DERIVED = SI_INPUTS, SI_DERIVED
_INTEGER = ("n_modes", "L", "sigma", "b_pre", "seed")
_PER_MODE = ("gamma", "Q", "x0", "xdot0")
#: seed: a float64 input row would round seeds above 2⁵³
_NOT_VARIED = ("n_modes", "x0", "xdot0", "seed")

_TABLES = ("base", "vary", "run", "engine", "criterion")
_RUN_KEYS = ("samples", "seed", "steps", "window", "chunk")
_ENGINE_KEYS = ("kind", "backend", "fmi", "clocks")
_CRITERION_KEYS = ("mode", "state", "amplitude", "amplitude_m")
_DIST_FIELDS = {
    "normal": {"required": ("sd",), "optional": ("relative", "truncate")},
    "uniform": {"required": (), "optional": ("half_width", "relative", "low", "high")},
    "lognormal": {"required": ("sd",), "optional": ("truncate",)},
}
_DEFAULT_CHUNK = {"map": 64, "fmu": 2}


class SpecError(ValueError):
    """A mistake in a study spec: the message names the key path, its value and what is allowed.

    Attributes
    ----------
    key : str
        The key path, e.g. ``"vary.thickness.sd"``.
    """

    def __init__(self, key: str, value: object, allowed: str) -> None:
        self.key = key
        self._parts = (key, value, allowed)
        super().__init__(f"{key} = {_show(value)} is invalid: allowed {allowed}")

    def __reduce__(self) -> tuple[type, tuple[str, object, str]]:  # raised in a Dask worker
        return (SpecError, self._parts)


def _show(value: object) -> str:
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_show(v)}" for k, v in value.items()) + "}"
    if isinstance(value, str):
        return repr(value)
    return repr(value) if not isinstance(value, float) else f"{value!r}"


# --------------------------------------------------------------------------- types
def _is_number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _number(key: str, v: object, what: str = "a number") -> float:
    if not _is_number(v) or not math.isfinite(float(v)):  # type: ignore[arg-type]
        raise SpecError(key, v, f"{what} (a finite TOML number)")
    return float(v)  # type: ignore[arg-type]


def _integer(key: str, v: object, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise SpecError(key, v, f"an integer {lo} <= {key.rsplit('.', 1)[-1]} <= {hi}")
    if not lo <= v <= hi:
        raise SpecError(key, v, f"{lo} <= {key.rsplit('.', 1)[-1]} <= {hi}")
    return v


def _boolean(key: str, v: object) -> bool:
    if not isinstance(v, bool):
        raise SpecError(key, v, "true or false")
    return v


def _table(key: str, v: object) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise SpecError(key, v, "a TOML table")
    return v


def _keys(key: str, table: Mapping[str, object], allowed: tuple[str, ...]) -> None:
    for name in table:
        if name not in allowed:
            raise SpecError(f"{key}.{name}" if key else name, table[name],
                            f"one of the keys {', '.join(allowed)} (unknown key)")


def _in_limit(key: str, name: str, v: float, limit: Limit) -> None:
    try:
        limit.check(name, v)
    except ValueError:
        raise SpecError(key, v, limit.describe(name)) from None


def _pair(key: str, v: object) -> tuple[float, float]:
    if not isinstance(v, list) or len(v) != 2:
        raise SpecError(key, v, "a pair [lo, hi] of numbers with lo < hi")
    lo, hi = (_number(f"{key}[{k}]", x) for k, x in enumerate(v))
    if not lo < hi:
        raise SpecError(key, v, "a pair [lo, hi] of numbers with lo < hi")
    return lo, hi


# --------------------------------------------------------------------------- parts
@dataclass(frozen=True)
class Varied:
    """One varied parameter: a distribution around the nominal, or a grid.

    ``kind`` is ``"normal"``, ``"uniform"``, ``"lognormal"`` or ``"grid"``. For
    normal/lognormal ``scale`` is the absolute standard deviation (lognormal: of
    ln(value)); for uniform ``low``/``high`` are the absolute bounds; ``truncate``
    the absolute bounds of a truncated distribution (None: none).
    """

    name: str
    kind: str
    nominal: float
    scale: float = 0.0
    low: float = -math.inf
    high: float = math.inf
    truncate: tuple[float, float] | None = None
    grid: tuple[float, ...] = ()
    stream: int = 0  #: crc32 of the name: the second spawn key of its draws

    def draw(self, seed: int, index: int) -> float:
        """The value of sample ``index`` (random kinds only): a function of (seed, index, name)."""
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index, self.stream)))
        lo, hi = self.truncate if self.truncate is not None else (-math.inf, math.inf)
        while True:  # rejection sampling for a truncation (kept mass >= MIN_TRUNCATED_MASS)
            if self.kind == "uniform":
                return self.low + (self.high - self.low) * float(rng.random())
            z = float(rng.standard_normal())
            value = (self.nominal + self.scale * z if self.kind == "normal"
                     else self.nominal * math.exp(self.scale * z))
            if lo <= value <= hi:
                return value

    def support(self) -> tuple[float, float]:
        """The smallest and largest value a sample can take."""
        if self.kind == "grid":
            return min(self.grid), max(self.grid)
        if self.kind == "uniform":
            return self.low, self.high
        if self.truncate is not None:
            return self.truncate
        return (-math.inf if self.kind == "normal" else 0.0), math.inf

    def describe(self) -> str:
        """A short text of the distribution, for the summary and plots."""
        if self.kind == "grid":
            return f"grid of {len(self.grid)}"
        if self.kind == "uniform":
            return f"uniform [{self.low:.6g}, {self.high:.6g}]"
        trunc = "" if self.truncate is None else (
            f", truncated to [{self.truncate[0]:.6g}, {self.truncate[1]:.6g}]")
        what = "sd" if self.kind == "normal" else "sd of ln"
        return f"{self.kind} around {self.nominal:.6g}, {what} {self.scale:.4g}{trunc}"


@dataclass(frozen=True)
class Engine:
    """How the samples are simulated: the batch map or one FMU co-simulation each."""

    kind: str = "map"
    backend: str = "native"
    fmi: int = 2
    clocks: bool = False


@dataclass(frozen=True)
class Criterion:
    """Pass/fail of a sample: loop state, intended dominant mode, amplitude band."""

    state: str = "oscillating"
    mode: int | None = None
    amplitude: tuple[float, float] | None = None  #: dimensionless band (docs/design.md §4)
    amplitude_m: tuple[float, float] | None = None  #: SI band, metres

    def describe(self) -> str:
        parts = [f"loop {self.state}"]
        if self.mode is not None:
            parts.append(f"mode {self.mode} dominant")
        if self.amplitude is not None:
            parts.append(f"{self.amplitude[0]:g} <= A{self.mode} <= {self.amplitude[1]:g}")
        if self.amplitude_m is not None:
            parts.append(f"{self.amplitude_m[0]:g} m <= A{self.mode} <= "
                         f"{self.amplitude_m[1]:g} m")
        return ", ".join(parts)


@dataclass(frozen=True)
class Study:
    """A validated study spec (see the module docstring); picklable, sent to the workers."""

    base: dict[str, Any]
    si: bool
    n_modes: int
    varied: tuple[Varied, ...]
    samples: int
    seed: int
    steps: int
    window: int
    chunk: int
    engine: Engine
    criterion: Criterion
    canonical: dict[str, Any] = field(repr=False)

    # ------------------------------------------------------------ indexing
    @property
    def grids(self) -> tuple[Varied, ...]:
        return tuple(v for v in self.varied if v.kind == "grid")

    @property
    def n_grid(self) -> int:
        """Number of grid points (1 without grids)."""
        return math.prod(len(v.grid) for v in self.grids)

    @property
    def n_samples(self) -> int:
        """Total samples: grid points × draws per point."""
        return self.n_grid * self.samples

    @property
    def n_chunks(self) -> int:
        return -(-self.n_samples // self.chunk)

    def chunk_indices(self, k: int) -> range:
        """The sample indices of chunk ``k``."""
        return range(k * self.chunk, min((k + 1) * self.chunk, self.n_samples))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.varied)

    def inputs(self, indices: range | list[int]) -> NDArray[np.float64]:
        """The varied values of the given samples, shape (n, P), in the order of ``varied``."""
        out = np.empty((len(indices), len(self.varied)))
        sizes = [len(v.grid) for v in self.grids]
        for row, i in enumerate(indices):
            g = i // self.samples
            point = np.unravel_index(g, sizes) if sizes else ()
            gk = 0
            for col, v in enumerate(self.varied):
                if v.kind == "grid":
                    out[row, col] = v.grid[int(point[gk])]
                    gk += 1
                else:
                    out[row, col] = v.draw(self.seed, i)
        return out

    # ------------------------------------------------------------ the loop
    def values(self, row: NDArray[np.float64] | None = None) -> dict[str, Any]:
        """The base values with the varied ones of one input row replaced."""
        values = dict(self.base)
        if row is not None:
            for v, x in zip(self.varied, row, strict=True):
                values[v.name] = int(x) if v.name in _INTEGER else float(x)
        return values

    def params(self, row: NDArray[np.float64] | None = None) -> PDOParams:
        """The PDOParams of one input row (None: the nominal loop)."""
        return loop_params(self.values(row), self.si)

    def sample_params(self, indices: range, rows: NDArray[np.float64]) -> list[PDOParams]:
        """The loops of samples ``indices`` (their input ``rows``); SpecError for an invalid one."""
        out = []
        for i, row in zip(indices, rows, strict=True):
            try:
                out.append(self.params(row))
            except ValueError as err:
                drawn = {v.name: float(x) for v, x in zip(self.varied, row, strict=True)}
                raise SpecError("vary", drawn, f"values giving a valid loop: sample {i} "
                                f"gives {err}") from None
        return out

    def length_m(self, row: NDArray[np.float64] | None = None) -> float | None:
        """The beam length l in m of one sample (SI studies; None otherwise)."""
        return float(self.values(row)["length"]) if self.si else None

    def fs_hz(self, row: NDArray[np.float64] | None = None) -> float | None:
        return float(self.values(row)["fs"]) if self.si else None

    def check_samples(self, indices: range | None = None) -> None:
        """Build each sample's loop (parameters only, nothing runs): the first invalid one
        raises a SpecError naming the varied keys and the sample.

        Default: the first :data:`CHECKED_SAMPLES` samples (all of a study up to that size;
        ~0.3 ms each); the tasks build every sample's loop again and raise the same error.
        """
        indices = range(min(self.n_samples, CHECKED_SAMPLES)) if indices is None else indices
        self.sample_params(indices, self.inputs(indices))


# --------------------------------------------------------------------------- loop
def loop_params(values: Mapping[str, Any], si: bool) -> PDOParams:
    """PDOParams from the base keys (dimensionless, or SI as the CLI's SI options)."""
    loop = {k: v for k, v in values.items() if k in _LOOP}
    for k in ("gamma", "x0", "xdot0"):
        if isinstance(loop.get(k), list):
            loop[k] = tuple(loop[k])
    if not si:
        return PDOParams(**loop)
    q = values.get("Q")
    beam = PhysicalBeam(values["length"], values["width"], values["thickness"], values["E"],
                        values["density"], damping=values.get("c"),
                        q_factor=tuple(q) if isinstance(q, list) else q)
    return beam.pdo_params(values["fs"], impulse=values.get("impulse"),
                           force=values.get("force"),
                           pulse_duration=values.get("pulse_duration"),
                           temperature=values.get("temperature"), **loop)


# --------------------------------------------------------------------------- parse
def example_specs() -> dict[str, Traversable]:
    """The example specs shipped with the package (``pdo_fmu.examples``), by name.

    ``{"tolerance": …/tolerance.toml}``: the files of ``examples/`` in a checkout, package
    data in an installed wheel (``pdo-fmu study --example NAME``).
    """
    root = importlib.resources.files("pdo_fmu.examples")
    return {f.name.removesuffix(".toml"): f for f in sorted(root.iterdir(), key=lambda f: f.name)
            if f.name.endswith(".toml")}


def load_spec(path: str | Path) -> Study:
    """Read and validate a study spec file (TOML)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as err:
        raise SpecError("SPEC", str(p), f"a readable TOML file ({err.strerror})") from None
    except UnicodeDecodeError:
        raise SpecError("SPEC", str(p), "a TOML file; this is not UTF-8 text") from None
    return parse_spec(_toml(text, str(p)))


def _toml(text: str, source: str) -> dict[str, Any]:
    """The parsed TOML of ``text``; a SpecError naming ``source`` and where the parser stopped."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        # tomllib ends its message with "(at line L, column C)" or "(at end of document)"
        reason, _, where = str(err).rpartition(" (at ")
        where = f" at {where.rstrip(')')}" if reason else ""
        raise SpecError("SPEC", source, f"a TOML file; this is not valid TOML{where}: "
                        f"{reason or err}") from None
    except RecursionError:  # valid TOML, but nested deeper than the parser's recursion
        raise SpecError("SPEC", source, "a TOML file of arrays and tables nested a few levels "
                        "deep (a spec needs at most 3); this one is nested too deeply to "
                        "parse") from None


def parse_spec(text: str | Mapping[str, Any]) -> Study:
    """Validate a spec given as TOML text or as the parsed dict.

    Raises
    ------
    SpecError
        For the first mistake: the key path, its value and what is allowed.
    """
    if isinstance(text, str):
        raw = _toml(text, "<the TOML text>")
    else:
        raw = dict(text)
    _keys("", raw, _TABLES)
    for name in ("base", "run"):
        if name not in raw:
            raise SpecError(name, None, f"a [{name}] table (required)")
    base, si, n_modes = _parse_base(_table("base", raw["base"]))
    varied = _parse_vary(_table("vary", raw.get("vary", {})), base, si)
    engine = _parse_engine(_table("engine", raw.get("engine", {})))
    _check_engine_noise(engine, base, varied)
    run = _parse_run(_table("run", raw["run"]), varied, engine)
    criterion = _parse_criterion(_table("criterion", raw.get("criterion", {})), n_modes, si)
    canonical = {
        "base": base,
        "vary": {v.name: raw["vary"][v.name] for v in varied},
        "run": run,
        "engine": {"kind": engine.kind, "backend": engine.backend, "fmi": engine.fmi,
                   "clocks": engine.clocks},
        "criterion": {k: v for k, v in (("state", criterion.state), ("mode", criterion.mode),
                                        ("amplitude", criterion.amplitude),
                                        ("amplitude_m", criterion.amplitude_m))
                      if v is not None},
    }
    canonical["criterion"] = {k: list(v) if isinstance(v, tuple) else v
                              for k, v in canonical["criterion"].items()}
    return Study(base=base, si=si, n_modes=n_modes, varied=varied, samples=run["samples"],
                 seed=run["seed"], steps=run["steps"], window=run["window"],
                 chunk=run["chunk"], engine=engine, criterion=criterion, canonical=canonical)


def _parse_base(t: dict[str, Any]) -> tuple[dict[str, Any], bool, int]:
    allowed = tuple(_LOOP) + tuple(_SI)
    _keys("base", t, allowed)
    si = any(k in t for k in _SI if k != "temperature")
    if "temperature" in t and not si:
        raise SpecError("base.temperature", t["temperature"], "a physical beam (length, "
                        "width, thickness, E, density, fs, c or Q, impulse) with it: the "
                        "dimensionless loop takes base.kT")
    if "temperature" in t and "kT" in t:
        raise SpecError("base.kT", t["kT"], "one of base.kT and base.temperature (the "
                        "temperature gives kT = k_B*T*l/(EI))")
    n_modes = _integer("base.n_modes", t.get("n_modes", int(DEFAULTS["n_modes"])), 1, MAX_MODES)
    base: dict[str, Any] = {"n_modes": n_modes}
    for name, v in t.items():
        key = f"base.{name}"
        if name == "n_modes":
            continue
        limit = _LOOP.get(name) or _SI.get(name)
        if name in _PER_MODE and isinstance(v, list):
            if len(v) != n_modes or (name == "Q" and not v):
                raise SpecError(key, v, f"one number or a list of n_modes = {n_modes} "
                                "(one per mode)")
            vals = [_number(f"{key}[{k}]", x) for k, x in enumerate(v)]
            if limit is not None:
                for k, x in enumerate(vals):
                    _in_limit(f"{key}[{k}]", name, x, limit)
            base[name] = vals
            continue
        if name in ("x0", "xdot0"):
            raise SpecError(key, v, f"a list of n_modes = {n_modes} numbers")
        if name in _INTEGER:
            if isinstance(v, bool) or not isinstance(v, int):
                raise SpecError(key, v, f"an integer, {limit.describe(name)}")  # type: ignore[union-attr]
            _in_limit(key, name, v, limit)  # type: ignore[arg-type]
            base[name] = v
            continue
        x = _number(key, v)
        _in_limit(key, name, x, limit)  # type: ignore[arg-type]
        base[name] = x
    if "f1" in base and "Ts" in base:
        raise SpecError("base.Ts", base["Ts"], "one of base.f1 and base.Ts (Ts = 2*pi*f1/"
                        "omega_d1)")
    if si:
        for name in _SI_DERIVED:
            if name in base:
                raise SpecError(f"base.{name}", base[name], "no dimensionless "
                                f"{name} with a physical beam (it follows from the SI keys)")
        for name in ("length", "width", "thickness", "E", "density", "fs"):
            if name not in base:
                raise SpecError(f"base.{name}", None, "a value: a physical beam needs length, "
                                "width, thickness, E, density, fs, c or Q, and impulse (or "
                                "force and pulse_duration)")
        if ("c" in base) == ("Q" in base):
            raise SpecError("base.Q", base.get("Q"), "exactly one of base.c and base.Q")
        if "impulse" in base and "force" in base:
            raise SpecError("base.force", base["force"], "one of base.impulse and base.force "
                            "(with base.pulse_duration)")
        if "impulse" not in base and not ("force" in base and "pulse_duration" in base):
            raise SpecError("base.impulse", None, "an impulse in N*s, or force (N) and "
                            "pulse_duration (s)")
    try:
        loop_params(base, si)
    except ValueError as err:
        raise SpecError("base", {k: v for k, v in t.items()}, f"a valid loop: {err}") from None
    return base, si, n_modes


def _nominal(name: str, base: dict[str, Any], si: bool) -> float:
    if name in base:
        return base[name]  # type: ignore[no-any-return]
    if name == "f1" and "Ts" not in base and not si:
        return float(DEFAULTS["f1"])
    if name in DEFAULTS and name not in ("n_modes", "pulse_duration") and not (
            si and name in _SI_DERIVED):
        return float(DEFAULTS[name])
    raise SpecError(f"vary.{name}", None, f"a parameter with a nominal value in [base] "
                    f"(base.{name} is not given and has no default here)")


def _parse_vary(t: dict[str, Any], base: dict[str, Any], si: bool) -> tuple[Varied, ...]:
    names = (tuple(k for k in _SI) + tuple(k for k in _LOOP if k not in _SI_DERIVED)
             if si else tuple(_LOOP))
    names = tuple(n for n in names if n not in _NOT_VARIED)
    out = []
    for name, spec in t.items():
        key = f"vary.{name}"
        if name not in names:
            raise SpecError(key, spec, f"a parameter of this {'SI' if si else 'dimensionless'} "
                            f"study: one of {', '.join(names)} (unknown parameter)")
        spec = _table(key, spec)
        if not si and (name == "Ts" and "Ts" not in base or name == "f1" and "Ts" in base):
            other = "f1" if name == "Ts" else "Ts"
            raise SpecError(key, spec, f"the rate the base gives (vary base.{other}, or give "
                            f"base.{name})")
        nominal = _nominal(name, base, si)
        if isinstance(nominal, list):
            raise SpecError(key, spec, f"a scalar base.{name} (it is given per mode: "
                            f"{nominal!r})")
        if si and name in ("impulse", "force") and name not in base:
            raise SpecError(key, spec, f"a parameter of the base (base.{name} is not given)")
        limit = _LOOP.get(name) or _SI[name]
        out.append(_parse_one(key, name, spec, float(nominal), limit))  # type: ignore[arg-type]
    return tuple(out)


def _parse_one(key: str, name: str, spec: dict[str, Any], nominal: float,
               limit: Limit) -> Varied:
    stream = zlib.crc32(name.encode())
    if "grid" in spec:
        _keys(key, spec, ("grid",))
        g = spec["grid"]
        if not isinstance(g, list) or not g:
            raise SpecError(f"{key}.grid", g, "a non-empty list of values")
        vals = []
        for k, x in enumerate(g):
            kk = f"{key}.grid[{k}]"
            if name in _INTEGER:
                if isinstance(x, bool) or not isinstance(x, int):
                    raise SpecError(kk, x, f"an integer, {limit.describe(name)}")
            xv = _number(kk, x)
            _in_limit(kk, name, int(x) if name in _INTEGER else xv, limit)
            vals.append(xv)
        return Varied(name, "grid", nominal, grid=tuple(vals), stream=stream)
    if name in _INTEGER:
        raise SpecError(key, spec, f"grid = [...] (the integer {name} takes a grid, not a "
                        "distribution)")
    if "dist" not in spec:
        raise SpecError(f"{key}.dist", None, "one of 'normal', 'uniform', 'lognormal' (or a "
                        "grid = [...] instead)")
    dist = spec["dist"]
    if dist not in _DIST_FIELDS:
        raise SpecError(f"{key}.dist", dist, "one of 'normal', 'uniform', 'lognormal'")
    fields = _DIST_FIELDS[dist]
    _keys(key, spec, ("dist", *fields["required"], *fields["optional"]))
    for f in fields["required"]:
        if f not in spec:
            raise SpecError(f"{key}.{f}", None, f"a value (required by dist = {dist!r})")
    relative = _boolean(f"{key}.relative", spec.get("relative", False))
    if relative and nominal == 0.0:
        raise SpecError(f"{key}.relative", True, f"false: the nominal {name} is 0 (a relative "
                        "tolerance of zero is zero)")
    if dist == "uniform":
        has_hw, has_lh = "half_width" in spec, ("low" in spec or "high" in spec)
        if has_hw == has_lh:
            raise SpecError(key, spec, "half_width (with relative) or low and high, one form")
        if has_hw:
            hw = _number(f"{key}.half_width", spec["half_width"])
            if not hw > 0:
                raise SpecError(f"{key}.half_width", spec["half_width"], "half_width > 0")
            hw = hw * abs(nominal) if relative else hw
            low, high = nominal - hw, nominal + hw
        else:
            if relative:
                raise SpecError(f"{key}.relative", True, "relative only with half_width")
            for f in ("low", "high"):
                if f not in spec:
                    raise SpecError(f"{key}.{f}", None, "a value (low and high together)")
            low, high = _number(f"{key}.low", spec["low"]), _number(f"{key}.high", spec["high"])
            if not low < high:
                raise SpecError(f"{key}.high", high, f"high > low = {low!r}")
        v = Varied(name, "uniform", nominal, low=low, high=high, stream=stream)
        fields = ("half_width", "half_width") if has_hw else ("low", "high")
    else:
        sd = _number(f"{key}.sd", spec["sd"])
        if not sd > 0:
            raise SpecError(f"{key}.sd", spec["sd"], "sd > 0 (a standard deviation)")
        if dist == "lognormal" and not nominal > 0:
            raise SpecError(key, spec, f"a positive nominal {name} for a lognormal (it is "
                            f"{nominal!r})")
        scale = sd * abs(nominal) if relative else sd
        trunc = None
        if "truncate" in spec:
            lo, hi = _pair(f"{key}.truncate", spec["truncate"])
            if not lo <= nominal <= hi:
                raise SpecError(f"{key}.truncate", spec["truncate"], f"bounds around the "
                                f"nominal {name} = {nominal!r} (lo <= nominal <= hi)")
            mass = _mass(dist, nominal, scale, lo, hi)
            if mass < MIN_TRUNCATED_MASS:
                raise SpecError(f"{key}.truncate", spec["truncate"], "bounds keeping at least "
                                f"{MIN_TRUNCATED_MASS:g} of the probability (they keep "
                                f"{mass:.3g})")
            trunc = (lo, hi)
        v = Varied(name, dist, nominal, scale=scale, truncate=trunc, stream=stream)
        fields = ("truncate", "truncate")
    _check_support(key, v, limit, fields, spec)
    return v


def _mass(dist: str, nominal: float, scale: float, lo: float, hi: float) -> float:
    """Probability a normal (or lognormal: of ln) distribution keeps within [lo, hi]."""
    def cdf(x: float) -> float:
        if dist == "lognormal":
            if x <= 0:
                return 0.0
            x = math.log(x / nominal) / scale
        else:
            x = (x - nominal) / scale
        return 0.5 * (1.0 + math.erf(x / math.sqrt(2.0)))
    return cdf(hi) - cdf(lo)


def _check_support(key: str, v: Varied, limit: Limit, fields: tuple[str, str],
                   spec: Mapping[str, Any]) -> None:
    """Every value the distribution can draw lies within the parameter's limit.

    ``fields`` names the spec field that sets the lower and the upper end; an error
    shows that field's value as the spec gives it (e.g. ``half_width = 0.5``), the end it
    leads to in the text.
    """
    lo, hi = v.support()
    if v.kind == "lognormal" and v.truncate is None:
        lo = -math.inf  # approaches 0, never reaches it: checked in sds of ln below
    allowed = limit.describe(v.name)
    for end, x in (("lower", lo), ("upper", hi)):
        if math.isfinite(x):
            try:
                limit.check(v.name, x)
            except ValueError:
                what = fields[0 if end == "lower" else 1]
                raise SpecError(f"{key}.{what}", spec.get(what, x), f"a distribution "
                                f"within {allowed} (its {end} end {x!r} is outside)") from None
            continue
        # an unbounded end (normal, lognormal's upper): the limit must be SAFE_SDS away
        bound = limit.lo if end == "lower" else limit.hi
        if bound is None:
            continue
        dist = (abs(v.nominal - bound) / v.scale if v.kind == "normal"
                else abs(math.log(bound / v.nominal)) / v.scale if bound > 0 else math.inf)
        if dist < SAFE_SDS:
            raise SpecError(f"{key}.truncate", None, f"a truncation: the {v.kind} "
                            f"distribution reaches beyond {allowed} ({dist:.3g} sd from "
                            f"the nominal, fewer than {SAFE_SDS:g})")


def _parse_engine(t: dict[str, Any]) -> Engine:
    _keys("engine", t, _ENGINE_KEYS)
    kind = t.get("kind", "map")
    if kind not in ("map", "fmu"):
        raise SpecError("engine.kind", kind, "'map' (the batch map) or 'fmu' (FMU "
                        "co-simulation per sample)")
    if kind == "map":
        for name in ("backend", "fmi", "clocks"):
            if name in t:
                raise SpecError(f"engine.{name}", t[name], "no FMU option with kind = 'map' "
                                "(backend, fmi, clocks are options of kind = 'fmu')")
        return Engine("map")
    backend = t.get("backend", "native")
    if backend not in ("native", "pythonfmu"):
        raise SpecError("engine.backend", backend, "'native' (C) or 'pythonfmu'")
    fmi = t.get("fmi", 2)
    if isinstance(fmi, bool) or fmi not in (2, 3):
        raise SpecError("engine.fmi", fmi, "2 or 3")
    clocks = _boolean("engine.clocks", t.get("clocks", False))
    if fmi == 3 and backend == "pythonfmu":
        raise SpecError("engine.backend", backend, "'native' with fmi = 3 (FMI 3.0 FMUs are "
                        "native only)")
    if clocks and fmi != 3:
        raise SpecError("engine.clocks", clocks, "false with fmi = 2 (clocks are an FMI 3.0 "
                        "feature)")
    return Engine("fmu", backend, fmi, clocks)


def _check_engine_noise(engine: Engine, base: dict[str, Any],
                        varied: tuple[Varied, ...]) -> None:
    """What the FMUs do not take is refused with kind = 'fmu', never dropped: seeds above
    2³¹ − 1 (their 32-bit Integer, docs/design.md §2) and F₀ = 0."""
    if engine.kind != "fmu":
        return
    if base.get("seed", 0) > FMU_SEED_MAX:
        raise SpecError("base.seed", base["seed"], f"0 <= seed <= {FMU_SEED_MAX} with "
                        "engine.kind = 'fmu' (the FMUs' seed is a 32-bit Integer)")
    if base.get("F0", 1.0) == 0.0 or any(v.name == "F0" and v.support()[0] <= 0.0
                                         for v in varied):
        raise SpecError("base.F0", base.get("F0"), "F0 > 0 with engine.kind = 'fmu' (the "
                        "open loop F0 = 0 is the map's)")


def _parse_run(t: dict[str, Any], varied: tuple[Varied, ...], engine: Engine) -> dict[str, int]:
    _keys("run", t, _RUN_KEYS)
    n_grid = math.prod(len(v.grid) for v in varied if v.kind == "grid")
    if "samples" not in t:
        raise SpecError("run.samples", None, "a sample count (required; per grid point)")
    samples = _integer("run.samples", t["samples"], 1, MAX_SAMPLES // n_grid)
    seed = _integer("run.seed", t.get("seed", 0), 0, 2**64 - 1)
    if "steps" not in t:
        raise SpecError("run.steps", None, "the run length in samples N (required)")
    steps = _integer("run.steps", t["steps"], 1, MAX_STEPS)
    window = _integer("run.window", t.get("window", max(1, (steps + 1) // 4)), 1, steps + 1)
    chunk = _integer("run.chunk", t.get("chunk", _DEFAULT_CHUNK[engine.kind]), 1, MAX_CHUNK)
    return {"samples": samples, "seed": seed, "steps": steps, "window": window, "chunk": chunk}


def _parse_criterion(t: dict[str, Any], n_modes: int, si: bool) -> Criterion:
    _keys("criterion", t, _CRITERION_KEYS)
    state = t.get("state", "oscillating")
    if state not in STATES:
        raise SpecError("criterion.state", state, "one of " + ", ".join(map(repr, STATES)))
    mode = None
    if "mode" in t:
        mode = _integer("criterion.mode", t["mode"], 1, n_modes)
        if state != "oscillating":
            raise SpecError("criterion.mode", mode, f"no intended mode with state = {state!r} "
                            "(a dominant mode exists only while the loop oscillates)")
    bands = {}
    for name in ("amplitude", "amplitude_m"):
        if name not in t:
            continue
        key = f"criterion.{name}"
        if name == "amplitude_m" and not si:
            raise SpecError(key, t[name], "criterion.amplitude (dimensionless) in a "
                            "dimensionless study (amplitude_m needs an SI beam)")
        if mode is None:
            raise SpecError(key, t[name], "a band together with criterion.mode (the mode "
                            "whose amplitude it bounds)")
        lo, hi = _pair(key, t[name])
        if lo < 0:
            raise SpecError(key, t[name], "0 <= lo < hi (an amplitude is half a peak-to-peak)")
        bands[name] = (lo, hi)
    if len(bands) == 2:
        raise SpecError("criterion.amplitude_m", t["amplitude_m"], "one of criterion.amplitude "
                        "and criterion.amplitude_m")
    return Criterion(state, mode, bands.get("amplitude"), bands.get("amplitude_m"))
