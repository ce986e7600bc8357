"""Every FMI platform (pdo_fmu.fmi.platforms, docs/platforms.md): the native FMUs' binaries
rebuilt from their own sources with zig cc for x86_64/aarch64 Linux, x86_64 Windows and both
macOS architectures; what each binary needs and exports; the closed loop of each binary run
on its platform where this machine can (natively, aarch64 under qemu-user, Windows under
wine) by one C host (tests/c_host/platform_host.c) — FMI 2.0, FMI 3.0 in Step Mode and the
clocked pair through Event Mode — against the closed-form map, and the same bits and modal
states, bit for bit, on every platform.

The binaries of M = 2 are those of the FMUs that `pdo-fmu build --platforms all` writes
(tests/conftest.py::platform_fmus, also the acceptance tests of that command here); those of
M = 3 are cross-built from the FMUs' sources, once per session (zig also caches them). Under
CI=true a missing zig, wine or qemu fails these tests (`make test` installs them: the
platforms extra and scripts/platforms.sh); elsewhere they are skipped.
"""

from __future__ import annotations

import re
import shutil
import struct
import subprocess
import sys
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from pdo_fmu import PDOParams
from pdo_fmu.fmi import platforms
from pdo_fmu.fmi.binaries import FormatError, read_elf, read_macho, read_pe, write_universal
from pdo_fmu.fmi.platforms import (
    PLATFORMS,
    PrerequisiteError,
    binary_layout,
    binary_problems,
    compile_binary,
    compile_for,
    host_platform,
    parse_platforms,
)
from pdo_fmu.physics.pdo_map import iterate_map
from tests.cases.platform_cases import (
    CASES,
    MODELS,
    VARIANTS,
    build_host,
    build_library,
    hex64,
    run_host,
    spec_lines,
    unpack_sources,
)
from tests.conftest import _unavailable
from tests.harness.isolated import run_isolated

#: Where the closed loop runs here, and how (pdo_fmu.fmi.platforms.runner).
RUN = ("x86_64-linux", "aarch64-linux", "x86_64-windows")
MACOS = ("x86_64-darwin", "aarch64-darwin")
N, RECORD = 10_000, 1_000  # samples per case; states compared at n <= RECORD and at N
TOLERANCE = 1e-9           # max |dx| / max |x| against the map (pdo_fmu.fmi.verify)


# ------------------------------------------------------------------------ the table
def test_the_platform_table():
    assert platforms.PLATFORM_TUPLES == ("x86_64-linux", "aarch64-linux", "x86_64-windows",
                                         "x86_64-darwin", "aarch64-darwin")
    folders = {p.tuple: (p.fmi2_folder, p.suffix) for p in PLATFORMS.values()}
    assert folders == {"x86_64-linux": ("linux64", ".so"),
                       "aarch64-linux": ("aarch64-linux", ".so"),
                       "x86_64-windows": ("win64", ".dll"),
                       "x86_64-darwin": ("darwin64", ".dylib"),
                       "aarch64-darwin": ("darwin64", ".dylib")}
    assert binary_layout("ModalBeam", ["all"], 2) == {
        "binaries/linux64/ModalBeam.so": ("x86_64-linux",),
        "binaries/aarch64-linux/ModalBeam.so": ("aarch64-linux",),
        "binaries/win64/ModalBeam.dll": ("x86_64-windows",),
        "binaries/darwin64/ModalBeam.dylib": ("x86_64-darwin", "aarch64-darwin")}
    assert list(binary_layout("PulseController", "aarch64-darwin,x86_64-windows", 3)) == [
        "binaries/x86_64-windows/PulseController.dll",
        "binaries/aarch64-darwin/PulseController.dylib"]


def test_platform_lists_and_hosts():
    assert parse_platforms("aarch64-linux, x86_64-linux,aarch64-linux") == (
        "x86_64-linux", "aarch64-linux")
    assert parse_platforms("all") == platforms.PLATFORM_TUPLES
    assert parse_platforms(None) == (host_platform(),)
    for bad in ("x86_64-win", "linux64", ""):
        with pytest.raises(ValueError, match="allowed a comma-separated list of x86_64-linux, "
                           "aarch64-linux, x86_64-windows, x86_64-darwin, aarch64-darwin, or all"):
            parse_platforms(bad)
    with pytest.raises(ValueError, match=r"platforms = 'win64' is invalid"):
        parse_platforms("x86_64-linux,win64")
    assert host_platform("linux", "aarch64") == "aarch64-linux"
    assert host_platform("win32", "AMD64") == "x86_64-windows"
    assert host_platform("darwin", "arm64") == "aarch64-darwin"
    assert host_platform("darwin", "x86_64") == "x86_64-darwin"
    for system, machine in (("win32", "ARM64"), ("linux", "armv7l"), ("freebsd", "amd64")):
        with pytest.raises(ValueError, match="host platform = .* is not supported"):
            host_platform(system, machine)


def test_a_missing_toolchain_says_how_to_install_it(monkeypatch):
    import importlib.util

    monkeypatch.setattr(importlib.util, "find_spec", lambda name: None)
    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(PrerequisiteError, match=r"pip install 'pdo-fmu\[platforms\]'"):
        compile_for("x86_64-windows", ["a.c"], [], "a.dll")
    monkeypatch.setattr(platforms, "AARCH64_SYSROOT", Path("/nonexistent"))
    monkeypatch.setattr(platforms, "WINE64", Path("/nonexistent/wine64"))
    with pytest.raises(PrerequisiteError, match="apt-get install qemu-user libc6-arm64-cross"):
        platforms.runner("aarch64-linux")
    with pytest.raises(PrerequisiteError, match="apt-get install wine64"):
        platforms.runner("x86_64-windows")
    with pytest.raises(PrerequisiteError, match="cannot run"):
        platforms.runner("aarch64-darwin")
    with pytest.raises(ValueError, match="platform = 'win64' is invalid"):
        compile_for("win64", ["a.c"], [], "a.dll")


# ------------------------------------------------------------------ builds (per session)
@pytest.fixture(scope="session")
def toolchain():
    try:
        return platforms.zig_command()
    except PrerequisiteError as err:
        _unavailable(str(err))


@pytest.fixture(scope="session")
def fmu_sources(platform_fmus, native_fmus, fmi3_fmus, tmp_path_factory):
    """(variant, M, model) -> the unpacked FMU's Sources, with its shipped binaries: M = 2 the
    FMU of `pdo-fmu build --platforms all` (every platform), M = 3 the default build's
    (x86_64-linux only)."""
    root = tmp_path_factory.mktemp("platform_fmus")
    out = {}
    for variant, (fmi, clocked) in VARIANTS.items():
        for m in (2, 3):
            if m == 2:
                folder = platform_fmus(variant)[0]
                fmus = [folder / f"{model}.fmu" for model in MODELS]
            else:
                built = native_fmus(m) if fmi == 2 else fmi3_fmus(m, clocked)
                fmus = [built.beam, built.controller]
            for model, fmu in zip(MODELS, fmus, strict=True):
                out[variant, m, model] = unpack_sources(fmu, root / variant / f"m{m}" / model,
                                                        model, fmi, clocked, m)
    return out


def shipped(src, platform: str) -> Path | None:
    """The FMU's own binary of ``platform`` alone (not a slice of the universal darwin64
    dylib), if it has one."""
    for name, tuples in binary_layout(src.model, "all", src.fmi).items():
        if tuples == (platform,) and (src.folder.parent / name).is_file():
            return src.folder.parent / name
    return None


@pytest.fixture(scope="session")
def libraries(toolchain, fmu_sources, tmp_path_factory):
    """(platform, variant, M, model) -> binary: the FMU's own where it has one (x86_64-linux
    from gcc, the default build; M = 2 every platform of `--platforms all`), the others
    cross-built from sources/ (two at a time; equal sources, one build); zig-x86_64-linux:
    the host platform by zig, for its comparison with gcc."""
    root = tmp_path_factory.mktemp("platform_libs")
    jobs, built = {}, {}
    for key, src in fmu_sources.items():
        wanted = ["x86_64-linux", "aarch64-linux", "x86_64-windows"]
        if key[1] == 2 and key[0] in ("fmi2", "fmi3"):  # the exports checks of macOS
            wanted += MACOS
        for platform in wanted:
            own = shipped(src, platform)
            assert own is not None or platform != "x86_64-linux", key  # gcc's, every FMU
            if own is not None:
                built[(platform, *key)] = own
            else:
                jobs[(platform, *key)] = (src, platform)
        if key[:2] == ("fmi2", 2):  # zig for the host platform too
            jobs[("zig-x86_64-linux", *key)] = (src, "x86_64-linux")
    unique = {(platform, src.digest()): (src, platform) for src, platform in jobs.values()}
    with ThreadPoolExecutor(max_workers=2) as pool:
        made = dict(zip(unique, pool.map(lambda job: build_library(*job, root), unique.values()),
                        strict=True))
    built.update({key: made[platform, src.digest()] for key, (src, platform) in jobs.items()})
    return built


@pytest.fixture(scope="session")
def host_runs(libraries, fmu_sources, tmp_path_factory):
    """platform -> {(variant, case): HostResult}: every case of every variant, run by the
    host built for the platform on the platform's binaries (lazily, once per platform)."""
    root = tmp_path_factory.mktemp("platform_runs")
    cache: dict[str, dict] = {}

    def get(platform: str, libs_of: str | None = None):
        key = libs_of or platform
        if key in cache:
            return cache[key]
        try:
            platforms.runner(platform)
        except PrerequisiteError as err:
            _unavailable(str(err))
        exe = build_host(platform, root)
        lines = []
        for variant in VARIANTS:
            for name, kwargs in CASES.items():
                m = kwargs["n_modes"]
                if libs_of and (variant, m) != ("fmi2", 2):
                    continue
                libs = {model: libraries[key, variant, m, model] for model in MODELS}
                srcs = {model: fmu_sources[variant, m, model] for model in MODELS}
                lines += spec_lines(f"{variant}:{name}", kwargs, variant, libs,
                                    {model: s.token for model, s in srcs.items()}, platform,
                                    {model: s.folder.parent for model, s in srcs.items()},
                                    N, RECORD)
        spec = root / f"{key}.spec"
        spec.write_text("\n".join(lines) + "\n")
        results = run_host(platform, exe, spec)
        cache[key] = {tuple(name.split(":")): r for name, r in results.items()}
        return cache[key]

    return get


# ------------------------------------------ pdo-fmu build --platforms all (acceptance)
#: Every binary of an FMU for all platforms, by FMI major version (docs/platforms.md).
ALL_BINARIES = {2: ("binaries/linux64/{m}.so", "binaries/aarch64-linux/{m}.so",
                    "binaries/win64/{m}.dll", "binaries/darwin64/{m}.dylib"),
                3: ("binaries/x86_64-linux/{m}.so", "binaries/aarch64-linux/{m}.so",
                    "binaries/x86_64-windows/{m}.dll", "binaries/x86_64-darwin/{m}.dylib",
                    "binaries/aarch64-darwin/{m}.dylib")}


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_build_for_all_platforms_holds_every_binary_and_the_sources(
        platform_fmus, native_fmus, fmi3_fmus, variant, tmp_path):
    from fmpy.validation import validate_fmu

    folder, summary = platform_fmus(variant)  # `pdo-fmu build ... --platforms all`: exit 0
    fmi, clocked = VARIANTS[variant]
    assert (summary["fmi"], summary["clocks"], summary["native"]) == (fmi, clocked, True)
    assert summary["platforms"] == list(platforms.PLATFORM_TUPLES)
    assert (folder / "PDO.ssp").is_file() is (fmi == 2)
    default = native_fmus(2) if fmi == 2 else fmi3_fmus(2, clocked)
    for model, host_fmu in zip(MODELS, (default.beam, default.controller), strict=True):
        fmu = folder / f"{model}.fmu"
        with zipfile.ZipFile(fmu) as z, zipfile.ZipFile(host_fmu) as h:
            entries = {name: z.read(name) for name in z.namelist()}
            host = {name: h.read(name) for name in h.namelist()}
        assert sorted(n for n in entries if n.startswith("binaries/")) == sorted(
            name.format(m=model) for name in ALL_BINARIES[fmi])
        # one FMU for all: the default build's description, sources and host binary (the
        # GUID / instantiation token too), and the other platforms' binaries
        assert {n: data for n, data in entries.items()
                if not n.startswith("binaries/") or n in host} == host
        for name, tuples in binary_layout(model, "all", fmi).items():
            path = tmp_path / variant / name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(entries[name])
            assert binary_problems(tuples, path, fmi) == [], (variant, name)
        xml = entries["modelDescription.xml"].decode()
        if fmi == 2:
            files = re.findall(r'<File name="([^"]+)"', xml)
        else:
            files = re.findall(r'<SourceFile name="([^"]+)"',
                               entries["sources/buildDescription.xml"].decode())
        assert len(files) >= 5 and all(f"sources/{f}" in entries for f in files)
        assert "sources/config.h" in entries
        assert validate_fmu(str(fmu)) == [], fmu


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["fmi3", "fmi3-clocked"])
def test_fmpy_compile_rebuilds_a_working_fmu_from_the_sources_alone(platform_fmus, variant,
                                                                  tmp_path):
    # a source-code FMU: every binary removed, fmpy compile (CMake, the host's C compiler,
    # buildDescription.xml alone) builds the host's again and the closed loop has the map's
    # bits (FMI 2.0: tests/fmi/test_native.py::test_rebuild_from_sources_with_fmpy_compile)
    if shutil.which("cmake") is None:
        _unavailable("cmake is not installed: fmpy compile needs it")
    folder, _ = platform_fmus(variant)
    fmus = []
    for model in MODELS:
        copy = tmp_path / f"{model}.fmu"
        with zipfile.ZipFile(folder / f"{model}.fmu") as src, zipfile.ZipFile(copy, "w") as dst:
            for info in src.infolist():
                if not info.filename.startswith("binaries/"):
                    dst.writestr(info, src.read(info))
        r = subprocess.run([sys.executable, "-m", "fmpy.cli", "compile", str(copy)],
                           capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stdout + r.stderr
        with zipfile.ZipFile(copy) as z:
            assert [n for n in z.namelist() if n.startswith("binaries/")
                    and not n.endswith("/")] == [f"binaries/x86_64-linux/{model}.so"]
        fmus.append(str(copy))
    p = PDOParams(**CASES["m2_s-_L2"])
    result = run_isolated("pdo_fmu.fmi.verify:verify", p, 2000, *fmus)[0]
    assert result.ok and result.bit_mismatches == 0, result.report()


# ----------------------------------------------------------- what each binary needs
def test_every_binary_needs_only_the_system_and_exports_every_fmi_function(libraries):
    checked = set()
    for (platform, variant, _m, _model), path in libraries.items():
        plat = platform.removeprefix("zig-")
        fmi = VARIANTS[variant][0]
        assert binary_problems(plat, path, fmi) == [], (platform, variant, path)
        checked.add(plat)
    assert checked == set(PLATFORMS)
    # the checks can fail: a binary for another machine, an FMI 3.0 binary as FMI 2.0
    a64 = libraries["aarch64-linux", "fmi2", 2, "ModalBeam"]
    assert binary_problems("x86_64-linux", a64, 2)[0] == "machine aarch64, not x86_64"
    dll = libraries["x86_64-windows", "fmi3", 2, "ModalBeam"]
    missing = binary_problems("x86_64-windows", dll, 2)[-1]
    assert missing.startswith("does not export fmi2CancelStep, ") and " fmi2DoStep," in missing
    mac = libraries["aarch64-darwin", "fmi2", 2, "ModalBeam"]
    assert binary_problems("x86_64-darwin", mac, 2) == ["architectures ['aarch64'], not "
                                                        "['x86_64']"]


def test_the_checks_see_a_foreign_dll_and_a_new_glibc(toolchain, tmp_path):
    # a DLL importing another DLL than the system's, and a Linux library needing glibc 2.29
    # (exp got a new symbol version there): both are refused
    (tmp_path / "dep.c").write_text("__declspec(dllexport) int dep(void) { return 1; }\n")
    (tmp_path / "uses.c").write_text("__declspec(dllimport) int dep(void);\n"
                                     "__declspec(dllexport) int f(void) { return dep(); }\n")
    zig = [*toolchain, "cc", "-target", "x86_64-windows-gnu", "-shared", "-s"]
    subprocess.run([*zig, "-o", "dep.dll", "dep.c"], cwd=tmp_path, check=True)
    subprocess.run([*zig, "-o", "uses.dll", "uses.c", "-L.", "-ldep"], cwd=tmp_path, check=True)
    assert read_pe(tmp_path / "uses.dll").imports["dep.dll"] == ("dep",)
    assert "imports dep.dll" in binary_problems("x86_64-windows", tmp_path / "uses.dll", 2)
    (tmp_path / "new.c").write_text("#include <math.h>\ndouble f(double x) { return exp(x); }\n")
    subprocess.run(["gcc", "-shared", "-fPIC", "-o", "new.so", "new.c", "-lm"], cwd=tmp_path,
                   check=True)  # the host's glibc (2.36 on Debian 12): exp@GLIBC_2.29
    elf = read_elf(tmp_path / "new.so")
    assert elf.glibc_max() == (2, 29) and "libm.so.6" in elf.needed
    assert "needs GLIBC_2.29, above GLIBC_2.17" in binary_problems("x86_64-linux",
                                                                  tmp_path / "new.so", 2)


@pytest.mark.parametrize("tool", ["readelf", "objdump", "llvm-nm"])
def test_the_readers_agree_with_binutils_and_llvm(libraries, tool):
    # independent readers of the same files, where this machine has them
    exe = shutil.which(tool) or shutil.which(f"{tool}-14")
    if exe is None:
        pytest.skip(f"{tool} is not installed")
    if tool == "readelf":
        for platform in ("aarch64-linux", "x86_64-linux"):
            so = libraries[platform, "fmi3", 2, "ModalBeam"]
            text = subprocess.run([exe, "-V", "-d", "--dyn-syms", "-W", str(so)],
                                  capture_output=True, text=True, check=True).stdout
            info = read_elf(so)
            assert info.versions == set(re_findall(r"Name: (\S+)  Flags", text))
            assert info.needed == tuple(re_findall(r"\(NEEDED\)\s+Shared library: \[(.+?)\]",
                                                   text))
            assert {n for n in info.exports if n.startswith("fmi3")} == set(
                re_findall(r"\sGLOBAL DEFAULT\s+\d+ (fmi3\w+)", text))
    elif tool == "objdump":
        dll = libraries["x86_64-windows", "fmi2", 3, "ModalBeam"]
        text = subprocess.run([exe, "-p", str(dll)], capture_output=True, text=True,
                              check=True).stdout
        assert list(read_pe(dll).imports) == re_findall(r"DLL Name: (\S+)", text)
        assert {n for n in read_pe(dll).exports} == set(
            re_findall(r"^\s+\[\s*\d+\] (fmi2\w+)$", text))
    else:
        for platform in MACOS:
            dylib = libraries[platform, "fmi3", 2, "PulseController"]
            text = subprocess.run([exe, "--extern-only", "--defined-only", str(dylib)],
                                  capture_output=True, text=True, check=True).stdout
            (thin,) = read_macho(dylib)
            assert {n for n in thin.exports if n.startswith("fmi3")} == {
                s[1:] for s in re_findall(r" T (_fmi3\w+)$", text)}


def re_findall(pattern: str, text: str) -> list[str]:
    return re.findall(pattern, text, re.M)


def test_the_darwin64_dylib_is_universal(toolchain, fmu_sources, libraries, tmp_path):
    src = fmu_sources["fmi2", 2, "ModalBeam"]
    fat = compile_binary(MACOS, [src.folder / f for f in src.files], [src.folder],
                         tmp_path / "darwin64" / "ModalBeam.dylib", flags=["-Wall", "-Wextra"])
    assert binary_problems(MACOS, fat, 2) == []
    data = fat.read_bytes()
    # the darwin64 dylib of `pdo-fmu build --native --platforms all` is this very file
    assert (src.folder.parent / "binaries" / "darwin64" / "ModalBeam.dylib").read_bytes() == data
    magic, count = struct.unpack_from(">II", data)
    assert (magic, count) == (0xCAFEBABE, 2)
    slices = read_macho(fat)
    assert [(s.arch, s.cputype, s.align) for s in slices] == [
        ("x86_64", 0x01000007, 12), ("aarch64", 0x0100000C, 14)]
    for s, platform in zip(slices, MACOS, strict=True):
        assert s.offset % (1 << s.align) == 0 and s.minos == platforms.MACOS_MIN
        thin = libraries[platform, "fmi2", 2, "ModalBeam"].read_bytes()
        assert data[s.offset:s.offset + s.size] == thin  # each slice is the thin dylib
    assert slices[0].offset + slices[0].size <= slices[1].offset
    if shutil.which("file"):
        out = subprocess.run(["file", "-b", str(fat)], capture_output=True, text=True).stdout
        assert "universal binary with 2 architectures" in out and "arm64" in out
    lipo = shutil.which("llvm-lipo") or shutil.which("llvm-lipo-14")
    if lipo:
        info = subprocess.run([lipo, "-info", str(fat)], capture_output=True, text=True,
                              check=True).stdout
        assert info.split(":")[-1].split() == ["x86_64", "arm64"]
    with pytest.raises(FormatError, match="two of one architecture"):
        write_universal([libraries["aarch64-darwin", "fmi2", 2, "ModalBeam"]] * 2,
                        tmp_path / "bad.dylib")
    with pytest.raises(FormatError, match="not a thin 64-bit Mach-O"):
        write_universal([libraries["aarch64-linux", "fmi2", 2, "ModalBeam"]],
                        tmp_path / "bad.dylib")
    with pytest.raises(ValueError, match="the macOS tuples of a universal dylib"):
        compile_binary(["x86_64-linux", "aarch64-linux"], [], [], tmp_path / "x.so")


def test_cross_builds_are_reproducible(toolchain, fmu_sources, libraries, tmp_path):
    # the same sources in another folder give the same bytes (no path, time stamp or PDB);
    # for M = 2 the binaries compared with are those `pdo-fmu build --platforms all` shipped
    for platform, key in (("x86_64-windows", ("fmi3-clocked", 3, "ModalBeam")),
                          ("aarch64-linux", ("fmi3-clocked", 3, "ModalBeam")),
                          ("x86_64-windows", ("fmi2", 2, "ModalBeam")),
                          ("aarch64-darwin", ("fmi3", 2, "PulseController"))):
        src = fmu_sources[key]
        place = tmp_path / platform / src.digest()
        copy = place / "elsewhere"
        shutil.copytree(src.folder, copy)
        again = compile_for(platform, [copy / f for f in src.files], [copy],
                            place / f"{src.model}{PLATFORMS[platform].suffix}",
                            flags=["-Wall", "-Wextra"])
        assert again.read_bytes() == libraries[(platform, *key)].read_bytes(), platform


# ------------------------------------------------------------------- run, don't just build
def _map(kwargs: dict):
    p = PDOParams(**kwargs)
    traj = iterate_map(p, N)
    return p, traj


@pytest.mark.parametrize("platform", RUN)
def test_the_closed_loop_on_each_platform_matches_the_map(host_runs, platform):
    results = host_runs(platform)
    assert len(results) == len(VARIANTS) * len(CASES)
    for name, kwargs in CASES.items():
        p, traj = _map(kwargs)
        v_map = traj.v_pre()
        for variant in VARIANTS:
            r = results[variant, name]
            assert r.bits.shape == (N + 1,)
            wrong = np.flatnonzero(r.bits != traj.bits)
            assert wrong.size == 0, (platform, variant, name, wrong[:5])
            ns = sorted(r.rows)
            assert ns == [*range(RECORD + 1), N]
            x = np.array([r.rows[n][0] for n in ns])
            v = np.array([r.rows[n][2] for n in ns])
            dx = np.max(np.abs(x - traj.x[ns])) / np.max(np.abs(traj.x[ns]))
            dv = np.max(np.abs(v - v_map[ns])) / np.max(np.abs(v_map[ns]))
            assert dx <= TOLERANCE and dv <= TOLERANCE, (platform, variant, name, dx, dv)
            if VARIANTS[variant][1]:  # the clocked controller's period is Ts
                assert r.interval.split()[0] == hex64(p.Ts)


def test_the_same_bits_and_states_on_every_platform(host_runs):
    runs = {platform: host_runs(platform) for platform in RUN}
    reference = runs["x86_64-linux"]
    for platform, results in runs.items():
        for key, r in results.items():
            # bits, x, xdot and v at n <= 1000 and n = 10^4, as IEEE 754 hex
            assert r.text == reference[key].text, (platform, key)
    # and the three variants agree with one another (the same operations, design §6)
    for name in CASES:
        texts = {variant: "\n".join(line for line in reference[variant, name].text.splitlines()
                                    if not line.startswith("interval"))
                 for variant in VARIANTS}
        assert len(set(texts.values())) == 1, name


@pytest.mark.parametrize("platform", RUN)
def test_state_corruption_is_refused_and_states_restore_fresh_instances_on_each_platform(
        libraries, fmu_sources, tmp_path, platform):
    # the state cases of tests/fmi/test_robustness.py, by each platform's binaries under
    # the platform host (flips 1): after a short loop, every bit of each FMU's serialised
    # state flipped in turn is refused with a log line, the good bytes still restore the
    # instance, and restore a fresh one (docs/robustness.md)
    try:
        platforms.runner(platform)
    except PrerequisiteError as err:
        _unavailable(str(err))
    exe = build_host(platform, tmp_path)
    name, kwargs = "m2_s+_L0", CASES["m2_s+_L0"]
    lines = []
    for variant in VARIANTS:
        libs = {model: libraries[platform, variant, 2, model] for model in MODELS}
        srcs = {model: fmu_sources[variant, 2, model] for model in MODELS}
        case = spec_lines(f"{variant}:{name}", kwargs, variant, libs,
                          {model: s.token for model, s in srcs.items()}, platform,
                          {model: s.folder.parent for model, s in srcs.items()}, 20, 0)
        lines += [*case[:-1], "flips 1", case[-1]]
    spec = tmp_path / "flips.spec"
    spec.write_text("\n".join(lines) + "\n")
    results = run_host(platform, exe, spec)
    assert len(results) == len(VARIANTS)
    for variant in VARIANTS:
        flips = [line.split()[1:] for line in results[f"{variant}:{name}"].text.splitlines()
                 if line.startswith("flips ")]
        assert [role for role, *_ in flips] == ["beam", "ctrl"], (platform, variant, flips)
        for role, bits, accepted, unlogged, restored in flips:
            assert int(bits) >= 8 * 200, (platform, variant, role, bits)
            assert (accepted, unlogged, restored) == ("0", "0", "0"), (platform, variant, role)
        # the state in an instance that was only instantiated: restored (status 0) and
        # carrying on, the beam's y and the controller's impulse the same bits as the
        # instance it came from, before and after one more step
        fresh = [line.split()[1:] for line in results[f"{variant}:{name}"].text.splitlines()
                 if line.startswith("fresh ")]
        assert fresh == [["beam", "0", "1"], ["ctrl", "0", "1"]], (platform, variant, fresh)


def test_zig_and_gcc_builds_of_the_host_platform_agree(host_runs):
    # the x86_64-linux binaries cross-built by zig (clang) run the same bits as gcc's
    zig = host_runs("x86_64-linux", libs_of="zig-x86_64-linux")
    gcc = host_runs("x86_64-linux")
    assert zig and all(r.text == gcc[key].text for key, r in zig.items())
