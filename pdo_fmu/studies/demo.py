"""The paper's two cases (Figs. 4 and 5), end to end through the FMU co-simulation.

γ = 0.005, ξs = ξa = 1, M = 2, f₁ = 0.19 (Fig. 4) and f₁ = 0.024 (Fig. 5),
σ = +1 (the sign that sustains these oscillations, docs/findings/loop-sign.md), L = 0,
from rest (x₀ = 0: the quantiser's sgn(0) = +1 fires the first pulse). Each
case runs through the two FMUs with the master (compiled where it is built, else fmpy:
the same results), is verified against the closed-form map, and is drawn like the
paper's figures. The f₁ = 0.024 case is
bistable; the summary also reports, from the map, where the default start
x₀ = (1e−3, 0) ends up.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np

from ..core.limits import default_x0
from ..fmi.verify import compare
from ..physics.params import PAPER_F1, paper_params
from ..physics.pdo_map import iterate_map, iterate_map_batch
from .analysis import dominant_mode, loop_state, steady_amplitude
from .figures import plot_limit_cycles_and_profile
from .files import atomic_write

__all__ = ["PAPER_CASES", "paper_params", "run_demo"]

#: name → (f₁, samples to run: several decay times 1/(1−α) beyond the transient)
PAPER_CASES = {
    "fig4": (PAPER_F1["fig4"], 40_000),
    "fig5": (PAPER_F1["fig5"], 120_000),
}


def run_demo(out: str | Path = "out", scale: float = 1.0,
             fmu_dir: str | Path | None = None) -> dict[str, object]:
    """Run both cases through the FMUs; write ``fig4.png``, ``fig5.png``, ``summary.json``.

    Parameters
    ----------
    out : path
        Output folder.
    scale : float
        Factor on the number of samples of each case (1 = as in ``PAPER_CASES``).
    fmu_dir : path, optional
        Folder with ``ModalBeam.fmu`` (M = 2) and ``PulseController.fmu``; by
        default they are built into a temporary folder.

    Returns
    -------
    dict
        Per case: parameters, the loop state, amplitudes A₁, A₂ (half
        peak-to-peak over the last quarter), the dominant mode (None unless the
        loop oscillates), the verification against the map (bit mismatches: 0
        means the co-simulation's bits are the map's) and the figure path; plus
        the map's verdict from x₀ = (1e−3, 0).
    """
    from ..fmi.builds import build
    from ..fmi.master import cosimulate

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary: dict[str, object] = {}
    with tempfile.TemporaryDirectory(prefix="pdo_fmu_demo_") as tmp:
        if fmu_dir is None:
            built = build(tmp, 2)
            beam, ctrl = built.beam, built.controller
        else:
            beam, ctrl = Path(fmu_dir) / "ModalBeam.fmu", Path(fmu_dir) / "PulseController.fmu"
        for name, (f1, n) in PAPER_CASES.items():
            n = max(100, int(n * scale))
            p = paper_params(f1)
            cosim = cosimulate(p, n, beam, ctrl)
            check = compare(cosim, iterate_map(p, n))
            s = cosim.samples()
            x, v_pre, imp = cosim.x[s], cosim.v[s], cosim.impulse[s]
            # the map's post-pulse velocity (eq. (13)): v⁺ = v⁻ + ζ·b, b = J/(−σF₀)
            v_post = v_pre + np.outer(imp / (-p.sigma * p.F0), p.zeta)
            amp = steady_amplitude(x)
            state = loop_state(amp, p.zeta, cosim.b[s][-(n // 4):])
            png = plot_limit_cycles_and_profile(
                x, v_post, out / f"{name}.png",
                f"{name}: M = 2, γ = {p.gamma}, f₁ = {p.f1}, ξs = ξa = 1, σ = +1, L = 0, "
                f"from rest — FMU co-simulation, {n} samples")
            summary[name] = {
                "params": p.summary(),
                "n_samples": n,
                "loop_state": state,
                "amplitudes": amp.tolist(),
                "A2_over_A1": float(amp[1] / amp[0]),
                "dominant_mode": dominant_mode(amp, state),
                "verification": check.to_dict(),
                "figure": str(png),
            }
    # bistability (default start default_x0, docs/design.md §1), from the map: cheap and exact
    starts = [paper_params(f1, default_x0(2)) for f1, _ in PAPER_CASES.values()]
    longest = max(n for _, n in PAPER_CASES.values())
    res = iterate_map_batch(starts, longest, window=longest // 4, bits_last=longest // 4)
    for k, name in enumerate(PAPER_CASES):
        amp = res.amplitude[k]
        state = loop_state(amp, starts[k].zeta, res.bits_tail[:, k])
        summary[name]["from_x0_1e-3_map"] = {  # type: ignore[index]
            "loop_state": state, "amplitudes": amp.tolist(),
            "dominant_mode": dominant_mode(amp, state)}
    text = json.dumps(summary, indent=2)
    atomic_write(out / "summary.json", lambda fh: fh.write(text), mode="w")
    return summary
