"""The paper's two cases (Figs. 4 and 5), run end to end and drawn.

For now the cases run on the closed-form map (eq. (13)); the FMU
co-simulation joins them with the FMU issue.
"""

from __future__ import annotations

import json
from pathlib import Path

from .analysis import dominant_mode, loop_state
from .figures import plot_limit_cycles_and_profile
from .params import PDOParams
from .pdo_map import iterate_map_batch

__all__ = ["PAPER_CASES", "run_demo"]

#: γ = 0.005, ξs = ξa = 1, M = 2 (paper, Figs. 4–5); σ = +1 is the sign that
#: sustains these oscillations (README, "Loop sign"). Both start from rest:
#: the quantiser's sgn(0) = +1 fires the first pulse.
PAPER_CASES = {
    "fig4": dict(f1=0.19),
    "fig5": dict(f1=0.024),
}


def run_demo(out: str | Path = "out", n_steps: int = 400_000) -> dict[str, object]:
    """Run both paper cases, write ``<case>_map.png`` and ``summary.json`` into ``out``.

    Returns the summary: per case the parameters, amplitudes A₁, A₂ (half
    peak-to-peak over the last quarter), the dominant mode and the loop state;
    also the result from the DESIGN default start x₀ = (1e−3, 0), since the
    f₁ = 0.024 case is bistable.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    starts = {"rest": [0.0, 0.0], "x0_1e-3": [1e-3, 0.0]}
    runs = [(name, start) for name in PAPER_CASES for start in starts]
    params = [
        PDOParams(n_modes=2, gamma=0.005, xi_s=1.0, xi_a=1.0, sigma=1, L=0,
                  x0=starts[start], **PAPER_CASES[name])
        for name, start in runs
    ]
    window = max(1, n_steps // 4)
    tail = min(4000, n_steps + 1)
    result = iterate_map_batch(params, n_steps, window=window, record_last=window)
    summary: dict[str, object] = {name: {} for name in PAPER_CASES}
    for k, ((name, start), p) in enumerate(zip(runs, params, strict=True)):
        amp = result.amplitude[k]
        case = summary[name]
        case[start] = {  # type: ignore[index]
            "x0": starts[start],
            "amplitudes": amp.tolist(),
            "dominant_mode": dominant_mode(amp),
            "loop_state": loop_state(amp, p.zeta, result.bits_tail[:, k]),
        }
        if start == "rest":
            case["params"] = p.summary()  # type: ignore[index]
            png = plot_limit_cycles_and_profile(
                result.x_tail[-tail:, k], result.v_tail[-tail:, k], out / f"{name}_map.png",
                f"{name}: γ = {p.gamma}, f₁ = {p.f1}, ξs = ξa = 1, σ = +1, L = 0, "
                f"from rest — closed-form map, eq. (13)",
            )
            case["figure"] = str(png)  # type: ignore[index]
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary
