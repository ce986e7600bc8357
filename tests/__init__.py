"""The test suite of pdo-fmu, grouped by what it tests (tests/README.md)."""
