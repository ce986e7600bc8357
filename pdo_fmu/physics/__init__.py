"""The PDO loop as physics: parameters (eq. (14)), the closed-form map (eq. (13)),
the energy rule and the conversion from an SI cantilever (eq. (3)).

Imports the core only.
"""
