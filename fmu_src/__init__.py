"""Sources of the two pythonfmu slaves (installed as ``pdo_fmu.fmu_sources``).

``pdo-fmu build`` copies them into the FMUs; they are not imported otherwise.
"""
