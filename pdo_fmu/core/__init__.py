"""The numpy-only core bundled into the FMUs: modes, exact oscillator, limits, beam, controller.

Everything here imports only the standard library, numpy and this package
(``tests/test_architecture.py`` enforces it): ``pdo-fmu build`` copies this
folder as a whole into every pythonfmu FMU, whose host may have nothing else.
The interface table of the FMUs (:mod:`.interface`) lives here for that reason.
"""
