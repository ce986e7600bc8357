"""The generic FMI 2.0 glue of the native FMUs (pdo_fmu/fmi/native/fmi2_glue.c) and what
native_build generates from the interface table (config.h, modelDescription.xml). The
state-machine and status-query cases run over both backends (the shared runtime
fmi2_runtime.c is also under the pythonfmu FMUs' binary, fmi2_python.c).

Every case that loads an FMU runs in a child process (tests/isolated.py): a crash fails
that case only. Expected texts and values are written from the FMI 2.0 standard (state
machine of §4.2.4, status kinds of §4.2.3) and from pdo_fmu.core.limits, not from the C code.
"""

import math
import re
import zipfile
from pathlib import Path

import pytest
from isolated import run_isolated

from pdo_fmu.core.interface import expand
from pdo_fmu.core.limits import LIMITS, MAX_DELAY, PROFILE_POINTS, STEP_TOLERANCE, default_Ts
from pdo_fmu.core.modes import cantilever_roots

ERROR, DISCARD = 3, 2

# (model, calls, index of the refused call, function and state its log line must name)
SEQUENCES = {
    "doStep before initialisation": (
        "beam", [("doStep", 0.0, 0.1)], 0, "fmi2DoStep", "Instantiated"),
    "doStep in initialisation mode": (
        "beam", [("setupExperiment",), ("enterInitializationMode",), ("doStep", 0.0, 0.1)], 2,
        "fmi2DoStep", "InitializationMode"),
    "getReal before initialisation": (
        "beam", [("getReal", ["y"])], 0, "fmi2GetReal", "Instantiated"),
    "exit without enter": (
        "ctrl", [("setupExperiment",), ("exitInitializationMode",)], 1,
        "fmi2ExitInitializationMode", "Instantiated"),
    "enter twice": (
        "ctrl", [("setupExperiment",), ("enterInitializationMode",),
                 ("enterInitializationMode",)], 2, "fmi2EnterInitializationMode",
        "InitializationMode"),
    "setupExperiment after initialisation": (
        "beam", [("setupExperiment",), ("enterInitializationMode",), ("exitInitializationMode",),
                 ("setupExperiment",)], 3, "fmi2SetupExperiment", "StepComplete"),
    "setReal of a parameter after terminate": (
        "beam", [("setupExperiment",), ("enterInitializationMode",), ("exitInitializationMode",),
                 ("terminate",), ("setReal", ["gamma[1]"], [0.01])], 4, "fmi2SetReal",
        "Terminated"),
    "setInteger after terminate": (
        "ctrl", [("setupExperiment",), ("enterInitializationMode",), ("exitInitializationMode",),
                 ("terminate",), ("setInteger", ["L"], [2])], 4, "fmi2SetInteger", "Terminated"),
    "doStep after terminate": (
        "ctrl", [("setupExperiment",), ("enterInitializationMode",), ("exitInitializationMode",),
                 ("terminate",), ("doStep", 0.0, 0.1)], 4, "fmi2DoStep", "Terminated"),
    "terminate twice": (
        "beam", [("setupExperiment",), ("enterInitializationMode",), ("exitInitializationMode",),
                 ("terminate",), ("terminate",)], 4, "fmi2Terminate", "Terminated"),
    "doStep after a discarded step": (
        "beam", [("setupExperiment",), ("enterInitializationMode",), ("exitInitializationMode",),
                 ("doStep", 0.0, -1.0), ("doStep", 0.0, 0.1)], 4, "fmi2DoStep", "StepFailed"),
    "cancelStep (doStep is synchronous)": (
        "ctrl", [("setupExperiment",), ("enterInitializationMode",), ("exitInitializationMode",),
                 ("cancelStep",)], 3, "fmi2CancelStep", "StepComplete"),
    "doStep after an error": (
        "ctrl", [("setupExperiment",), ("enterInitializationMode",), ("exitInitializationMode",),
                 ("setInteger", ["L"], [3]), ("doStep", 0.0, 0.1)], 4, "fmi2DoStep", "Error"),
}


def _paths(native_fmus, which, m=2):
    built = native_fmus(m)
    return str(built.beam if which == "beam" else built.controller)


@pytest.mark.parametrize("name", sorted(SEQUENCES))
def test_calls_out_of_order_are_refused_with_a_log_line(fmu_dirs, name):
    # both backends: the state machine is the shared runtime's (fmi2_runtime.c), which the
    # pythonfmu FMUs' binary (fmi2_python.c) uses too
    which, calls, refused, function, state = SEQUENCES[name]
    log = run_isolated("native_cases:call_sequence", _paths(fmu_dirs, which), calls)
    label, status, lines, _ = log[refused]
    assert status == ERROR, log
    assert any(f"{function} is not allowed in state {state}" in line for line in lines), lines
    expected = ERROR if state == "Error" else None  # the error the refused call comes after
    for _, status, _, _ in log[:refused]:  # the calls before were fine (or a discard)
        assert status in (None, DISCARD, expected), log
    # afterwards: fmi2Reset, a normal initialisation and a step work again
    assert [entry[:2] for entry in log[-4:]] == [("reset", None), ("init", None),
                                                 ("doStep", None), ("getReal", None)], log


def test_a_refusal_after_an_error_names_the_first_error(native_fmus):
    calls = SEQUENCES["doStep after an error"][1]
    log = run_isolated("native_cases:call_sequence", _paths(native_fmus, "ctrl"), calls)
    (_, s1, first, _), (_, s2, later, _) = log[3], log[4]
    assert s1 == s2 == ERROR
    assert "L = 3 is refused: L is a fixed parameter" in first[0]
    assert "after an earlier error: L = 3 is refused" in later[0]


# ------------------------------------------------------------- serialised FMU states
def _corrupt(blob: bytes, kind: str) -> bytes:
    if kind == "magic":
        return b"XXXX" + blob[4:]
    if kind == "format version":
        return blob[:4] + (99).to_bytes(4, "little") + blob[8:]
    if kind == "guid":
        k = 24  # the first byte of the GUID hash in the header (after magic, format, size, sum)
        return blob[:k] + bytes([blob[k] ^ 1]) + blob[k + 1:]
    if kind == "payload bit":
        k = len(blob) - 9
        return blob[:k] + bytes([blob[k] ^ 1]) + blob[k + 1:]
    if kind == "truncated by one byte":
        return blob[:-1]
    if kind == "truncated to a header fragment":
        return blob[:12]
    if kind == "empty":
        return b""
    if kind == "padded":
        return blob + b"\0"
    raise AssertionError(kind)


CORRUPTIONS = {
    "magic": "not an FMU state of pdo-fmu",
    "format version": "state format 99 is invalid",
    "guid": "a state of another FMU",
    "payload bit": "the state is corrupted",
    "truncated by one byte": "truncated",
    "truncated to a header fragment": "shorter than a state header",
    "empty": "shorter than a state header",
    "padded": "truncated or padded",
}


@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_a_good_serialised_state_round_trips(native_fmus, which):
    path = _paths(native_fmus, which)
    blob = run_isolated("native_cases:state_bytes", path)
    log = run_isolated("native_cases:deserialise_into", path, blob)
    assert [entry[1] for entry in log] == [None] * 5, log


@pytest.mark.parametrize("kind", sorted(CORRUPTIONS))
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_foreign_truncated_or_corrupted_state_bytes_are_refused(native_fmus, which, kind):
    path = _paths(native_fmus, which)
    blob = run_isolated("native_cases:state_bytes", path)
    log = run_isolated("native_cases:deserialise_into", path, _corrupt(blob, kind))
    label, status, lines, _ = log[0]
    assert status == ERROR, log
    assert any(CORRUPTIONS[kind] in line and "fmi2DeSerializeFMUstate" in line
               for line in lines), lines
    # a state taken before still restores the instance (FMI 2.0: recovery after fmi2Error)
    assert [entry[:2] for entry in log[-2:]] == [("setFMUstate(good)", None),
                                                 ("doStep(good)", None)], log


@pytest.mark.parametrize(("source", "target"), [("beam", "ctrl"), ("ctrl", "beam"),
                                                ("beam M=2", "beam M=3")])
def test_a_state_of_another_model_is_refused(native_fmus, source, target):
    def path(which):
        m = 3 if which.endswith("M=3") else 2
        return _paths(native_fmus, which.split()[0], m)

    blob = run_isolated("native_cases:state_bytes", path(source))
    log = run_isolated("native_cases:deserialise_into", path(target), blob)
    _, status, lines, _ = log[0]
    assert status == ERROR
    assert any("a state of another FMU" in line for line in lines), lines
    assert log[-1][:2] == ("doStep(good)", None)


# ---------------------------------------------------------------------- status queries
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_status_queries_answer_what_fmi2_defines(fmu_dirs, which):
    t0, h, n = 1.5, 0.0625, 3
    log = run_isolated("native_cases:status_queries", _paths(fmu_dirs, which), t0, h, n)
    by_label = [(label, status, value) for label, status, _, value in log]
    time = t0
    for _ in range(n):
        time += h  # the time of the last successful step: start + the step sizes
    assert by_label[0] == ("getStatus(DoStepStatus)", None, 0)  # fmi2OK: never pending
    assert by_label[1] == ("getRealStatus(LastSuccessfulTime)", None, time)
    assert by_label[2] == ("getBooleanStatus(Terminated)", None, False)
    for label, status, lines, _ in log[3:8]:  # kinds FMI 2.0 does not define for the query
        assert status == DISCARD, (label, log)
        assert any("is not defined: allowed" in line for line in lines), (label, lines)
    # the discards did not fail the instance: it steps on, time follows
    assert by_label[8] == ("doStep", None, None)
    assert by_label[9] == ("getRealStatus(LastSuccessfulTime)", None, time + h)
    assert by_label[10][:2] == ("doStep(h = 0)", DISCARD)
    assert by_label[11] == ("getRealStatus(LastSuccessfulTime)", None, time + h)


# ------------------------------------------------------------------------ NULL pointers
@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_null_pointers_are_refused_without_a_crash(fmu_dirs, backend, which, tmp_path):
    from fmpy import read_model_description

    path = _paths(fmu_dirs, which)
    with zipfile.ZipFile(path) as z:
        z.extractall(tmp_path)
    md = read_model_description(path)
    resources = (tmp_path / "resources").as_uri() if backend == "pythonfmu" else None
    out = run_isolated("native_cases:null_pointers", str(tmp_path),
                       md.coSimulation.modelIdentifier, md.guid, resources)
    for label in ("callbacks NULL", "name NULL", "guid NULL", "guid wrong", "model exchange"):
        assert out[label][0] is None, label  # no instance
    for label in ("name NULL", "guid NULL", "guid wrong", "model exchange"):
        assert any("fmi2Instantiate refused" in line for line in out[label][1]), out[label]
    assert out["instantiate"][0] is True
    assert out["instance NULL: doStep"][0] == ERROR
    assert out["instance NULL: getReal"][0] == ERROR
    for label, what in (("getReal vr NULL", "vr[] = NULL"),
                        ("getReal value NULL", "value[] = NULL"),
                        ("getFMUstate NULL", "FMUstate = NULL"),
                        ("deSerialize bytes NULL", "serializedState[] = NULL"),
                        ("getRealStatus value NULL", "value = NULL")):
        value, lines = out[label]
        assert value == ERROR, label
        assert any(what in line for line in lines), (label, lines)
    assert out["after reset: doStep"][0] == 0 and out["freed"][0] is True


# ------------------------------------------- use after free, re-entrant loggers (issue #10)
def _unpacked(fmu_dirs, backend, which, folder: Path):
    from fmpy import read_model_description

    path = _paths(fmu_dirs, which)
    with zipfile.ZipFile(path) as z:
        z.extractall(folder)
    md = read_model_description(path)
    resources = (folder / "resources").as_uri() if backend == "pythonfmu" else None
    return str(folder), md.coSimulation.modelIdentifier, md.guid, resources


@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_a_freed_instance_is_refused_by_every_call_without_a_crash(fmu_dirs, backend, which,
                                                                   tmp_path):
    # a second fmi2FreeInstance and any call after it (or with a pointer that was never an
    # instance): fmi2Error, nothing logged (no callbacks to log through), never a dereference
    out = run_isolated("native_cases:after_free",
                       *_unpacked(fmu_dirs, backend, which, tmp_path / "u"))
    assert out.pop("first") == 0 and out.pop("new instance") == 0, out
    assert len(out) == 24
    for label, (status, lines) in out.items():
        assert status == (None if label.endswith(("fmi2FreeInstance", "again")) else ERROR), \
            (label, status)
        assert lines == [], (label, lines)


def test_more_live_instances_than_a_registry_chunk_are_told_apart(fmu_dirs, backend, tmp_path):
    # 150 instances at once (the registry of runtime.c grows in chunks of 64)
    out = run_isolated("native_cases:many_live",
                       *_unpacked(fmu_dirs, backend, "beam", tmp_path / "u"))
    assert out["made"] == 150 and out["first"] == {0} and out["again"] == {0}, out
    assert out["freed half"] == {ERROR} and out["freed all"] == {ERROR}, out
    assert out["lines"] == [], out


@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_a_logger_that_calls_back_into_its_instance_does_not_crash(fmu_dirs, backend, which,
                                                                   tmp_path):
    # the refused setReal(impulse, NaN) logs; the logger calls fmi2GetReal and
    # fmi2FreeInstance on the same instance from inside the callback
    out = run_isolated("native_cases:reentrant_logger",
                       *_unpacked(fmu_dirs, backend, which, tmp_path / "u"))
    assert out["initialise"] == 0 and out["trigger"] == ERROR, out
    inside, (name, status, value), freed = out["got"]
    assert name == "fmi2GetReal" and status == 0 and math.isfinite(value), out["got"]
    refused = [m for m in out["messages"] if m.startswith("fmi2FreeInstance is not allowed")]
    assert refused == ["fmi2FreeInstance is not allowed from inside the instance's own logger "
                       "callback: the instance is not freed (free it after the callback has "
                       "returned)"], out["messages"]
    # first the refusal that triggered it (the text differs: on ctrl impulse is an output)
    assert len(out["messages"]) >= 2 and out["messages"][0] not in refused, out["messages"]
    # the instance was not freed from inside: it resets, initialises and steps; freed after
    assert (out["reset"], out["after"], out["after free"]) == (0, 0, ERROR), out


@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_an_unpack_folder_whose_name_is_not_utf8_works_in_fmpy(fmu_dirs, backend, which,
                                                               tmp_path):
    import os

    folder = tmp_path / os.fsdecode(b"unpack\xff")  # the byte 0xff: no UTF-8 decoding
    unzipped, model, guid, _ = _unpacked(fmu_dirs, backend, which, folder)
    lines, value = run_isolated("native_cases:fmpy_in_folder", unzipped, model, guid)
    assert any(f"(resources at {folder}/resources)" in line for line in lines), lines
    assert math.isfinite(value)


# ---------------------------------------------------- parameter checks from the limits
def _bad_values():
    cases = []
    for model in ("ModalBeam", "PulseController"):
        for var in expand(model, 2):
            if var.row.causality != "parameter":
                continue
            limit = LIMITS[var.row.limit]
            if limit.choices is not None:
                bad = [max(limit.choices) + 1]
            elif limit.integer:
                bad = [int(limit.lo) - 1, int(limit.hi) + 1]
            else:
                bad = [math.nan, math.inf, limit.hi * 2 if limit.hi else 1.0]
                if limit.lo_open:
                    bad.append(limit.lo)
                if limit.hi_open:
                    bad.append(limit.hi)
            cases += [(model, var.name, var.row.limit, v) for v in bad]
    return cases


@pytest.mark.parametrize(("model", "name", "limit", "value"), _bad_values())
def test_initialisation_refusals_read_as_the_python_checks(native_fmus, model, name, limit,
                                                           value):
    path = _paths(native_fmus, "beam" if model == "ModalBeam" else "ctrl")
    with pytest.raises(ValueError) as err:  # the reference: pdo_fmu.core.limits
        LIMITS[limit].check(name, value)
    status, lines = run_isolated("native_cases:init_message", path, name, value)
    assert status == ERROR
    assert f"initialisation refused: {err.value}" in lines, lines


# --------------------------------------------------------- generated from the table
def _variables(path: Path) -> list[dict]:
    from xml.etree import ElementTree as ET

    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    out = []
    for sv in root.find("ModelVariables"):
        typed = sv[0]
        out.append({"name": sv.get("name"), "vr": sv.get("valueReference"),
                    "causality": sv.get("causality"), "variability": sv.get("variability"),
                    "initial": sv.get("initial"), "description": sv.get("description"),
                    "type": typed.tag, "start": typed.get("start")})
    return out, root


@pytest.mark.parametrize("m", [1, 2, 3])
def test_native_interface_equals_the_pythonfmu_build(python_fmus, native_fmus, m):
    for py, nat in ((python_fmus(m).beam, native_fmus(m).beam),
                    (python_fmus(m).controller, native_fmus(m).controller)):
        (vp, rp), (vn, rn) = _variables(py), _variables(nat)
        assert vp == vn and len(vn) > 5
        for tag in ("CoSimulation", "ModelStructure", "LogCategories"):
            a, b = rp.find(tag), rn.find(tag)
            assert dict(a.attrib) == dict(b.attrib), tag
            assert [(e.tag, e.attrib) for e in a.iter() if e.tag not in ("SourceFiles", "File")] \
                == [(e.tag, e.attrib) for e in b.iter() if e.tag not in ("SourceFiles", "File")]


def test_the_native_fmus_pass_fmpy_validation(native_fmus):
    from fmpy.validation import validate_fmu

    for m in (1, 2):
        for fmu in (native_fmus(m).beam, native_fmus(m).controller):
            assert validate_fmu(str(fmu)) == [], fmu


def test_sources_and_source_files(native_fmus):
    for fmu, model_c in ((native_fmus(2).beam, "modal_beam.c"),
                         (native_fmus(2).controller, "pulse_controller.c")):
        with zipfile.ZipFile(fmu) as z:
            names = set(z.namelist())
            xml = z.read("modelDescription.xml").decode()
        files = re.findall(r'<File name="([^"]+)"', xml)
        # the FMI 2.0 API glue, the glue common to FMI 2.0 and 3.0, the version-independent
        # runtime, the portable math, the model
        assert files == ["fmi2_glue.c", "fmi2_runtime.c", "native_glue.c", "runtime.c",
                         "pdo_math.c", model_c]
        for name in (*files, "config.h", "fmi2_runtime.h", "native_glue.h", "runtime.h",
                     "model.h", "quantise.h", "pdo_math.h",
                     "fmi2Functions.h",
                     "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"):
            assert f"sources/{name}" in names, name
        assert "sources/pdo_fmi2.c" not in names


def _defines(text: str) -> dict[str, str]:
    return dict(re.findall(r"^#define (\w+) (\S+)", text, flags=re.MULTILINE))


@pytest.mark.parametrize("m", [1, 3])
def test_config_h_is_the_table(m):
    from pdo_fmu.fmi.native_build import config_header

    beam = config_header("ModalBeam", m, "g")
    d = _defines(beam)
    table = expand("ModalBeam", m)
    for var in table:  # value references: the position in the table, arrays by element 1
        if var.index in (None, 0):
            assert d[f"VR_{var.base.upper()}"] == f"{var.value_reference}u"
    assert d["N_MODES"] == str(m) and d["N_VARIABLES"] == str(len(table))
    omega = re.search(r"OMEGA\[N_MODES\] = \{([^}]*)\}", beam).group(1).split(", ")
    assert [float.fromhex(w) for w in omega] == [float(w) for w in cantilever_roots(m)]
    xi = re.search(r"PROFILE_XI\[N_PROFILE\] = \{([^}]*)\}", beam).group(1).split(", ")
    assert [float.fromhex(x) for x in xi] == [k / 10 for k in range(11)] == list(PROFILE_POINTS)
    assert float.fromhex(d["STEP_TOLERANCE"]) == STEP_TOLERANCE == 1e-6
    assert d["MAX_DELAY"] == str(MAX_DELAY) == "1000"
    assert float.fromhex(d["TS_DEFAULT"]) == default_Ts()
    assert '#define MODEL_GUID "g"' in beam
    # the controller's config.h does not depend on M
    assert config_header("PulseController", m, "g") == config_header("PulseController", 2, "g")
    # the parameter descriptors: gamma's upper bound is 2*Omega_1^2, open (eq. (14))
    row = re.search(r'\{"gamma\[1\]", 0u, TYPE_REAL, (\S+), 1, 1, 0, 1, (\S+), (\S+), 0,', beam)
    assert float.fromhex(row.group(1)) == 0.005 and float.fromhex(row.group(2)) == 0.0
    assert float.fromhex(row.group(3)) == 2.0 * float(cantilever_roots(1)[0]) ** 2
