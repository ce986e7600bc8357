"""The bundled core (pdo_fmu.core): modes, oscillator, beam and controller, interface table."""
