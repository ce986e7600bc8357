"""The native FMUs against an adversarial importer (issue #10, native side): numbers out of
range, tampered and foreign FMU states, odd resource URIs and names, memory under many
loops, the defaults in fmpy's simulate_fmu.

Every case that loads an FMU runs in its own child process (tests/isolated.py) and asserts
the documented answer (status and message), not only that nothing crashed. Expected texts
come from the FMI 2.0 standard and from pdo_fmu.core.limits; the state layout is the one
documented in pdo_fmu/fmi/native/fmi2_glue.c, with its checksum and GUID hash (FNV-1a,
64 bit) computed here independently.
"""

import math
import struct
import urllib.parse
import zipfile
from pathlib import Path

import pytest

from pdo_fmu.core.interface import expand
from pdo_fmu.core.limits import F0_MAX, MAX_DELAY, TS_MAX, default_Ts
from pdo_fmu.core.modes import cantilever_roots
from tests.harness.isolated import run_isolated

ERROR, DISCARD = 3, 2
HEADER = struct.Struct("<IIQQQ16sII")  # magic, format, size, checksum, GUID hash, model, counts


def _path(native_fmus, which, m=2):
    built = native_fmus(m)
    return str(built.beam if which == "beam" else built.controller)


def _unpack(path, folder: Path):
    from fmpy import read_model_description

    folder.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path) as z:
        z.extractall(folder)
    md = read_model_description(path)
    return str(folder), md.coSimulation.modelIdentifier, md.guid


def fnv1a(data: bytes) -> int:
    h = 14695981039346656037
    for byte in data:
        h = ((h ^ byte) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


# ------------------------------------------------------------- numbers out of range
# |impulse| <= 1e100 (= F0_MAX, the largest pulse the controller sends) and 0 < h <= 1e6
# (= TS_MAX, the longest sampling period): both written from pdo_fmu.core.limits.
IMPULSE_TEXT = f"allowed {-F0_MAX:g} <= impulse <= {F0_MAX:g}"
STEP_TEXT = f"is invalid: allowed 0 < h <= {TS_MAX:g}"


@pytest.mark.parametrize("value", [1e308, 1e154, -1e101, 1.7976931348623157e308])
def test_an_impulse_beyond_the_bound_is_refused_at_the_set_and_changes_nothing(native_fmus,
                                                                                value):
    r = run_isolated("tests.cases.native_cases:number_cases", _path(native_fmus, "beam"),
                     {"impulse": value}, [0.1])
    label, status, lines, before, after = r["log"][0]
    assert status == ERROR, r["log"]
    assert any(f"impulse = {value!r} is invalid: {IMPULSE_TEXT}" in line
               and "set at t = 0.0, after step 0" in line for line in lines), lines
    assert after == before  # the impulse kept its value, nothing else moved
    assert r["log"][1][1] == ERROR  # the step after the error is refused, not computed
    assert all(math.isfinite(v) for v in r["log"][1][4].values())


@pytest.mark.parametrize("h", [1.7e308, 1e6 * (1 + 1e-15), math.inf])
def test_a_step_beyond_step_max_is_discarded_naming_the_step_and_changes_nothing(native_fmus,
                                                                                 h):
    r = run_isolated("tests.cases.native_cases:number_cases", _path(native_fmus, "beam"),
                     {"impulse": 1.0}, [0.5, h])
    assert [entry[1] for entry in r["log"]] == [None, None, DISCARD], r["log"]
    _, _, lines, before, after = r["log"][2]
    assert any(f"communication step size h = {h!r} {STEP_TEXT}" in line
               and "step 2 from t = 0.5 refused, the state is unchanged" in line
               for line in lines), lines
    assert after == before
    # what fmpy's simulate_fmu asks after a discard: the slave ends, at the last good time
    assert r["after"] == {"terminated": True, "last_time": 0.5}


def test_the_largest_impulse_and_step_are_accepted_and_stay_finite(native_fmus):
    r = run_isolated("tests.cases.native_cases:number_cases", _path(native_fmus, "beam"),
                     {"impulse": F0_MAX}, [TS_MAX, 1e-300, 1.0, TS_MAX])
    assert [entry[1] for entry in r["log"]] == [None] * 5, r["log"]
    for *_, after in r["log"]:
        assert all(math.isfinite(v) for v in after.values()), after


def test_controller_with_the_largest_finite_input_stays_finite(native_fmus):
    ts = default_Ts()
    r = run_isolated("tests.cases.native_cases:number_cases", _path(native_fmus, "ctrl"),
                     {"y": 1.7976931348623157e308}, [ts, ts / 2, ts / 2, 1.7e308])
    statuses = [entry[1] for entry in r["log"]]
    assert statuses == [None, None, None, None, DISCARD], r["log"]
    assert all(math.isfinite(v) for v in r["log"][3][4].values())
    assert any(STEP_TEXT in line for line in r["log"][4][2]), r["log"][4][2]


# extreme but allowed starts: |x0|, |xdot0| <= 1e150, gamma up to its open bound, kicks of
# 1e100, steps from 1e-300 to 1e6 -- every call is either fine with finite outputs, or
# refused with a message and nothing changed (initialisation, set or step)
EXTREMES = [
    ({"x0[1]": 1e150, "xdot0[2]": -1e150}, [1e-3, 1.0, 1e6]),
    ({"gamma[1]": 0.0, "gamma[2]": 0.0, "x0[2]": 1e150, "xdot0[1]": 1e150},
     [1e6, 1e6, 1e-300]),
    ({"gamma[1]": 2 * float(cantilever_roots(1)[0]) ** 2 * (1 - 1e-15),
      "gamma[2]": 2 * float(cantilever_roots(1)[0]) ** 2 * (1 - 1e-15), "x0[1]": -1e150},
     [1e6, 3.0, 1e-9]),
]


@pytest.mark.parametrize("k", range(len(EXTREMES)))
def test_finite_inputs_keep_finite_outputs_or_are_refused(native_fmus, k):
    params, steps = EXTREMES[k]
    r = run_isolated("tests.cases.native_cases:number_cases", _path(native_fmus, "beam"),
                     {"impulse": -F0_MAX}, steps, params)
    assert r["init"] is None, r
    for label, status, lines, before, after in r["log"]:
        if status is None:
            assert all(math.isfinite(v) for v in after.values()), (label, after)
        else:
            assert status in (ERROR, DISCARD) and lines and after == before, (label, lines)


def test_an_initial_state_without_finite_energy_is_refused_at_initialisation(native_fmus):
    # M = 40: Omega_40^2 = 1.54e4, so with x0[40] = 1e150 (allowed: |x0| <= 1e150) the
    # potential term (Omega_40^2 x0)^2 of the energy overflows; with 5e149 it does not
    w = float(cantilever_roots(40)[39])
    assert math.isinf((w * w * 1e150) * (w * w * 1e150))
    assert math.isfinite((w * w * 5e149) * (w * w * 5e149))
    path = _path(native_fmus, "beam", 40)
    r = run_isolated("tests.cases.native_cases:number_cases", path, {}, [0.1], {"x0[40]": 1e150})
    assert r["init"] == ERROR
    assert any("initialisation refused: the modal state has no finite energy (energy = inf"
               in line for line in r["messages"]), r["messages"]
    ok = run_isolated("tests.cases.native_cases:number_cases", path, {}, [0.1], {"x0[40]": 5e149})
    assert ok["init"] is None and ok["log"][0][1] is None
    assert all(math.isfinite(v) for v in ok["log"][0][4].values())


# ------------------------------------------------------------------- FMU state bytes
def _layout(model, m=2):
    params = [v.name for v in expand(model, m) if v.row.causality == "parameter"]
    if model == "ModalBeam":
        values = (["impulse"] + [f"x[{i}]" for i in range(1, m + 1)]
                  + [f"xdot[{i}]" for i in range(1, m + 1)]
                  + ["energy_injected", "energy_dissipated", "pulse_force", "pulse_left"])
    else:
        values = ["y", "head", "n", "phase"] + [f"delay[{k}]" for k in range(MAX_DELAY + 1)]
    return ["lifecycle", "built", "time", "steps"] + params + values


@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_state_bytes_are_a_header_and_values_only(native_fmus, which):
    model = "ModalBeam" if which == "beam" else "PulseController"
    name = "instance-name-QZX-7"
    blob, guid = run_isolated("tests.cases.native_cases:state_of",
                              _path(native_fmus, which), 5, name)
    fields = _layout(model)
    assert len(blob) == HEADER.size + 8 * len(fields)
    magic, fmt, size, checksum, guid_hash, model_name, n_par, n_values = HEADER.unpack_from(blob)
    assert (magic, fmt, size) == (int.from_bytes(b"PDOS", "little"), 2, len(blob))
    assert checksum == fnv1a(blob[HEADER.size:])
    assert guid_hash == fnv1a(guid.encode())
    assert model_name.rstrip(b"\0") == model.encode()
    assert n_par + n_values + 4 == len(fields)
    assert name.encode() not in blob and guid.encode() not in blob
    values = dict(zip(fields, struct.unpack_from(f"<{len(fields)}d", blob, HEADER.size),
                      strict=True))
    # values only: no pointer (a user-space address read as a double is subnormal)
    assert all(v == 0.0 or abs(v) >= 2.2250738585072014e-308 for v in values.values())
    assert values["lifecycle"] == 8 and values["built"] == 1 and values["steps"] == 5
    if which == "ctrl":  # 5 steps of Ts/4: one sampling instant passed, a quarter after it
        assert values["n"] == 1 and values["phase"] == pytest.approx(default_Ts() / 4)


def _tamper(blob, model, **changes):
    fields = _layout(model)
    out = bytearray(blob)
    for name, value in changes.items():
        struct.pack_into("<d", out, HEADER.size + 8 * fields.index(name), value)
    struct.pack_into("<Q", out, 16, fnv1a(bytes(out[HEADER.size:])))  # a valid checksum
    return bytes(out)


TAMPERED = {  # field changes with a valid checksum -> the refusal names the field
    "ctrl head = 1e8": ("ctrl", {"head": 1e8}, "delay-line head = 100000000.0 is invalid"),
    "ctrl L = 2e9": ("ctrl", {"L": 2e9}, "parameter L = 2000000000 is invalid"),
    "ctrl sigma = 7": ("ctrl", {"sigma": 7.0}, "parameter sigma = 7 is invalid: allowed one of"),
    "ctrl phase = nan": ("ctrl", {"phase": math.nan}, "phase = nan is invalid"),
    "ctrl phase < 0": ("ctrl", {"phase": -1e-3}, "phase = -0.001 is invalid"),
    "ctrl n = -1": ("ctrl", {"n": -1.0}, "sampling instant n = -1.0 is invalid"),
    "ctrl bit = 2": ("ctrl", {"delay[0]": 2.0}, "delay-line bit 0 = 2.0 is invalid"),
    "ctrl bit beyond L": ("ctrl", {"delay[7]": 1.0}, "delay-line bit 7 = 1.0 is invalid"),
    "ctrl y = inf": ("ctrl", {"y": math.inf}, "y = inf is invalid"),
    "ctrl Ts = 0": ("ctrl", {"Ts": 0.0}, "parameter Ts = 0.0 is invalid"),
    "lifecycle 12345": ("ctrl", {"lifecycle": 12345.0}, "lifecycle state 12345.0 is invalid"),
    "lifecycle two states": ("beam", {"lifecycle": 24.0}, "lifecycle state 24.0 is invalid"),
    "built = 0 after initialisation": ("beam", {"built": 0.0}, "built = 0.0 is invalid"),
    "time = inf": ("beam", {"time": math.inf}, "time = inf is invalid"),
    "steps = 0.5": ("beam", {"steps": 0.5}, "step count = 0.5 is invalid"),
    "beam gamma = nan": ("beam", {"gamma[2]": math.nan}, "parameter gamma[2] = nan is invalid"),
    "beam pulse_left > d": ("beam", {"pulse_left": 0.5, "pulse_force": 1.0},
                            "pulse_left = 0.5 is invalid: allowed 0 <= pulse_left <= 0.0"),
    "beam pulse_force = inf": ("beam", {"pulse_force": math.inf},
                               "pulse_force = inf is invalid"),
    "beam pulse_force alone": ("beam", {"pulse_force": 1.0},
                               "pulse_force = 1.0, pulse_left = 0.0 is invalid: allowed both 0 "
                               "(no pulse) or neither"),
    "beam xi_a = 7": ("beam", {"xi_a": 7.0}, "parameter xi_a = 7.0 is invalid"),
    "beam x[1] = inf": ("beam", {"x[1]": math.inf}, "x[1] = inf is invalid"),
    "beam xdot[2] = nan": ("beam", {"xdot[2]": math.nan}, "xdot[2] = nan is invalid"),
    "beam impulse = 1e101": ("beam", {"impulse": 1e101}, "impulse = 1e+101 is invalid"),
    "beam impulse = nan": ("beam", {"impulse": math.nan}, "impulse = nan is invalid"),
    "beam energy overflow": ("beam", {"x[2]": 1e300}, "the modal state has no finite energy"),
    "beam tally = -inf": ("beam", {"energy_dissipated": -math.inf},
                          "energy_dissipated = -inf is invalid"),
}


@pytest.mark.parametrize("case", sorted(TAMPERED))
def test_a_tampered_state_with_a_valid_checksum_is_refused_and_changes_nothing(native_fmus,
                                                                               case):
    which, changes, text = TAMPERED[case]
    model = "ModalBeam" if which == "beam" else "PulseController"
    path = _path(native_fmus, which)
    blob, _ = run_isolated("tests.cases.native_cases:state_of", path, 5, "a")
    assert run_isolated("tests.cases.native_cases:tampered_state",
                        path, blob)["status"] is None  # as is
    r = run_isolated("tests.cases.native_cases:tampered_state",
                     path, _tamper(blob, model, **changes))
    assert r["status"] == ERROR, r
    assert any("fmi2DeSerializeFMUstate: the bytes are refused: " + text in line
               for line in r["lines"]), r["lines"]
    assert r["unchanged"], r


@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_handles_this_instance_did_not_make_are_refused_without_reading_them(native_fmus,
                                                                            which, tmp_path):
    out = run_isolated("tests.cases.native_cases:foreign_handles",
                       *_unpack(_path(native_fmus, which), tmp_path / "u"))
    for label, (status, lines) in out.items():
        if label.startswith("size of"):
            assert status == 0
            continue
        assert status == ERROR, label
        assert any("is not an FMU state of this instance" in line for line in lines), (label,
                                                                                       lines)


@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_memory_stays_flat_over_state_loops_and_instance_cycles(native_fmus, which, tmp_path):
    out = run_isolated("tests.cases.native_cases:memory_loops",
                       *_unpack(_path(native_fmus, which), tmp_path / "u"), 100_000, 2000,
                       timeout=600)
    assert out["bad"] == [], out
    # a leak of one state per loop would be >= 100000 * 0.2 kB (beam) or 8 kB (controller)
    for label, kb in out["growth_kb"].items():
        assert kb < 1024, (label, out["growth_kb"])


# ------------------------------------------------------ resource location and names
def _uris(resources: str):
    quoted = urllib.parse.quote(resources)
    return {
        "file:/path": (f"file:{quoted}", resources),
        "file:///path": (f"file://{quoted}", resources),
        "file://localhost/path": (f"file://localhost{quoted}", resources),
        "percent-encoded ü % #": ("file:///tmp/a%C3%BCb%25c%23d%20e/", "/tmp/aüb%c#d e/"),
        "NULL": (None, None),
        "empty": ("", None),
    }


BAD_URIS = {
    "http://example.com/r": "the scheme is not file:",
    "file://otherhost/r": "the host otherhost is not local",
    "file:relative/r": "the path is not absolute",
    "/plain/path": "the scheme is not file:",
    "file:///tmp/%G1": "is not followed by two hex digits",
    "file:///tmp/%4": "is not followed by two hex digits",
    "file:///tmp/a%00b": "it encodes a NUL byte",
    "file:///tmp/a#fragment": "it has a query or fragment ('#'",
    "file:///tmp/a?query": "it has a query or fragment ('?'",
    "file://localhost": "it has no path after the authority",
}


@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_resource_uris_are_decoded_or_refused_with_a_log_line(native_fmus, which, tmp_path):
    unzipped, model, guid = _unpack(_path(native_fmus, which), tmp_path / "u")
    good = _uris(f"{unzipped}/resources")
    out = run_isolated("tests.cases.native_cases:resource_uris", unzipped, model, guid,
                       [uri for uri, _ in good.values()] + list(BAD_URIS))
    for (label, (_, path)), (made, status, lines) in zip(good.items(), out, strict=False):
        assert made and status == 0, (label, lines)
        shown = path if path is not None else "none: fmi2ResourceLocation was NULL or empty"
        assert any(f"(resources at {shown})" in line for line in lines), (label, lines)
    for (uri, why), (made, _, lines) in zip(BAD_URIS.items(), out[len(good):], strict=True):
        assert not made, uri
        assert any(f"fmi2Instantiate refused: fmi2ResourceLocation = {uri} is invalid (" in line
                   and why in line for line in lines), (uri, lines)


@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_an_unpack_folder_named_with_umlaut_percent_hash_and_spaces_works(native_fmus, which,
                                                                         tmp_path):
    folder = tmp_path / "unpack ü 100% #1 [x]"
    unzipped, model, guid = _unpack(_path(native_fmus, which), folder)
    lines, value = run_isolated("tests.cases.native_cases:fmpy_in_folder", unzipped, model, guid)
    assert any(f"(resources at {folder}/resources)" in line for line in lines), lines
    assert math.isfinite(value)


@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_a_null_or_empty_instance_name_is_refused_with_a_log_line(native_fmus, which,
                                                                  tmp_path):
    out = run_isolated("tests.cases.native_cases:instance_names",
                       *_unpack(_path(native_fmus, which), tmp_path / "u"))
    for label, shown in (("NULL", "NULL"), ("empty", '""')):
        made, lines = out[label]
        assert made is None
        assert lines == [f"fmi2Instantiate refused: instanceName = {shown} is invalid: allowed "
                         "a non-empty name"], lines


# ---------------------------------------------------------------- defaults in fmpy
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_the_default_experiment_runs_in_simulate_fmu(native_fmus, which):
    from fmpy import read_model_description

    path = _path(native_fmus, which)
    de = read_model_description(path).defaultExperiment
    ts = default_Ts()
    assert (float(de.startTime), float(de.stepSize)) == (0.0, ts)
    assert float(de.stopTime) == pytest.approx(100 * ts, rel=1e-15)
    r = run_isolated("tests.cases.native_cases:simulate", path)
    assert r["rows"] == 101 and r["last_time"] == pytest.approx(100 * ts, rel=1e-12), r
    assert not [line for line in r["lines"] if "refused" in line or "invalid" in line]


def test_a_step_size_off_the_sampling_grid_stops_simulate_fmu_naming_the_sizes_that_work(
        native_fmus):
    ts = default_Ts()
    r = run_isolated("tests.cases.native_cases:simulate", _path(native_fmus, "ctrl"),
                     kwargs={"output_interval": 0.1, "stop_time": 1.0})
    # 0.1, 0.2, 0.3 fit before the first instant at Ts = 0.3395...; the 4th step jumps across
    assert r["last_time"] == pytest.approx(0.3, rel=1e-12), r
    assert r["rows"] == 5  # t = 0 and three steps, and the stop sample simulate_fmu forces
    (line,) = [line for line in r["lines"] if "jumps across" in line]
    assert "fmi2DoStep refused step 4 from t = 0.30000000000000004" in line
    assert f"allowed h <= {ts - 0.30000000000000004!r}" in line
    assert f"h = {ts!r}, {ts / 2!r}, {ts / 3!r}, ..." in line
