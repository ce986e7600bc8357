"""FMI 3.0 build side of the native FMUs (docs/design.md §6): modelDescription.xml, config.h
section, buildDescription.xml (pdo_fmu.fmi.model_description3, pdo_fmu.fmi.build_native).

The expectations come from the FMI 3 contract (docs/design.md §6) (value reference 0 is time, row r
of the table has r + 1, the clock is last; arrays with <Dimension>; n_modes a UInt64
structural parameter), from the interface table, from the FMI 2.0 build (same starts, units
and descriptions) and from the FMI 3.0 standard (fmpy's schema and rules). The XML tests are
fast; the build tests need the lead's fmi3_glue.c and run once it exists.
"""

import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import pytest
from fmpy.model_description import read_build_description
from fmpy.validation import validate_fmu, validate_model_description

from pdo_fmu.core.interface import TABLE, expand
from pdo_fmu.core.limits import PROFILE_POINTS, default_x0, default_xdot0
from pdo_fmu.fmi.build_native import build_native_fmus, config_header
from pdo_fmu.fmi.model_description2 import model_description_xml
from pdo_fmu.fmi.model_description3 import build_description_xml, model_description3_xml
from pdo_fmu.fmi.packaging import c_sources

HERE = Path(__file__).resolve().parent
NATIVE = HERE.parents[1] / "pdo_fmu" / "fmi" / "native"
MODELS = ("ModalBeam", "PulseController")
VARIANTS = [(model, clocks) for model in MODELS for clocks in (False, True)]


def read(tmp_path: Path, xml: bytes, name: str = "modelDescription.xml"):
    path = tmp_path / name
    path.write_bytes(xml)
    return fmpy.read_model_description(str(path), validate=True, validate_variable_names=True,
                                       validate_model_structure=True)


def by_name(md):
    return {v.name: v for v in md.modelVariables}


@pytest.mark.parametrize("n_modes", [1, 2, 5])
@pytest.mark.parametrize(("model", "clocks"), VARIANTS)
def test_fmpy_validates_the_fmi3_description(tmp_path, model, clocks, n_modes):
    md = read(tmp_path, model_description3_xml(model, n_modes, "{token}", clocks))
    assert validate_model_description(md, validate_variable_names=True,
                                      validate_model_structure=True) == []
    assert md.fmiVersion == "3.0" and md.instantiationToken == "{token}"
    assert md.coSimulation.modelIdentifier == model
    assert md.modelExchange is None and md.scheduledExecution is None


def test_controller_value_references_and_types_of_the_contract(tmp_path):
    # the contract: 0 time, row r -> r + 1 in TABLE order (Ts L sigma F0 b_pre offset y
    # impulse b, then the noise comparator_noise pulse_noise seed), the clock last;
    # Real -> Float64, Integer -> Int32
    expected = {"time": (0, "Float64"), "Ts": (1, "Float64"), "L": (2, "Int32"),
                "sigma": (3, "Int32"), "F0": (4, "Float64"), "b_pre": (5, "Int32"),
                "offset": (6, "Float64"), "y": (7, "Float64"), "impulse": (8, "Float64"),
                "b": (9, "Int32"), "comparator_noise": (10, "Float64"),
                "pulse_noise": (11, "Float64"), "seed": (12, "Int32")}
    for clocks in (False, True):
        md = read(tmp_path, model_description3_xml("PulseController", 2, "{t}", clocks))
        got = {v.name: (v.valueReference, v.type) for v in md.modelVariables}
        want = dict(expected, **({"sample": (13, "Clock")} if clocks else {}))
        assert got == want


@pytest.mark.parametrize("n_modes", [1, 3])
def test_beam_arrays_dimensions_and_structural_parameter(tmp_path, n_modes):
    md = read(tmp_path, model_description3_xml("ModalBeam", n_modes, "{t}", False))
    v = by_name(md)
    names = [row.name for row in TABLE["ModalBeam"]]
    # one variable per row; time and M first, so that fmusim 0.0.39 can read the Dimensions
    # (it resolves their valueReference while reading and crashes on a later variable)
    assert [x.name for x in md.modelVariables] == [
        "time", "n_modes", *(name for name in names if name != "n_modes")]
    assert all(v[name].valueReference == k + 1 for k, name in enumerate(names))
    m = v["n_modes"]
    assert (m.type, m.causality, m.variability, m.start) == (
        "UInt64", "structuralParameter", "fixed", str(n_modes))
    xml = model_description3_xml("ModalBeam", n_modes, "{t}", False).decode()
    assert f'start="{n_modes}" min="{n_modes}" max="{n_modes}"' in xml  # M is fixed when built
    per_mode = ("gamma", "x0", "xdot0", "x", "xdot", "v")  # gamma per mode: docs/model.md §10.2
    for name in per_mode:
        assert v[name].shape == (n_modes,)
        assert [d.valueReference for d in v[name].dimensions] == [m.valueReference]
    assert v["u"].shape == (11,) and v["u"].dimensions[0].start == 11  # the 11 profile points
    scalars = [name for name in names if name not in (*per_mode, "u")]
    assert all(v[name].shape == () for name in scalars)
    assert v["time"].causality == "independent" and v["time"].valueReference == 0
    # the beam's one Integer row is the noise seed (Int32, docs/design.md §2)
    assert {x.type for x in md.modelVariables} == {"Float64", "UInt64", "Int32"}
    assert [x.name for x in md.modelVariables if x.type == "Int32"] == ["seed"]


def test_controller_clocked_variant_as_the_contract(tmp_path):
    plain = read(tmp_path, model_description3_xml("PulseController", 2, "{t}", False))
    md = read(tmp_path, model_description3_xml("PulseController", 2, "{t}", True))
    assert plain.coSimulation.hasEventMode is False and md.coSimulation.hasEventMode is True
    v = by_name(md)
    clock = v["sample"]
    assert (clock.causality, clock.variability, clock.intervalVariability) == (
        "input", "discrete", "fixed")
    # FMI 3.0.2 §2.2.9.1 (fixed periodic clock whose interval is a fixed parameter, Ts): no
    # intervalDecimal, the importer asks fmi3GetIntervalDecimal
    assert clock.intervalDecimal is None
    assert "intervalDecimal" not in model_description3_xml("PulseController", 2, "{t}",
                                                           True).decode()
    for name in ("b", "impulse"):
        assert v[name].clocks == [clock] and v[name].variability == "discrete"
    assert v["y"].clocks is None and v["y"].variability == "continuous"
    deps = {u.variable.name: [d.name for d in u.dependencies] for u in md.outputs}
    # §2.4.9: clocked variables list their clock among the dependencies
    assert deps == {"impulse": ["sample"], "b": ["sample", "y"]}
    plain_deps = {u.variable.name: [d.name for d in u.dependencies] for u in plain.outputs}
    assert plain_deps == {"impulse": [], "b": ["y"]}
    assert md.initialUnknowns == [] and md.clockedStates == []


def test_beam_clocked_variant_as_the_contract(tmp_path):
    plain = read(tmp_path, model_description3_xml("ModalBeam", 2, "{t}", False))
    md = read(tmp_path, model_description3_xml("ModalBeam", 2, "{t}", True))
    assert "Clock" not in {v.type for v in plain.modelVariables}
    assert plain.coSimulation.hasEventMode is False and md.coSimulation.hasEventMode is True
    v = by_name(md)
    kick = v["kick"]
    assert kick.valueReference == len(TABLE["ModalBeam"]) + 1
    assert (kick.causality, kick.intervalVariability) == ("input", "triggered")
    assert v["impulse"].clocks == [kick] and v["impulse"].variability == "discrete"
    assert v["impulse"].start == "0.0"
    clocked = {x.name for x in md.modelVariables if x.clocks}
    assert clocked == {"impulse"}
    assert all(u.dependencies == [] for u in md.outputs)  # no direct feedthrough (table)


@pytest.mark.parametrize(("model", "clocks"), VARIANTS)
def test_starts_units_and_descriptions_as_the_fmi2_build(tmp_path, model, clocks):
    m = 3
    md2 = read(tmp_path, model_description_xml(model, m, "guid"), "fmi2.xml")
    md3 = read(tmp_path, model_description3_xml(model, m, "{t}", clocks))
    v2, v3 = by_name(md2), by_name(md3)
    for row in TABLE[model]:
        elements = [v2[var.name] for var in expand(model, m) if var.base == row.name]
        var = v3[row.name]
        if row.name == "n_modes":
            continue
        starts = (var.start or "").split()
        assert starts == [e.start for e in elements], row.name  # same text: repr of each double
        assert var.unit == elements[0].unit
        if row.shape == "scalar" and not (clocks and row.clocked):
            assert var.description == elements[0].description, row.name
        elif row.shape == "scalar":  # clocked: the table's text for the clocked variant
            assert var.description.startswith(row.clocked), row.name
        assert var.causality == elements[0].causality
    if model == "ModalBeam":
        # parameters from the limits module, outputs of the default model (u at 11 points)
        assert v3["x0"].start.split() == [repr(float(x)) for x in default_x0(m)]
        assert v3["xdot0"].start.split() == [repr(float(x)) for x in default_xdot0(m)]
        assert len(v3["u"].start.split()) == len(PROFILE_POINTS) == 11
        # an array's description covers its elements: i = 1 ... M, the 11 profile points
        assert v3["x"].description == "modal position x_i (element i = 1 ... M)"
        assert v3["u"].description == (
            "beam deflection u(xi = xi_k) (element k = 1 ... 11 at xi_k = "
            + ", ".join(f"{x:.1f}" for x in PROFILE_POINTS) + ")")
        assert v3["x0"].description.endswith("x0[i] <= 1e+150")
        assert v3["time"].unit == "1" and md3.unitDefinitions[0].name == "1"


def test_capability_flags(tmp_path):
    for clocks in (False, True):
        xml = model_description3_xml("ModalBeam", 2, "{t}", clocks)
        cs = read(tmp_path, xml).coSimulation
        assert cs.canHandleVariableCommunicationStepSize is True
        # fmpy reads FMI 3.0's spelling (canGetAndSetFMUState) into its FMI 2 named fields
        assert b'canGetAndSetFMUState="true"' in xml and b'canSerializeFMUState="true"' in xml
        assert cs.canGetAndSetFMUstate is True and cs.canSerializeFMUstate is True
        assert cs.providesIntermediateUpdate is False and cs.needsExecutionTool is False
        assert cs.canBeInstantiatedOnlyOncePerProcess is False
        assert cs.hasEventMode is clocks


def _variables3(header: str) -> list[tuple[str, str, int, int]]:
    body = header[header.index("VARIABLES3[N_VARIABLES3] = {"):]
    body = body[:body.index("};")]
    return [(n, k, int(f), int(c)) for n, k, f, c in
            re.findall(r'\{"([^"]+)", (KIND3_\w+), (\d+)u, (\d+)u\}', body)]


def _variables(header: str) -> list[str]:
    body = header[header.index("VARIABLES[N_VARIABLES] = {"):]
    return re.findall(r'^\s+\{"([^"]+)", TYPE_', body[:body.index("};")], flags=re.M)


@pytest.mark.parametrize(("model", "clocks"), VARIANTS)
def test_config_h_fmi3_section(tmp_path, model, clocks):
    m = 3
    header = config_header(model, m, "{t}", fmi=3, clocks=clocks)
    assert "#define FMI_MAJOR 3\n" in header and f"#define CLOCKED {int(clocks)}\n" in header
    entries = _variables3(header)
    scalars = _variables(header)
    md = read(tmp_path, model_description3_xml(model, m, "{t}", clocks))
    # the FMI 3 value reference of an entry is its index, the same as in the XML
    assert [name for name, *_ in entries] == [
        v.name for v in sorted(md.modelVariables, key=lambda v: v.valueReference)]
    assert [v.valueReference for v in md.modelVariables if v.name == entries[-1][0]] == [
        len(entries) - 1]
    assert f"#define N_VARIABLES3 {len(TABLE[model]) + 1 + clocks}\n" in header
    assert entries[0] == ("time", "KIND3_TIME", 0, 1)
    for name, kind, first, count in entries[1:]:
        if kind == "KIND3_CLOCK":
            assert (first, count) == (0, 1)
            continue
        # VARIABLES[first + k] describes element k (scalar: the row itself)
        elements = scalars[first:first + count]
        assert elements == ([name] if count == 1 and "[" not in scalars[first]
                            else [f"{name}[{k + 1}]" for k in range(count)])
        assert kind == ("KIND3_STRUCTURAL" if name == "n_modes" else "KIND3_ELEMENTS")
    assert sum(count for _, kind, _, count in entries
               if kind not in ("KIND3_TIME", "KIND3_CLOCK")) == len(scalars)
    if clocks:
        clock = entries[-1]
        assert clock[1] == "KIND3_CLOCK"
        assert f"#define VR3_CLOCK {len(entries) - 1}u" in header
        fixed = {"PulseController": 1, "ModalBeam": 0}[model]  # fixed (Ts) vs triggered
        assert f"#define CLOCK_FIXED_INTERVAL {fixed} " in header
    else:
        assert "VR3_CLOCK" not in header and "CLOCK_FIXED_INTERVAL" not in header


def test_config_h_fmi2_has_only_fmi_major():
    for model in MODELS:
        header = config_header(model, 2, "g")
        assert "#define FMI_MAJOR 2\n" in header
        for name in ("CLOCKED", "N_VARIABLES3", "VARIABLES3", "VR3_CLOCK",
                     "CLOCK_FIXED_INTERVAL"):
            assert name not in header


def test_clocks_and_fmi_are_checked():
    with pytest.raises(ValueError, match=r"clocks = True with fmi = 2 is invalid"):
        config_header("ModalBeam", 2, fmi=2, clocks=True)
    with pytest.raises(ValueError, match=r"clocks = True with fmi = 2 is invalid"):
        build_native_fmus("/nonexistent-never-created", 2, clocks=True)
    with pytest.raises(ValueError, match=r"fmi = 4 is invalid: allowed 2 or 3"):
        build_native_fmus("/nonexistent-never-created", 2, fmi=4)
    assert not Path("/nonexistent-never-created").exists()


def test_build_description_is_valid_fmi3(tmp_path):
    for model in MODELS:
        path = tmp_path / f"{model}.xml"
        path.write_bytes(build_description_xml(model))
        (config,) = read_build_description(str(path), validate=True)  # fmpy's FMI 3 schema
        assert config.modelIdentifier == model
        (files,) = config.sourceFileSets
        assert files.language == "C99" and files.includeDirectories == ["."]
        assert files.preprocessorDefinitions == []
        assert files.sourceFiles == list(c_sources(model, fmi=3))
        assert files.sourceFiles[0] == "fmi3_glue.c"
        assert files.sourceFiles[-1] == {"ModalBeam": "modal_beam.c",
                                         "PulseController": "pulse_controller.c"}[model]
        assert 'compilerOptions="-ffp-contract=off"' in path.read_text()


# ---------------------------------------------------------------- builds (need fmi3_glue.c)

needs_glue = pytest.mark.skipif(not (NATIVE / "fmi3_glue.c").exists() or shutil.which("gcc")
                                is None, reason="fmi3_glue.c (the lead's FMI 3 glue) or gcc "
                                "missing")


@pytest.fixture(scope="module")
def fmi3_builds(tmp_path_factory):
    root = tmp_path_factory.mktemp("fmi3")
    return {clocks: build_native_fmus(root / ("clocked" if clocks else "plain"), 2, fmi=3,
                                      clocks=clocks) for clocks in (False, True)}


@needs_glue
@pytest.mark.parametrize(("model", "clocks"), VARIANTS)
def test_built_fmu_validates_and_has_the_fmi3_layout(fmi3_builds, model, clocks):
    built = fmi3_builds[clocks]
    fmu = built.beam if model == "ModalBeam" else built.controller
    assert built.ssp is None
    assert validate_fmu(str(fmu)) == []
    with zipfile.ZipFile(fmu) as z:
        names = set(z.namelist())
        header = z.read("sources/config.h").decode()
        xml = z.read("modelDescription.xml").decode()
    assert f"binaries/x86_64-linux/{model}.so" in names
    assert not any(n.startswith("binaries/linux64/") for n in names)
    for name in (*c_sources(model, fmi=3), "config.h", "buildDescription.xml",
                 "fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"):
        assert f"sources/{name}" in names, name
    token = re.search(r'instantiationToken="(\{[0-9a-f-]{36}\})"', xml).group(1)
    assert f'#define MODEL_GUID "{token}"' in header
    md = fmpy.read_model_description(str(fmu))
    assert md.buildConfigurations[0].sourceFileSets[0].sourceFiles == list(
        c_sources(model, fmi=3))


@needs_glue
def test_built_binaries_export_fmi3_need_no_python_and_an_old_glibc(fmi3_builds, tmp_path):
    declared = set(re.findall(r"FMI3_Export\s+fmi3\w+TYPE\s+(fmi3\w+);",
                              (NATIVE / "include" / "fmi3Functions.h").read_text()))
    assert len(declared) == 75  # the FMI3_Export lines of the standard's header (ME, CS, SE)
    for built in fmi3_builds.values():
        for fmu in (built.beam, built.controller):
            with zipfile.ZipFile(fmu) as z:
                z.extractall(tmp_path / fmu.parent.name / fmu.stem)
            so = tmp_path / fmu.parent.name / fmu.stem / "binaries" / "x86_64-linux" / (
                fmu.stem + ".so")
            dyn = subprocess.run(["objdump", "-T", str(so)], capture_output=True, text=True,
                                 check=True).stdout
            exported = set(re.findall(r"\.text\s+\S+\s+(?:Base\s+)?(fmi3\w+)$", dyn, re.M))
            assert declared <= exported, sorted(declared - exported)
            versions = {tuple(map(int, v.split("."))) for v in
                        re.findall(r"GLIBC_([0-9.]+)", dyn)}
            assert max(versions) <= (2, 17), versions
            assert " Py" not in dyn and "python" not in subprocess.run(
                ["ldd", str(so)], capture_output=True, text=True).stdout


@needs_glue
def test_fmi3_builds_are_byte_identical_and_variants_differ(fmi3_builds, tmp_path):
    again = build_native_fmus(tmp_path / "again", 2, fmi=3, clocks=True)
    assert again.beam.read_bytes() == fmi3_builds[True].beam.read_bytes()
    assert again.controller.read_bytes() == fmi3_builds[True].controller.read_bytes()
    tokens = set()
    for built in fmi3_builds.values():
        for fmu in (built.beam, built.controller):
            tokens.add(fmpy.read_model_description(str(fmu)).instantiationToken)
    assert len(tokens) == 4  # every variant its own token


def _without_binaries(fmu: Path, dest: Path) -> Path:
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(dest, "w") as dst:
        for info in src.infolist():
            if not info.filename.startswith("binaries/"):
                dst.writestr(info, src.read(info))
    return dest


def _section(so: Path, name: str) -> bytes:
    out = so.with_suffix(name)
    subprocess.run(["objcopy", "-O", "binary", f"--only-section={name}", str(so), str(out)],
                   check=True)
    return out.read_bytes()


@needs_glue
def test_sources_and_build_description_rebuild_the_same_code(fmi3_builds, tmp_path):
    # an importer's rebuild from what the FMU carries: the SourceFiles of buildDescription.xml,
    # its language, compilerOptions, IncludeDirectory and Library, the usual shared-library
    # flags. It needs no preprocessor definition (the binary exports every FMI 3.0 function);
    # with the one of our release binaries (-DPDO_PIN_GLIBC, which only binds old glibc
    # symbol versions and so reorders the PLT) it is the very machine code of the FMU
    declared = set(re.findall(r"FMI3_Export\s+fmi3\w+TYPE\s+(fmi3\w+);",
                              (NATIVE / "include" / "fmi3Functions.h").read_text()))
    for fmu in (fmi3_builds[True].beam, fmi3_builds[False].controller):
        d = tmp_path / fmu.parent.name / fmu.stem
        with zipfile.ZipFile(fmu) as z:
            z.extractall(d)
        (config,) = read_build_description(str(d / "sources" / "buildDescription.xml"))
        (files,) = config.sourceFileSets
        options = re.search(r'compilerOptions="([^"]*)"',
                            (d / "sources" / "buildDescription.xml").read_text()).group(1)
        libraries = re.findall(r'<Library name="([^"]+)"',
                               (d / "sources" / "buildDescription.xml").read_text())
        for define in ((), ("-DPDO_PIN_GLIBC",)):
            so = d / f"rebuilt{len(define)}.so"
            subprocess.run(["gcc", f"-std={files.language.lower()}", "-O2", "-fPIC", "-shared",
                            "-fvisibility=hidden", *options.split(), *define,
                            *(f"-I{d / 'sources' / inc}" for inc in files.includeDirectories),
                            "-o", str(so), *(str(d / "sources" / f) for f in files.sourceFiles),
                            *(f"-l{lib}" for lib in libraries)], check=True, capture_output=True)
        dyn = subprocess.run(["objdump", "-T", str(d / "rebuilt0.so")], capture_output=True,
                             text=True, check=True).stdout
        assert declared <= set(re.findall(r"\s(fmi3\w+)$", dyn, re.M))
        shipped = d / "binaries" / "x86_64-linux" / f"{fmu.stem}.so"
        assert _section(d / "rebuilt1.so", ".text") == _section(shipped, ".text")


@needs_glue
@pytest.mark.slow
def test_fmpy_compile_rebuilds_from_the_build_description(fmi3_builds, tmp_path):
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed: fmpy compile needs it")
    declared = set(re.findall(r"FMI3_Export\s+fmi3\w+TYPE\s+(fmi3\w+);",
                              (NATIVE / "include" / "fmi3Functions.h").read_text()))
    for fmu in (fmi3_builds[True].beam, fmi3_builds[True].controller):
        copy = _without_binaries(fmu, tmp_path / fmu.name)
        r = subprocess.run([sys.executable, "-m", "fmpy.cli", "compile", str(copy)],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stdout + r.stderr
        d = tmp_path / fmu.stem
        with zipfile.ZipFile(copy) as z:
            z.extractall(d)
        so = d / "binaries" / "x86_64-linux" / f"{fmu.stem}.so"  # rebuilt by fmpy (CMake)
        dyn = subprocess.run(["objdump", "-T", str(so)], capture_output=True, text=True,
                             check=True).stdout
        assert declared <= set(re.findall(r"\s(fmi3\w+)$", dyn, re.M))


@needs_glue
@pytest.mark.parametrize(("model", "clocks"), VARIANTS)
def test_fmusim_reads_and_runs_each_fmi3_fmu(fmi3_builds, tmp_path, model, clocks):
    # fmusim 0.0.39, the FMI project's reference importer, reads the descriptions (it
    # crashed on a Dimension whose structural parameter was declared later) and steps each
    # FMU alone to its DefaultExperiment's stop time: 100 steps of Ts, 101 rows
    exe = Path(os.environ.get("FMUSIM", HERE.parents[1] / "build" / "tools" / "fmusim"))
    if not os.access(exe, os.X_OK):
        message = f"fmusim not found at {exe} (scripts/crosstools.sh builds it)"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)
    built = fmi3_builds[clocks]
    fmu = built.beam if model == "ModalBeam" else built.controller
    out = tmp_path / "out.csv"
    r = subprocess.run([str(exe), *(["--event-mode-used"] if clocks else []), "--output-file",
                        str(out), str(fmu)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    rows = out.read_text().splitlines()
    assert len(rows) == 1 + 101
    names = [row.name for row in TABLE[model] if row.causality == "output"]
    assert all(f'"{name}' in rows[0] for name in names)
