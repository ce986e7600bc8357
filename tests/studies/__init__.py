"""The studies layer (pdo_fmu.studies): analysis, sweeps, figures, fidelity, design studies."""
