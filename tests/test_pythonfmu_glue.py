"""The pythonfmu FMUs' own binary (pdo_fmu/fmi/native/fmi2_python.c on fmi2_runtime.c), issue #10.

pythonfmu 0.7's export binary over-released its slave after the first Python exception
(a second refusal: SIGSEGV), decoded only %20 of the resource URI, aborted on a NULL
instance name or resource location, ignored the GUID and re-executed the slave module at
every fmi2Instantiate (memory grew per cycle). These tests call the bare library (ctypes,
tests/native_cases.RawFMU) or fmpy, every case in its own child process (tests/isolated.py),
and assert the documented answer: status and log text (docs/design.md §2), not only that
the process survived. Expected texts are written from the FMI 2.0 standard (state machine
of §4.2.4) and from pdo_fmu.core.limits, not from the C code.
"""

import re
import subprocess
import sys
import urllib.parse
import zipfile
from pathlib import Path

import pytest
from isolated import run_isolated

from pdo_fmu.core.interface import expand

OK, DISCARD, ERROR = 0, 2, 3


def _unpack(path, folder: Path):
    from fmpy import read_model_description

    folder.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path) as z:
        z.extractall(folder)
    md = read_model_description(path)
    return str(folder), md.coSimulation.modelIdentifier, md.guid


def _path(python_fmus, which, m=2):
    built = python_fmus(m)
    return str(built.beam if which == "beam" else built.controller)


def _vr(model, name, m=2):
    return [v.name for v in expand(model, m)].index(name)


def test_the_fmus_carry_our_binary_for_linux64_only_with_its_sources(python_fmus, tmp_path):
    for fmu, model in ((python_fmus(2).beam, "ModalBeam"),
                       (python_fmus(2).controller, "PulseController")):
        with zipfile.ZipFile(fmu) as z:
            names = set(z.namelist())
            binary = z.read(f"binaries/linux64/{model}.so")
        assert [n for n in names if n.startswith("binaries/")] == [
            f"binaries/linux64/{model}.so"]
        for name in ("fmi2_python.c", "fmi2_runtime.c", "fmi2_runtime.h", "runtime.c",
                     "runtime.h", "fmi2_python_config.h", "fmi2Functions.h"):
            assert f"sources/{name}" in names, name
        assert b"PySlaveInstance" not in binary and b"pdo_fmu_build_" not in binary
        so = tmp_path / f"{model}.so"
        so.write_bytes(binary)
        dyn = subprocess.run(["objdump", "-T", "-p", str(so)], capture_output=True, text=True,
                             check=True).stdout
        # the host provides Python (no libpython NEEDED), and an old glibc is enough
        assert re.findall(r"NEEDED\s+(\S+)", dyn) == ["libc.so.6"], dyn
        versions = {tuple(map(int, v.split("."))) for v in re.findall(r"GLIBC_([0-9.]+)", dyn)}
        assert max(versions) <= (2, 17), versions


@pytest.mark.parametrize("k", [1, 2, 5])
def test_refused_calls_give_fmi2error_with_the_message_and_the_instance_stays_usable(
        python_fmus, tmp_path, k):
    unzipped, model, guid = _unpack(_path(python_fmus, "beam"), tmp_path / "u")
    uri = Path(unzipped, "resources").as_uri()
    r = run_isolated("fmu_cases:glue_refusals", unzipped, model, guid, uri,
                     _vr("ModalBeam", "impulse"), k)
    log = {label: (status, lines) for label, status, lines in r["log"]}
    assert log["initialise"][0] == OK
    status, lines = log["setReal 1"]
    assert status == ERROR
    # the slave's own message (pdo_fmu.core), then the glue's line naming function and error
    assert "impulse = nan is invalid: allowed a finite real number" in lines[0], lines
    assert lines[-1].startswith("fmi2SetReal: ValueError: ") and "impulse = nan" in lines[-1]
    for j in range(2, k + 1):  # state Error (FMI 2.0 §4.2.4): refused, naming the first error
        status, lines = log[f"setReal {j}"]
        assert status == ERROR
        assert lines == [lines[0]] and lines[0].startswith(
            "fmi2SetReal is not allowed in state Error: allowed in Instantiated, "
            "InitializationMode, StepComplete (after an earlier error: fmi2SetReal: "
            "ValueError: "), lines
    status, lines = log["doStep"]
    assert status == ERROR and "fmi2DoStep is not allowed in state Error" in lines[0]
    assert log["getReal"] == (OK, [])  # the getters stay allowed; the impulse is unchanged
    assert r["value"] == 0.0
    for label in ("reset", "initialise again", "doStep again", "getReal again", "freed"):
        assert log[label] == (OK, []), (label, log[label])


@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_instantiate_checks_name_guid_type_and_resources(python_fmus, which, tmp_path):
    unzipped, model, guid = _unpack(_path(python_fmus, which), tmp_path / "u")
    out = run_isolated("fmu_cases:glue_instantiate", unzipped, model, guid,
                       Path(unzipped, "resources").as_uri())
    assert out["good"] == (True, [])
    assert out["callbacks NULL"] == (False, [])  # nobody to tell
    expected = {
        "name NULL": "fmi2Instantiate refused: instanceName = NULL is invalid: allowed a "
                     "non-empty name",
        "name empty": 'fmi2Instantiate refused: instanceName = "" is invalid: allowed a '
                      "non-empty name",
        "guid NULL": f"guid NULL or type 1 is invalid: allowed a name, {guid}, fmi2CoSimulation",
        "guid wrong": f"guid {{not-this-fmu}} or type 1 is invalid: allowed a name, {guid}",
        "model exchange": f"guid {guid} or type 0 is invalid: allowed a name, {guid}, "
                          "fmi2CoSimulation (1)",
        "resources NULL": "fmi2ResourceLocation = NULL is invalid: allowed the file: URI of "
                          "the FMU's resources folder",
        "resources empty": 'fmi2ResourceLocation = "" is invalid: allowed the file: URI',
        "resources missing": "its path /nonexistent/pdo-fmu/resources is not an existing "
                             "folder",
    }
    for label, text in expected.items():
        made, lines = out[label]
        assert not made, label
        assert len(lines) == 1 and text in lines[0], (label, lines)


def _uris(resources: str):
    quoted = urllib.parse.quote(resources)
    return {"file:/path": f"file:{quoted}", "file:///path": f"file://{quoted}",
            "file://localhost/path": f"file://localhost{quoted}"}


BAD_URIS = {
    "http://example.com/r": "the scheme is not file:",
    "file://otherhost/r": "the host otherhost is not local",
    "file:relative/r": "the path is not absolute",
    "file:///tmp/%G1": "is not followed by two hex digits",
    "file:///tmp/a%00b": "it encodes a NUL byte",
    "file:///tmp/a#fragment": "it has a query or fragment ('#'",
}


@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_resource_uris_in_an_odd_folder_are_decoded_or_refused(python_fmus, which, tmp_path):
    # ü, %, # and spaces in the unpack folder: only percent-decoding gives the path back
    unzipped, model, guid = _unpack(_path(python_fmus, which), tmp_path / "unpack ü 100% #1 [x]")
    resources = f"{unzipped}/resources"
    good = _uris(resources)
    assert all("%25" in uri and "%23" in uri and "%C3%BC" in uri for uri in good.values())
    out = run_isolated("native_cases:resource_uris", unzipped, model, guid,
                       list(good.values()) + list(BAD_URIS))
    for label, (made, status, lines) in zip(good, out, strict=False):
        assert made and status == OK, (label, lines)
        assert any(f"(resources at {resources})" in line for line in lines), (label, lines)
    for (uri, why), (made, _, lines) in zip(BAD_URIS.items(), out[len(good):], strict=True):
        assert not made, uri
        assert any(f"fmi2Instantiate refused: fmi2ResourceLocation = {uri} is invalid (" in line
                   and why in line for line in lines), (uri, lines)


@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_fmpy_in_an_unpack_folder_named_with_umlaut_percent_hash_and_spaces(python_fmus, which,
                                                                           tmp_path):
    import math

    folder = tmp_path / "unpack ü 100% #1 [x]"
    unzipped, model, guid = _unpack(_path(python_fmus, which), folder)
    lines, value = run_isolated("native_cases:fmpy_in_folder", unzipped, model, guid)
    assert any(f"(resources at {folder}/resources)" in line for line in lines), lines
    assert math.isfinite(value)


def test_the_slave_module_is_imported_once_even_when_its_first_folder_is_gone(python_fmus,
                                                                              tmp_path):
    path = _path(python_fmus, "ctrl")
    a, model, guid = _unpack(path, tmp_path / "a")
    b, _, _ = _unpack(path, tmp_path / "b")
    r = run_isolated("fmu_cases:glue_module_once", a, b, model, guid)
    assert r["made"] and r["status"] == OK, r
    assert r["same_module"], r
    assert r["sys_path"] == [], r  # the resources folder is not left on sys.path


@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_foreign_freed_or_garbage_state_handles_are_refused(python_fmus, which, tmp_path):
    unzipped, model, guid = _unpack(_path(python_fmus, which), tmp_path / "u")
    out = run_isolated("native_cases:foreign_handles", unzipped, model, guid,
                       Path(unzipped, "resources").as_uri())
    for label, (status, lines) in out.items():
        if label.startswith("size of"):
            assert status == OK
            continue
        assert status == ERROR, label
        assert any("is not an FMU state of this instance" in line for line in lines), (label,
                                                                                       lines)


@pytest.mark.parametrize("which", ["beam", "ctrl"])
def test_memory_stays_flat_over_state_loops_and_instance_cycles(python_fmus, which, tmp_path):
    unzipped, model, guid = _unpack(_path(python_fmus, which), tmp_path / "u")
    out = run_isolated("native_cases:memory_loops", unzipped, model, guid, 10_000, 2000,
                       Path(unzipped, "resources").as_uri(), timeout=900)
    assert out["bad"] == [], out
    # pythonfmu 0.7's binary: +17..50 kB per instance cycle (> 34 MB over 2000), and every
    # state kept; a leak of one state (> 1 kB of JSON-able values) per loop: > 10 MB
    for label, kb in out["growth_kb"].items():
        assert kb < 3072, (label, out["growth_kb"])


_EXIT_NORMALLY = r"""
import math, sys
from fmpy.fmi1 import FMICallException
from pdo_fmu.fmi.instance import LoadedFMU
for _ in range(3):
    with LoadedFMU(sys.argv[1]) as beam, LoadedFMU(sys.argv[2]) as ctrl:
        beam.initialize({})
        ctrl.initialize({})
        beam.fmu.doStep(0.0, 1e-3)
        ctrl.fmu.doStep(0.0, 1e-3)
        try:  # one refused set per pair
            beam.fmu.setReal([beam.vr["impulse"]], [math.nan])
        except FMICallException:
            pass
print("done", flush=True)
"""  # and then the interpreter exits as usual (no os._exit)


def test_a_process_that_used_the_fmus_exits_normally(python_fmus):
    """docs/design.md §2 "Exit-time abort": with pythonfmu 0.7's binary a process that had
    loaded the FMUs and seen a refusal printed "done", then died at exit (SIGSEGV, 5 of 5
    runs); with ours it ends with status 0 (five runs)."""
    built = python_fmus(2)
    for _ in range(5):
        proc = subprocess.run([sys.executable, "-c", _EXIT_NORMALLY, str(built.beam),
                               str(built.controller)], capture_output=True, text=True,
                              timeout=300)
        assert proc.returncode == 0 and proc.stdout.strip() == "done", (proc.returncode,
                                                                       proc.stderr[-2000:])


# ------------------------------------------------------- issue #10: Python ABI, re-entrancy
def _glue_binary(model: str, guid: str, tmp: Path, *defines: str) -> bytes:
    """Our binary compiled as pdo_fmu.fmi.build_pythonfmu compiles it, with extra -D defines."""
    import sysconfig

    from pdo_fmu.fmi.build_pythonfmu import glue_sources
    from pdo_fmu.fmi.packaging import CFLAGS

    src = tmp / "src"
    src.mkdir(parents=True)
    sources = glue_sources(model, guid)
    for name, text in sources.items():
        (src / name).write_text(text)
    lib = tmp / f"{model}.so"
    subprocess.run(["gcc", *CFLAGS, "-DNDEBUG", "-DPDO_PIN_GLIBC", *defines, f"-I{src}",
                    f"-I{sysconfig.get_paths()['include']}", "-o", str(lib),
                    *(str(src / name) for name in sorted(sources) if name.endswith(".c")),
                    "-lm"], check=True)
    return lib.read_bytes()


def test_a_binary_built_for_another_python_refuses_to_instantiate_naming_both(python_fmus,
                                                                              tmp_path):
    unzipped, model, guid = _unpack(_path(python_fmus, "beam"), tmp_path / "u")
    so = Path(unzipped, "binaries", "linux64", f"{model}.so")
    uri = Path(unzipped, "resources").as_uri()
    running = sys.version.split()[0]  # the running interpreter's version, e.g. 3.11.2
    # control: the same compilation without the fake version instantiates and steps
    so.write_bytes(_glue_binary(model, guid, tmp_path / "a"))
    [(made, status, _)] = run_isolated("native_cases:resource_uris", unzipped, model, guid, [uri])
    assert made and status == OK
    # built "for Python 3.99": refused before any Python call, naming both versions
    so.write_bytes(_glue_binary(model, guid, tmp_path / "b", "-DPDO_PY_MINOR_OVERRIDE=99"))
    [(made, status, lines)] = run_isolated("native_cases:resource_uris", unzipped, model, guid,
                                           [uri])
    assert not made and status is None
    assert lines == [f"fmi2Instantiate refused: the host's Python is {running}: allowed Python "
                     f"{sys.version_info.major}.99 (the Python this binary was built for; "
                     "rebuild the FMU with that Python's pdo-fmu)"], lines


def test_a_logger_reentering_while_the_slave_messages_are_forwarded_sees_each_once(
        python_fmus, tmp_path):
    # three messages of the slave forwarded after one call; the logger calls fmi2GetReal on
    # the same instance at the first (which forwards the queue again): each message once
    unzipped, model, guid = _unpack(_path(python_fmus, "beam"), tmp_path / "u")
    out = run_isolated("native_cases:reentrant_logger", unzipped, model, guid,
                       Path(unzipped, "resources").as_uri(), 3, False)
    assert out["initialise"] == OK and out["trigger"] == OK, out
    assert out["got"][1][:2] == ("fmi2GetReal", OK), out["got"]
    assert [m for m in out["messages"] if m.startswith("message")] == [
        "message 1 of the slave", "message 2 of the slave", "message 3 of the slave"], out
    assert (out["reset"], out["after"], out["after free"]) == (OK, OK, ERROR), out
