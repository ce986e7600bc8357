"""The FMI side: interface generators, FMU builds (pythonfmu and native C), the SSP,
the fmpy master, its verification against the map and the cross-check files.

Imports the core and the physics, never the studies.
"""
