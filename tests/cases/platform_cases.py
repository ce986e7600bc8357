"""Helpers of tests/fmi/test_platforms.py: the cases, the FMUs' sources, the cross-built C host
(tests/c_host/platform_host.c) and its SPEC and output (docs/platforms.md)."""

from __future__ import annotations

import hashlib
import os
import re
import struct
import subprocess
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pdo_fmu import PDOParams
from pdo_fmu.core.interface import expand
from pdo_fmu.fmi.interface import parameter_values
from pdo_fmu.fmi.model_description3 import variables3
from pdo_fmu.fmi.platforms import PLATFORMS, compile_for, runner, zig_command

TESTS = Path(__file__).resolve().parents[1]
HOST_C = TESTS / "c_host" / "platform_host.c"
INCLUDE = TESTS.parent / "pdo_fmu" / "fmi" / "native" / "include"
MODELS = ("ModalBeam", "PulseController")
#: The FMU variants: (FMI major version, clocked).
VARIANTS = {"fmi2": (2, False), "fmi3": (3, False), "fmi3-clocked": (3, True)}

#: M = 2 and 3, sigma = +-1, L = 0 and 2, off-tip xi_s / xi_a; then the finite pulse and
#: per-mode damping (docs/model.md §10), with and without a pre-history.
CASES: dict[str, dict] = {}
for _m, _f1 in ((2, 0.19), (3, 0.27)):
    for _sigma in (1, -1):
        for _L in (0, 2):
            CASES[f"m{_m}_s{'+' if _sigma > 0 else '-'}_L{_L}"] = dict(
                n_modes=_m, f1=_f1, sigma=_sigma, L=_L, xi_s=0.83, xi_a=0.71,
                b_pre=-1 if _L else 0)
CASES["m2_pulse_gamma"] = dict(n_modes=2, f1=0.19, L=1, xi_s=0.9, xi_a=0.75, pulse_width=0.3,
                               gamma=(0.004, 0.03))
CASES["m3_pulse_gamma"] = dict(n_modes=3, f1=0.27, sigma=-1, L=2, xi_s=0.83, xi_a=0.71,
                               b_pre=1, pulse_width=0.45, gamma=(0.05, 0.2, 0.4))
# the noise (docs/model.md §11.4): noise.h and the thermal factor give the same draws everywhere
CASES["m2_noise"] = dict(n_modes=2, f1=0.19, L=1, xi_s=0.9, kT=1e-8, comparator_noise=1e-3,
                         pulse_noise=0.2, seed=2**31 - 1)
CASES["m3_noise_pulse_gamma"] = dict(n_modes=3, f1=0.27, sigma=-1, pulse_width=0.45,
                                     gamma=(0.05, 0.2, 0.4), kT=1e-6, comparator_noise=1e-3,
                                     pulse_noise=0.1, seed=12345)


def hex64(value: float) -> str:
    return struct.pack(">d", float(value)).hex()


def unhex64(text: str) -> float:
    return struct.unpack(">d", bytes.fromhex(text))[0]


@dataclass(frozen=True)
class Sources:
    """The sources/ of one FMU (what its binary is rebuilt from) and its token."""

    model: str
    fmi: int
    clocked: bool
    n_modes: int
    folder: Path
    files: tuple[str, ...]   #: the C files of SourceFiles / buildDescription.xml
    token: str

    def digest(self) -> str:
        """Of every source file: equal sources give one binary (the controller's do not
        depend on M)."""
        h = hashlib.sha256()
        for f in sorted(self.folder.iterdir()):
            h.update(f.name.encode() + b"\0" + f.read_bytes())
        return h.hexdigest()[:16]


def unpack_sources(fmu: Path, into: Path, model: str, fmi: int, clocked: bool,
                   n_modes: int) -> Sources:
    """Extract the FMU; the C files named by its own description (FMI 2.0: SourceFiles,
    FMI 3.0: sources/buildDescription.xml) and its GUID / instantiationToken."""
    with zipfile.ZipFile(fmu) as z:
        z.extractall(into)
    xml = (into / "modelDescription.xml").read_text()
    if fmi == 2:
        files = re.findall(r'<File name="([^"]+)"', xml)
        token = re.search(r'guid="([^"]+)"', xml).group(1)
    else:
        build = (into / "sources" / "buildDescription.xml").read_text()
        files = re.findall(r'<SourceFile name="([^"]+)"', build)
        token = re.search(r'instantiationToken="([^"]+)"', xml).group(1)
    return Sources(model, fmi, clocked, n_modes, into / "sources", tuple(files), token)


def build_library(src: Sources, platform: str, out_dir: Path) -> Path:
    """The FMU's binary for ``platform`` from its sources alone (pdo_fmu.fmi.platforms)."""
    out = out_dir / platform / src.digest() / f"{src.model}{PLATFORMS[platform].suffix}"
    if not out.exists():
        compile_for(platform, [src.folder / f for f in src.files], [src.folder], out,
                    flags=["-Wall", "-Wextra"])
    return out


def build_host(platform: str, out_dir: Path) -> Path:
    """tests/c_host/platform_host.c for ``platform``: the host's gcc for x86_64-linux, zig cc
    for the others (the toolchain of the FMUs)."""
    exe = out_dir / f"platform_host-{platform}{'.exe' if platform.endswith('windows') else ''}"
    common = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{INCLUDE}"]
    posix = ["-D_POSIX_C_SOURCE=199309L"]
    if platform == "x86_64-linux":
        cmd = ["gcc", *common, *posix, "-o", str(exe), str(HOST_C), "-ldl"]
    elif platform == "x86_64-windows":
        cmd = [*zig_command(), "cc", "-target", PLATFORMS[platform].zig_target, *common, "-s",
               "-o", str(exe), str(HOST_C)]
    else:
        cmd = [*zig_command(), "cc", "-target", PLATFORMS[platform].zig_target, *common,
               *posix, "-s", "-o", str(exe), str(HOST_C), "-ldl"]
    subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=out_dir)
    return exe


def _path_for(platform: str, path: Path) -> str:
    """A path as the host program of ``platform`` sees it (wine: drive Z: is /)."""
    return "Z:" + str(path).replace("/", "\\") if platform.endswith("windows") else str(path)


def _uri_for(platform: str, folder: Path) -> str:
    """The resource location an importer passes: FMI 2.0 a file URI (on Windows of the drive
    path, as fmpy writes it), FMI 3.0 a path."""
    return ("file:///Z:" + str(folder) if platform.endswith("windows")
            else "file://" + str(folder))


def spec_lines(name: str, kwargs: dict, variant: str, libs: dict[str, Path],
               tokens: dict[str, str], platform: str, folders: dict[str, Path],
               n: int, record: int, k: int = 1) -> list[str]:
    """The SPEC of one case for tests/c_host/platform_host.c: the parameters of
    pdo_fmu.fmi.interface.parameter_values, the value references of the interface table
    (FMI 2.0: pdo_fmu.core.interface.expand; FMI 3.0: model_description3.variables3)."""
    fmi, clocked = VARIANTS[variant]
    p = PDOParams(**kwargs)
    m = p.n_modes
    lines = [f"case {name}", f"fmi {fmi}", f"clocked {int(clocked)}", f"m {m}", f"n {n}",
             f"k {k}", f"record {record}", f"ts {hex64(p.Ts)}"]
    for role, model in zip(("beam", "ctrl"), MODELS, strict=True):
        lines += [f"lib {role} {_path_for(platform, libs[model])}",
                  f"token {role} {tokens[model]}"]
        res = folders[model] / "resources"
        sep = "\\" if platform.endswith("windows") else "/"
        lines.append(f"resources {role} " + (_uri_for(platform, res) if fmi == 2 else
                                             _path_for(platform, res) + sep))
        values = parameter_values(model, p)
        if fmi == 2:
            table = {v.name: v for v in expand(model, m)}
            for key, value in values.items():
                kind = "r" if table[key].row.type == "Real" else "i"
                text = hex64(value) if kind == "r" else str(int(value))
                lines.append(f"set {role} {kind} {table[key].value_reference} 1 {text}")
            vr = {v.name: v.value_reference for v in table.values()}
            first = {base: vr[f"{base}[1]"] for base in ("x", "xdot", "v") if f"{base}[1]" in vr}
        else:
            vars3 = {v.name: v for v in variables3(model, m, clocked)}
            arrays: dict[str, list] = {}
            for key, value in values.items():
                arrays.setdefault(key.partition("[")[0], []).append(value)
            for base, vals in arrays.items():
                var = vars3[base]
                kind = "r" if var.row.type == "Real" else "i"
                texts = [hex64(v) if kind == "r" else str(int(v)) for v in vals]
                lines.append(f"set {role} {kind} {var.value_reference} {len(vals)} "
                             + " ".join(texts))
            vr = {name3: v.value_reference for name3, v in vars3.items()}
            first = {base: vr[base] for base in ("x", "xdot", "v") if base in vr}
            if clocked:
                clock = next(v for v in vars3.values() if v.kind == "clock")
                lines.append(f"vr {role}_clock {clock.value_reference}")
        if role == "beam":
            lines += [f"vr beam_y {vr['y']}", f"vr beam_impulse {vr['impulse']}",
                      f"vr beam_x {first['x']}", f"vr beam_xdot {first['xdot']}",
                      f"vr beam_v {first['v']}"]
        else:
            lines += [f"vr ctrl_y {vr['y']}", f"vr ctrl_impulse {vr['impulse']}",
                      f"vr ctrl_b {vr['b']}"]
    return [*lines, "run"]


@dataclass(frozen=True)
class HostResult:
    """One case as the host printed it."""

    text: str                     #: everything but the timing: compared across platforms
    bits: np.ndarray              #: +-1, n = 0 ... N
    rows: dict[int, np.ndarray]   #: n -> (3, M): x, xdot, v
    interval: str | None
    us_per_step: float


def parse_output(stdout: str) -> dict[str, HostResult]:
    out: dict[str, HostResult] = {}
    for block in re.findall(r"^case .*?^end$", stdout, re.M | re.S):
        lines = block.splitlines()
        name = lines[0].split()[1]
        kept, rows, bits, interval, us = [], {}, None, None, float("nan")
        for line in lines[1:-1]:
            word, _, rest = line.partition(" ")
            if word == "us_per_step":
                us = float(rest)
                continue
            kept.append(line)
            if word == "bits":
                bits = np.where(np.frombuffer(rest.encode(), np.uint8) == ord("1"), 1, -1)
            elif word == "row":
                n, *values = rest.split()
                rows[int(n)] = np.array([unhex64(v) for v in values]).reshape(3, -1)
            elif word == "interval":
                interval = rest
        out[name] = HostResult("\n".join(kept), bits, rows, interval, us)
    return out


def run_host(platform: str, exe: Path, spec: Path, timeout: float = 900) -> dict[str, HostResult]:
    """Run the host of ``platform`` on ``spec`` where this machine can (runner)."""
    prefix, extra = runner(platform)
    env = {**os.environ, **extra}
    proc = subprocess.run([*prefix, _path_for(platform, exe) if prefix and platform.endswith(
        "windows") else str(exe), _path_for(platform, spec)], capture_output=True, text=True,
        env=env, timeout=timeout)
    if proc.returncode != 0:
        raise AssertionError(f"the {platform} host failed ({proc.returncode}):\n"
                             f"{proc.stderr[-4000:]}")
    return parse_output(proc.stdout)
