"""The command line (pdo_fmu.cli), run as a user would."""
