"""One default everywhere, and the same limits in Python and Modelica.

Every default of the loop is written once, in :data:`pdo_fmu.core.limits.DEFAULTS`
(with ``default_Ts``, ``default_x0``, ``default_xdot0``); this module checks that
each place a user meets a default says the same, parameter by parameter:

(a) :class:`pdo_fmu.physics.params.PDOParams` with no arguments,
(b) the CLI: ``pdo-fmu map`` with no options (its parser, its ``_params`` and the
    "(default …)" of its help texts),
(c) the pythonfmu FMUs' modelDescription start values,
(d) the native FMUs' modelDescription start values (and, for both builds, the
    values an FMU holds after an initialisation in which nothing was set),
(e) the Modelica package (the parameter declarations of models/PDO/ModalBeam.mo
    and PulseController.mo, read as text and, as a second reading, by rumoca).

The Modelica asserts' bounds are compared with :data:`pdo_fmu.core.limits.LIMITS`,
and the two derived numbers (the default Ts and the damping limit 2Ω₁²) with an
independent computation of Ω₁ (scipy's brentq on cos Ω cosh Ω = −1, eq. (5)).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from pdo_fmu.core.limits import DEFAULTS, LIMITS, default_Ts, default_x0, default_xdot0
from pdo_fmu.physics.params import PDOParams

MODELS = Path(__file__).resolve().parents[2] / "models"
COMPONENTS = {"ModalBeam": MODELS / "PDO" / "ModalBeam.mo",
              "PulseController": MODELS / "PDO" / "PulseController.mo"}
#: the read-out block (its own parameters: gate, estimator; Ts as the controller's)
COUNTER = {"FrequencyCounter": MODELS / "PDO" / "FrequencyCounter.mo"}
ALL_COMPONENTS = {**COMPONENTS, **COUNTER}
M = int(DEFAULTS["n_modes"])
#: Modelica name → name in DEFAULTS / LIMITS / PDOParams
MO_NAME = {"M": "n_modes"}
#: parameters every source must state (f1 exists only where f1 is an input)
#: the noise (docs/model.md §11): PDOParams, the CLI and the FMUs; not the Modelica blocks,
#: which have no noise (docs/model.md §11.4: Modelica's Integer is 32-bit, SplitMix64 needs 64)
NOISE_PARAMETERS = ("kT", "comparator_noise", "pulse_noise", "seed")
PARAMETERS = ("n_modes", "gamma", "f1", "Ts", "L", "sigma", "F0", "xi_s", "xi_a", "x0",
              "xdot0", "b_pre", "pulse_width", "offset", *NOISE_PARAMETERS)


# ----------------------------------------------------------- independent numbers
def omega_1() -> float:
    """Ω₁, the first root of cos Ω cosh Ω = −1 (eq. (5)), by brentq (not pdo_fmu.core)."""
    return brentq(lambda w: math.cos(w) * math.cosh(w) + 1.0, 1.5, 2.2, xtol=1e-16,
                  rtol=4 * np.finfo(float).eps)


def test_the_derived_defaults_follow_from_an_independent_root():
    w2 = omega_1() ** 2
    assert w2 == pytest.approx(3.5160152, abs=1e-7)  # Ω₁ = 1.8751040687 (tables)
    gamma = float(DEFAULTS["gamma"])
    wd1 = w2 * math.sqrt(1.0 - (gamma / (2.0 * w2)) ** 2)  # ω_d,1 = Ω₁²√(1 − ρ₁²), eq. (14)
    assert default_Ts() == pytest.approx(2.0 * math.pi * float(DEFAULTS["f1"]) / wd1,
                                         rel=1e-14)
    assert LIMITS["gamma"].hi == pytest.approx(2.0 * w2, rel=1e-14)


def expected() -> dict[str, object]:
    """What every source must say: DEFAULTS, Ts from f1, x0/xdot0 for M modes."""
    out: dict[str, object] = {k: DEFAULTS[k] for k in PARAMETERS if k in DEFAULTS}
    out["Ts"] = default_Ts()
    out["x0"] = tuple(default_x0(M))
    out["xdot0"] = tuple(default_xdot0(M))
    out["pulse_duration"] = DEFAULTS["pulse_duration"]  # the FMUs' δ·Ts
    return out


def one_for_every_mode(values: tuple) -> object:
    """A per-mode gamma whose M elements are one value: that value (as PDOParams states it);
    else the tuple (which then differs from the scalar default)."""
    return values[0] if len(set(values)) == 1 and len(values) == M else values


def compare(source: str, values: dict[str, object], required=PARAMETERS) -> list[str]:
    """Mismatches of one source against :func:`expected`, one readable line each."""
    want = expected()
    lines = []
    for name in required:
        if name not in values:
            lines.append(f"{name}: {source} does not state it (DEFAULTS: {want[name]!r})")
        elif values[name] != want[name]:
            lines.append(f"{name}: {source} has {values[name]!r}, DEFAULTS has {want[name]!r}")
    return lines


# --------------------------------------------------------------------- sources
def from_params() -> dict[str, object]:
    p = PDOParams()
    return {k: tuple(getattr(p, k)) if k in ("x0", "xdot0") else getattr(p, k)
            for k in PARAMETERS}


def _map_parser():
    import argparse

    from pdo_fmu.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return parser, sub.choices["map"]


def from_cli() -> dict[str, object]:
    from pdo_fmu.cli.options import loop_params

    parser, _ = _map_parser()
    p = loop_params(parser.parse_args(["map"]))
    return {k: tuple(getattr(p, k)) if k in ("x0", "xdot0") else getattr(p, k)
            for k in PARAMETERS}


#: CLI option dest → parameter, for the "(default …)" of the help texts
CLI_DEST = {"modes": "n_modes", "f1": "f1", "gamma": "gamma", "L": "L", "sigma": "sigma",
            "F0": "F0", "xi_s": "xi_s", "xi_a": "xi_a", "b_pre": "b_pre", "Ts": "Ts",
            "offset": "offset", "pulse_width": "pulse_width", "kT": "kT",
            "comparator_noise": "comparator_noise", "pulse_noise": "pulse_noise",
            "seed": "seed"}


def from_cli_help() -> dict[str, object]:
    """The defaults the help texts announce, where they announce one."""
    _, sub = _map_parser()
    formatter = sub._get_formatter()
    out: dict[str, object] = {}
    for action in sub._actions:
        name = CLI_DEST.get(action.dest)
        text = formatter._expand_help(action) if action.help else ""  # %(default)s filled in
        found = re.search(r"\(default ([^)]+)\)", text)
        if name and found:
            text = found.group(1).strip()
            out[name] = int(text) if re.fullmatch(r"[+-]?\d+", text) else float(text)
    return out


def from_model_description(beam: Path, controller: Path) -> dict[str, object]:
    """Start values of the parameters of the two modelDescriptions (fmpy)."""
    from fmpy import read_model_description

    starts: dict[str, object] = {}
    for path in (beam, controller):
        for v in read_model_description(str(path)).modelVariables:
            if v.causality == "parameter":
                starts[v.name] = int(v.start) if v.type == "Integer" else float(v.start)
    out: dict[str, object] = {}
    for name in ("x0", "xdot0", "gamma"):
        keys = sorted((k for k in starts if k.startswith(name + "[")),
                      key=lambda k: int(k[len(name) + 1:-1]))
        out[name] = tuple(starts.pop(k) for k in keys)
    out["gamma"] = one_for_every_mode(out["gamma"])  # type: ignore[arg-type]
    out["n_modes"] = len(out["x0"])  # a build-time constant: the number of modes built
    out.update(starts)
    return out


@pytest.fixture(scope="module")
def python_md(tmp_path_factory):
    from pdo_fmu.fmi.build_pythonfmu import build_fmus

    built = build_fmus(tmp_path_factory.mktemp("defaults_py"))  # the build's default M
    return from_model_description(built.beam, built.controller)


@pytest.fixture(scope="module")
def native_md(tmp_path_factory):
    from pdo_fmu.fmi.build_native import build_native_fmus

    built = build_native_fmus(tmp_path_factory.mktemp("defaults_native"))
    return from_model_description(built.beam, built.controller)


# --------------------------------------------------------------- Modelica text
_DECL = re.compile(
    r"^\s*(?P<final>final\s+)?parameter\s+(?P<type>Integer|Real)\s+(?P<name>\w+)(?:\[(?P<dims>[^\]]*)\])?\s*"
    r"(?:\((?P<attrs>[^()]*)\))?\s*=\s*(?P<value>[^\"]*?)\s*\"", flags=re.M | re.S)


def declarations(component: str, final: bool = False) -> dict[str, dict[str, str]]:
    """Every non-final parameter declaration of a component: type, attrs, value text
    (with ``final``: the final ones too, e.g. the derived pulse_width = pulse_duration/Ts)."""
    text = ALL_COMPONENTS[component].read_text().split("\nequation", 1)[0]
    return {d["name"]: d.groupdict() for d in _DECL.finditer(text) if final or not d["final"]}


def attribute(attrs: str | None, key: str) -> str | None:
    found = re.search(rf"(?:each\s+)?\b{key}\s*=\s*(\"[^\"]*\"|[^,]+)", attrs or "")
    return found.group(1).strip() if found else None


def evaluate(expr: str, n_modes: int) -> object:
    """A declaration's value: a number, or cat/zeros/fill array literal for M modes."""
    if re.fullmatch(r"[+-]?\d+", expr):
        return int(expr)
    if re.fullmatch(r"[+-]?[\d.]+(?:[eE][+-]?\d+)?", expr):
        return float(expr)
    allowed = {"cat": lambda _dim, *parts: tuple(x for part in parts for x in part),
               "zeros": lambda n: (0.0,) * n, "fill": lambda v, n: (float(v),) * n,
               "M": n_modes}
    py = expr.replace("{", "(").replace("}", ",)")
    assert re.fullmatch(r"[\w\s().,+\-*]*", py), f"unexpected Modelica expression {expr!r}"
    return tuple(float(x) for x in eval(py, {"__builtins__": {}}, allowed))


def from_modelica() -> dict[str, object]:
    out: dict[str, object] = {}
    for component in COMPONENTS:
        for name, decl in declarations(component).items():
            key = MO_NAME.get(name, name)
            value = evaluate(decl["value"], M)
            if key == "gamma":
                value = one_for_every_mode(value)  # type: ignore[arg-type]
            if key in out and out[key] != value:
                raise AssertionError(f"{name}: {component} has {value!r}, the other "
                                     f"component {out[key]!r}")
            out[key] = value
    return out


# ------------------------------------------------------------- the comparisons
def test_pdo_params_defaults():
    assert not (bad := compare("PDOParams()", from_params())), "\n".join(bad)


def test_cli_defaults():
    assert not (bad := compare("pdo-fmu map", from_cli())), "\n".join(bad)


def test_cli_help_announces_the_defaults():
    announced = from_cli_help()
    assert {"n_modes", "f1", "gamma", "F0"} <= set(announced), announced
    bad = compare("pdo-fmu map --help", announced, required=tuple(announced))
    assert not bad, "\n".join(bad)


#: the FMUs take Ts, and the pulse width as the beam's pulse_duration δ·Ts
FMU_PARAMETERS = tuple(k for k in PARAMETERS if k not in ("f1", "pulse_width")) + (
    "pulse_duration",)


def test_pythonfmu_model_description_starts(python_md):
    bad = compare("pythonfmu modelDescription", python_md, FMU_PARAMETERS)
    assert not bad, "\n".join(bad)
    assert set(python_md) == set(FMU_PARAMETERS), "parameters other than the loop's"


def test_native_model_description_starts(native_md):
    bad = compare("native modelDescription", native_md, FMU_PARAMETERS)
    assert not bad, "\n".join(bad)
    assert set(native_md) == set(FMU_PARAMETERS), "parameters other than the loop's"


def runtime_parameters(beam: str, controller: str) -> dict[str, object]:
    """The parameter values of both FMUs initialised with nothing set (child process)."""
    from pdo_fmu.fmi.instance import LoadedFMU

    values: dict[str, object] = {}
    # both alive at once, as in the master (a pythonfmu FMU instantiated after the
    # other one was freed and its files removed cannot import its bundled core)
    with LoadedFMU(beam) as fmu_b, LoadedFMU(controller) as fmu_c:
        for fmu in (fmu_b, fmu_c):
            fmu.initialize({})
            for v in fmu.md.modelVariables:
                if v.causality in ("parameter", "calculatedParameter"):
                    get = fmu.fmu.getInteger if v.type == "Integer" else fmu.fmu.getReal
                    values[v.name] = get([v.valueReference])[0]
    out: dict[str, object] = {}
    for name in ("x0", "xdot0", "gamma"):
        keys = sorted((k for k in values if k.startswith(name + "[")),
                      key=lambda k: int(k[len(name) + 1:-1]))
        out[name] = tuple(values.pop(k) for k in keys)
    out["gamma"] = one_for_every_mode(out["gamma"])  # type: ignore[arg-type]
    out.update(values)
    return out


def test_fmus_run_with_their_defaults(fmu_dirs):
    """What an FMU holds when the importer sets nothing: the defaults, not only the starts."""
    from tests.harness.isolated import run_isolated

    built = fmu_dirs(M)
    values = run_isolated(f"{__name__}:runtime_parameters", str(built.beam),
                          str(built.controller))
    bad = compare("FMU parameters after an initialisation with nothing set", values,
                  FMU_PARAMETERS)
    assert not bad, "\n".join(bad)


#: the Modelica blocks: the FMUs' parameters without the noise (docs/model.md §11.4)
MODELICA_PARAMETERS = tuple(k for k in FMU_PARAMETERS if k not in NOISE_PARAMETERS)


def test_modelica_defaults():
    values = from_modelica()
    bad = compare("Modelica (models/PDO)", values, MODELICA_PARAMETERS)
    assert not bad, "\n".join(bad)
    assert set(values) == set(MODELICA_PARAMETERS), "parameters other than the loop's"


def test_every_source_agrees_with_every_other(python_md, native_md):
    sources = {"PDOParams": from_params(), "CLI": from_cli(), "pythonfmu": python_md,
               "native": native_md, "Modelica": from_modelica()}
    bad = []
    for name in PARAMETERS:
        stated = {src: v[name] for src, v in sources.items() if name in v}
        if len({repr(v) for v in stated.values()}) > 1:
            bad.append(f"{name}: " + ", ".join(f"{s} = {v!r}" for s, v in stated.items()))
    assert not bad, "defaults differ between sources:\n" + "\n".join(bad)


def _rumoca_parameters(component: str):
    rumoca = pytest.importorskip("rumoca")
    model = rumoca.Session(roots=[str(MODELS)]).load(str(COMPONENTS[component]),
                                                      model=f"PDO.{component}")
    return model.parameters


@pytest.mark.parametrize("component", COMPONENTS)
def test_rumoca_reads_the_same_defaults_and_min_max(component):
    """A second reading of the declarations: rumoca's ParameterInfo (scalars)."""
    params = _rumoca_parameters(component)
    want = expected()
    for name, decl in declarations(component).items():
        info = params[name]
        if not decl["dims"]:
            assert info.value == want[MO_NAME.get(name, name)], (component, name, info.value)
        for key in ("min", "max"):
            text = attribute(decl["attrs"], key)
            assert getattr(info, key) == (None if text is None else float(text)), \
                (component, name, key)


def test_modelica_x0_defaults_for_three_modes():
    """x0 = (1e-3, 0, 0), xdot0 = 0 for M = 3: evaluated by rumoca at τ = 0."""
    rumoca = pytest.importorskip("rumoca")
    source = ('model ThreeModes "the beam with its defaults, M = 3"\n'
              "  PDO.ModalBeam beam(M = 3);\nequation\n  beam.impulse = 0;\nend ThreeModes;\n")
    model = rumoca.Session(roots=[str(MODELS)]).loads(source, model="ThreeModes")
    data = model.simulate(t=(0.0, 0.01), dt=0.01).to_dict()["data"]
    x0 = tuple(float(np.asarray(data[f"beam.x[{k}]"])[0]) for k in (1, 2, 3))
    xdot0 = tuple(float(np.asarray(data[f"beam.xdot[{k}]"])[0]) for k in (1, 2, 3))
    assert x0 == tuple(default_x0(3)) == evaluate(declarations("ModalBeam")["x0"]["value"], 3)
    assert xdot0 == tuple(default_xdot0(3))


# ------------------------------------------------------------- Modelica limits
_RANGE = re.compile(r"(?P<var>\w+)(?:\[i\])?\s*(?P<lop>>=|>)\s*(?P<lo>[^\s]+)\s+and\s+"
                    r"(?P=var)(?:\[i\])?\s*(?P<hop><=|<)\s*(?P<hi>[^\s]+)")


def bound(text: str) -> float:
    """An assert bound: a number, or 2*Omega[1]^2 with the independent Ω₁."""
    if text == "2*Omega[1]^2":
        return 2.0 * omega_1() ** 2
    return float(text)


def asserted_limits(component: str) -> dict[str, dict[str, object]]:
    """The limit each assert of a component expresses, by DEFAULTS/LIMITS name."""
    text = ALL_COMPONENTS[component].read_text()
    out: dict[str, dict[str, object]] = {}
    for cond, message in re.findall(r"\bassert\(\s*([^\"]*?),\s*\"([^\"]*)\"", text, re.S):
        cond = " ".join(cond.split())
        if " or " in cond or re.fullmatch(r"\w+ == [+-]?\d+", cond):  # choices (one or more)
            terms = [re.fullmatch(r"(\w+) == ([+-]?\d+)", t.strip()) for t in cond.split(" or ")]
            assert all(terms) and len({t[1] for t in terms}) == 1, cond
            name = terms[0][1]
            limit = dict(choices=tuple(sorted(int(t[2]) for t in terms)))
        else:
            rng = _RANGE.fullmatch(cond)
            assert rng, f"{component}: assert({cond}, ...) is not lo <op> x <op> hi"
            name = rng["var"]
            limit = dict(lo=bound(rng["lo"]), hi=bound(rng["hi"]), lo_open=rng["lop"] == ">",
                         hi_open=rng["hop"] == "<")
        assert message.startswith((f"{name} = ", f"{name}[")), (cond, message)
        out[MO_NAME.get(name, name)] = limit | {"modelica": name}
    return out


def test_modelica_asserts_cover_every_limit():
    covered = {key for component in ALL_COMPONENTS for key in asserted_limits(component)}
    assert covered == set(LIMITS), (f"missing: {sorted(set(LIMITS) - covered)}, "
                                    f"not in LIMITS: {sorted(covered - set(LIMITS))}")


@pytest.mark.parametrize("component", ALL_COMPONENTS)
def test_modelica_assert_bounds_equal_limits(component):
    decls = declarations(component, final=True)
    bad = []
    for key, got in asserted_limits(component).items():
        lim = LIMITS[key]
        name = got["modelica"]
        if lim.choices is not None:
            if got.get("choices") != tuple(sorted(lim.choices)):
                bad.append(f"{name}: Modelica allows {got.get('choices')}, LIMITS {lim.choices}")
            lo, hi = min(lim.choices), max(lim.choices)
        else:
            for field in ("lo", "hi", "lo_open", "hi_open"):
                want, have = getattr(lim, field), got.get(field)
                ok = (have == pytest.approx(want, rel=1e-14)) if field in ("lo", "hi") \
                    else have == want
                if not ok:
                    bad.append(f"{name}: Modelica {field} = {have!r}, LIMITS {field} = {want!r}")
            lo, hi = lim.lo, lim.hi
        # the type: Integer exactly where LIMITS is an integer range or a set of choices
        integer = lim.integer or lim.choices is not None
        if (decls[name]["type"] == "Integer") != integer:
            bad.append(f"{name}: declared {decls[name]['type']}, LIMITS integer = {integer}")
        # min/max attributes where they express the bound (not the symbolic 2*Omega_1^2)
        for attr, want in (("min", lo), ("max", hi)):
            text = attribute(decls[name]["attrs"], attr)
            if text is None and not (name == "gamma" and attr == "max"):
                bad.append(f"{name}: no {attr} attribute (LIMITS: {want!r})")
            elif text is not None and float(text) != want:
                bad.append(f"{name}: {attr} = {text}, LIMITS: {want!r}")
        if decls[name]["type"] == "Real" and attribute(decls[name]["attrs"], "unit") != '"1"':
            bad.append(f"{name}: Real without unit = \"1\"")
    assert not bad, f"{component}:\n" + "\n".join(bad)


def test_the_counter_block_has_the_counters_defaults():
    """models/PDO/FrequencyCounter.mo: Ts, gate and estimator default as the FMU's table."""
    from pdo_fmu.core.interface import parameter_starts

    values = {name: evaluate(decl["value"], M)
              for name, decl in declarations("FrequencyCounter").items()}
    assert values == parameter_starts("FrequencyCounter")
    assert values == {"Ts": default_Ts(), "gate": DEFAULTS["gate"],
                      "estimator": DEFAULTS["estimator"]}
