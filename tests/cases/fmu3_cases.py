"""FMI 3.0 master cases; the tests run each in a child process (tests/harness/isolated.py)."""

from __future__ import annotations

#: The CoSimResult arrays compared between the FMI 3.0 and the FMI 2.0 master.
ARRAYS = ("t", "y", "impulse", "x", "xdot", "v", "u_tip", "energy", "energy_injected",
          "energy_dissipated")


def versus_map_and_fmi2(cases, fmi3, fmi2):
    """For each (PDOParams kwargs, n_samples, substeps): the FMI 3.0 run against the map
    (tolerance 1e-12) and against the FMI 2.0 native run, array by array."""
    import numpy as np

    from pdo_fmu import PDOParams, iterate_map
    from pdo_fmu.fmi.instance import fmu_variant
    from pdo_fmu.fmi.master import cosimulate
    from pdo_fmu.fmi.verify import compare

    clocked = fmu_variant(fmi3[0]).clocked
    out = []
    for kwargs, n, k in cases:
        p = PDOParams(**kwargs)
        r3 = cosimulate(p, n, *fmi3, substeps=k)
        r2 = cosimulate(p, n, *fmi2, substeps=k)
        ticks = np.arange(len(r3.b)) % k == 0
        # the tick row each row belongs to (the clocked b is held from there)
        tick_of = (np.arange(len(r3.b)) // k) * k
        report = {
            "verification": compare(r3, iterate_map(p, n), tol=1e-12).to_dict(),
            "equal": {name: bool(np.array_equal(getattr(r3, name), getattr(r2, name)))
                      for name in ARRAYS},
            "b_at_ticks": bool(np.array_equal(r3.b[ticks], r2.b[ticks])),
            "b_everywhere": bool(np.array_equal(r3.b, r2.b)),
            "b_held": bool(np.array_equal(r3.b, r3.b[tick_of])),
            "clocked": clocked,
            "rows": len(r3.t),
        }
        if k % 2 == 0:  # every 2nd row recorded: the same rows as the full record
            r3e = cosimulate(p, n, *fmi3, substeps=k, record_every=2)
            report["record_every"] = all(
                np.array_equal(getattr(r3e, name), getattr(r3, name)[::2])
                for name in (*ARRAYS, "b"))
        out.append(report)
    return out


def cosim_with_controller_ts(beam, ctrl, ts):
    """The closed loop with the controller's Ts parameter replaced by ``ts``."""
    from pdo_fmu import PDOParams
    from pdo_fmu.fmi import master

    real = master.controller_parameters

    def wrong_ts(p):
        return {**real(p), "Ts": ts}

    master.controller_parameters = wrong_ts
    try:
        from pdo_fmu.fmi.master import cosimulate

        return cosimulate(PDOParams(), 10, beam, ctrl)
    finally:
        master.controller_parameters = real


def instance_logs(beam_path):
    """A refused parameter: the message is filed under the instance that logged it."""
    from fmpy.fmi1 import FMICallException

    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.instance import LoadedFMU, fmu_messages, live_instances
    from pdo_fmu.fmi.interface import beam_parameters

    good = LoadedFMU(beam_path, "good_one")
    good.initialize(beam_parameters(PDOParams()))
    bad = LoadedFMU(beam_path, "bad_one")
    raised = None
    try:
        bad.initialize({**beam_parameters(PDOParams()), "gamma[1]": 100.0})
    except FMICallException as err:
        raised = str(err)
    report = {"raised": raised, "bad": bad.messages(), "good": good.messages(),
              "live": sorted(live_instances())}
    bad.close()
    good.close()
    report["after"] = fmu_messages("bad_one")
    report["live_after"] = live_instances()
    return report
