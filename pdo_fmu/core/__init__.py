"""The numpy-only core bundled into the FMUs: modes, oscillator, limits, beam, controller, noise.

Everything here imports only the standard library, numpy and this package
(``tests/project/test_architecture.py`` enforces it): ``pdo-fmu build`` copies this
folder as a whole into every pythonfmu FMU, whose host may have nothing else.
The interface table of the FMUs (:mod:`.interface`) lives here for that reason.
"""

import os as _os


def serve_from(slave_file: str) -> None:
    """Let this package import its modules from the FMU whose slave is ``slave_file`` too.

    pythonfmu 0.7 runs every FMU of a process in one interpreter and reuses a
    package already imported. When the FMU that first imported this bundled core
    has been freed, its unpack folder is gone, and a later FMU of the same build
    (same package name) could not import a module not yet loaded. Each slave
    therefore adds its own copy of the core (``<resources>/<package>/``) to the
    package's search path before importing from it (docs/design.md §2).
    """
    folder = _os.path.join(_os.path.dirname(_os.path.abspath(slave_file)), __name__)
    if _os.path.isdir(folder) and folder not in __path__:
        __path__.insert(0, folder)
