"""Example study specs (TOML), shipped with the package as ``pdo_fmu.examples``.

``pdo-fmu study --example tolerance --out DIR`` runs ``tolerance.toml`` from the
installed package; in a checkout the same files are ``examples/*.toml``
(``pdo-fmu study examples/tolerance.toml --out DIR``).
"""
