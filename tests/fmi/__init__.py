"""The FMI layer (pdo_fmu.fmi): builds, masters, FMUs of every backend, their robustness."""
