"""The pythonfmu FMUs' own binary (pdo_fmu/fmi/native/fmi2_python.c on fmi2_runtime.c):
what only it does (design §2).

pythonfmu 0.7's export binary over-released its slave after the first Python exception
(a second refusal: SIGSEGV), decoded only %20 of the resource URI, aborted on a NULL
instance name or resource location, ignored the GUID and re-executed the slave module at
every fmi2Instantiate (memory grew per cycle). The refusals, instantiation checks, resource
URIs, state handles and memory of our binary are checked with every other backend's in
tests/fmi/test_robustness.py; here: the binary itself (linux64 only, no libpython, an old
glibc, its sources), the slave module imported once, a process that exits normally, the
Python ABI check and the slave's own messages forwarded to a re-entrant logger. Every case
that loads an FMU runs in its own child process (tests/harness/isolated.py) on the bare
library (tests/harness/raw_fmu.py) or fmpy.
"""
import re
import subprocess
import sys
import zipfile
from pathlib import Path

from tests.harness.isolated import run_isolated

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


def test_the_slave_module_is_imported_once_even_when_its_first_folder_is_gone(python_fmus,
                                                                              tmp_path):
    path = _path(python_fmus, "ctrl")
    a, model, guid = _unpack(path, tmp_path / "a")
    b, _, _ = _unpack(path, tmp_path / "b")
    r = run_isolated("tests.cases.fmu_cases:glue_module_once", a, b, model, guid)
    assert r["made"] and r["status"] == OK, r
    assert r["same_module"], r
    assert r["sys_path"] == [], r  # the resources folder is not left on sys.path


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


# ---------------------------------------------------------- the Python ABI, re-entrancy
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
    [(made, status, _)] = run_isolated("tests.cases.robustness_cases:resource_locations",
                                       "pythonfmu2", unzipped, [uri])
    assert made and status == OK
    # built "for Python 3.99": refused before any Python call, naming both versions
    so.write_bytes(_glue_binary(model, guid, tmp_path / "b", "-DPDO_PY_MINOR_OVERRIDE=99"))
    [(made, status, lines)] = run_isolated("tests.cases.robustness_cases:resource_locations",
                                           "pythonfmu2", unzipped, [uri])
    assert not made and status is None
    assert lines == [f"fmi2Instantiate refused: the host's Python is {running}: allowed Python "
                     f"{sys.version_info.major}.99 (the Python this binary was built for; "
                     "rebuild the FMU with that Python's pdo-fmu)"], lines


def test_a_logger_reentering_while_the_slave_messages_are_forwarded_sees_each_once(
        python_fmus, tmp_path):
    # three messages of the slave forwarded after one call; the logger calls fmi2GetReal on
    # the same instance at the first (which forwards the queue again): each message once
    unzipped, model, guid = _unpack(_path(python_fmus, "beam"), tmp_path / "u")
    out = run_isolated("tests.cases.fmu_cases:glue_forwarded_messages", unzipped, 3)
    assert out["initialise"] == OK and out["trigger"] == OK, out
    assert out["got"][1][:2] == ("Get", OK), out["got"]
    assert [m for m in out["messages"] if m.startswith("message")] == [
        "message 1 of the slave", "message 2 of the slave", "message 3 of the slave"], out
    assert (out["reset"], out["after"], out["after free"]) == (OK, OK, ERROR), out
