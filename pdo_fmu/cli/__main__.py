"""``python -m pdo_fmu.cli``: the ``pdo-fmu`` command."""

import sys

from . import main

sys.exit(main())
