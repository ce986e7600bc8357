"""The physics layer (pdo_fmu.physics): parameters, the map and its kernel, energy, units."""
