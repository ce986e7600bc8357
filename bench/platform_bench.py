"""µs per closed-loop step of the native pair on each platform this machine runs (called by
run_bench.py; information, not a target: docs/platforms.md).

x86_64-linux natively, x86_64-windows under wine, aarch64-linux under qemu-aarch64
(pdo_fmu.fmi.platforms.runner): the FMUs of ``builds.build(..., platforms=...)`` (M = 2,
FMI 2.0, FMI 3.0 plain and clocked), their binaries run by the C host of the tests
(tests/c_host/platform_host.c, built for the platform as the tests build it), the paper's
Fig. 4 case; the host's own timing of its loop (no start-up, no loading), best of
``repeat`` runs. A platform this machine cannot run (no zig, wine or qemu) is listed under
``unavailable`` with the reason.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # the repository root: tests.cases

#: The platforms whose programs this machine runs (natively, under wine, under qemu).
RUN = ("x86_64-linux", "x86_64-windows", "aarch64-linux")
#: The case: Fig. 4 of the paper (M = 2, f1 = 0.19, the defaults otherwise).
CASE = {"n_modes": 2, "f1": 0.19}


def run(n: int, repeat: int = 3, platforms: tuple[str, ...] = RUN) -> dict[str, object]:
    """The figures: ``us_per_step[platform][variant]``, ``how[platform]``, ``unavailable``."""
    from pdo_fmu.fmi.builds import build
    from pdo_fmu.fmi.platforms import (
        PLATFORMS,
        PrerequisiteError,
        binary_layout,
        host_platform,
        runner,
        zig_command,
    )
    from tests.cases.platform_cases import (
        MODELS,
        VARIANTS,
        build_host,
        run_host,
        spec_lines,
        unpack_sources,
    )

    out: dict[str, dict] = {"us_per_step": {}, "how": {}, "unavailable": {}}
    usable = []
    for platform in platforms:
        try:
            runner(platform)
            if platform != host_platform():
                zig_command(f"--platforms {platform}")
            usable.append(platform)
        except PrerequisiteError as err:
            out["unavailable"][platform] = str(err)
    with tempfile.TemporaryDirectory(prefix="pdo_fmu_platform_bench_") as tmp:
        root = Path(tmp)
        sources = {}
        for variant, (fmi, clocked) in VARIANTS.items():
            built = build(root / variant, CASE["n_modes"], backend="native", fmi=fmi,
                          clocks=clocked, platforms=usable)
            for model, fmu in zip(MODELS, (built.beam, built.controller), strict=True):
                sources[variant, model] = unpack_sources(fmu, root / variant / model, model,
                                                         fmi, clocked, CASE["n_modes"])
        for platform in usable:
            exe = build_host(platform, root)
            lines = []
            for variant, (fmi, _clocked) in VARIANTS.items():
                srcs = {model: sources[variant, model] for model in MODELS}
                libs = {model: src.folder.parent / next(iter(binary_layout(model, [platform],
                                                                           fmi)))
                        for model, src in srcs.items()}
                lines += spec_lines(variant, CASE, variant, libs,
                                    {model: s.token for model, s in srcs.items()}, platform,
                                    {model: s.folder.parent for model, s in srcs.items()},
                                    n, 0)
            spec = root / f"{platform}.spec"
            spec.write_text("\n".join(lines) + "\n")
            best: dict[str, float] = {}
            for _ in range(repeat):
                for variant, result in run_host(platform, exe, spec).items():
                    best[variant] = min(result.us_per_step, best.get(variant, float("inf")))
            out["us_per_step"][platform] = best
            out["how"][platform] = PLATFORMS[platform].checked
    return {"steps": n, "repeat": repeat, "case": CASE, **out}


if __name__ == "__main__":
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 200_000
    print(json.dumps(run(steps, int(sys.argv[2]) if len(sys.argv) > 2 else 3)))
