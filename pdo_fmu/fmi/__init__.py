"""The FMI side: interface generators, FMU builds (pythonfmu and native C), the SSP,
the masters (fmpy, and the compiled one: fmpy's calls from C), the verification against the
map and the cross-check files.

Imports the core and the physics, never the studies.
"""
