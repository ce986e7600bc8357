"""Functions the tests run in a child process (tests.harness.isolated): they load FMUs."""
