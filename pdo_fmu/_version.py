"""The version of pdo-fmu, written once: the package, the FMU builds and the CLI import it."""

__version__ = "0.1.0"
