"""The compiled kernel of the map (pdo_fmu.physics.pdo_map.KERNEL) and the compiled
co-simulation master (pdo_fmu.fmi.compiled, docs/design.md §5); everything else of the
build is in pyproject.toml.

A C extension using the CPython C API and the buffer protocol only (no numpy headers at
build time), built by ``pip install`` (editable or not). ``-ffp-contract=off``: no fused
multiply-add the numpy reference does not do (bit-identical results). ``optional``: without
a C compiler the package still installs and the numpy loop runs
(tests/physics/test_map_kernel.py fails that under CI=true); without the master the fmpy
master runs. Declared here rather than in
pyproject.toml, whose ``ext-modules`` table setuptools still calls experimental.
"""

import sys

from setuptools import Extension, setup

_FMI_HEADERS = [f"pdo_fmu/fmi/native/include/fmi{v}{h}.h" for v, hs in
                (("2", ("FunctionTypes", "TypesPlatform")), ("3", ("FunctionTypes",
                                                                    "PlatformTypes")))
                for h in hs]

# depends: the noise generator it includes (core/noise.h, package data); -fno-math-errno
# changes no result (sqrt of a negative is NaN either way) and lets sqrt vectorise
setup(ext_modules=[Extension("pdo_fmu.physics._kernel", sources=["pdo_fmu/physics/_kernel.c"],
                             depends=["pdo_fmu/core/noise.h"],
                             extra_compile_args=["-O3", "-ffp-contract=off", "-fno-math-errno"],
                             optional=True),
                   # dlopen: in libc from glibc 2.34, in libdl before (and on macOS a stub)
                   Extension("pdo_fmu.fmi._master", sources=["pdo_fmu/fmi/_master.c"],
                             depends=_FMI_HEADERS, extra_compile_args=["-O2"],
                             libraries=[] if sys.platform == "win32" else ["dl"],
                             optional=True)])
