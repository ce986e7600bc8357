"""Figures (pdo_fmu.studies.figures): honest axes, readable legends and markers, no global state."""

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.transforms import Bbox

from pdo_fmu import PDOParams, iterate_map
from pdo_fmu.studies import figures
from pdo_fmu.studies.bitstream import alias, spectrum
from pdo_fmu.studies.sweep import sweep


@pytest.fixture
def drawn(monkeypatch):
    """The Figure objects the plot functions save, drawn (so that extents are known)."""
    figs = []
    save = figures._save

    def keep(fig, path, *args, **kwargs):
        figs.append(fig)
        return save(fig, path, *args, **kwargs)

    monkeypatch.setattr(figures, "_save", keep)
    return figs


def test_importing_the_figures_leaves_the_backend_alone_and_needs_no_display(tmp_path):
    # the module used to call matplotlib.use("Agg") at import, overriding the user's choice
    code = (
        "import matplotlib, sys\n"
        "from pdo_fmu.studies import figures\n"
        "import numpy as np\n"
        "assert matplotlib.get_backend().lower() == 'svg', matplotlib.get_backend()\n"
        f"figures.plot_tip_motion(np.arange(5.), np.zeros(5), np.zeros(5), {str(tmp_path)!r}"
        " + '/t.png', 'x')\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env={"MPLBACKEND": "svg", "PATH": "/usr/bin:/bin"}, timeout=120)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "t.png").read_bytes()[:4] == b"\x89PNG"
    source = Path(figures.__file__).read_text()
    assert "matplotlib.use(" not in source and "E402" not in source


def test_dimensionless_axes_say_so(drawn, tmp_path):
    traj = iterate_map(PDOParams(), 2000)
    figures.plot_tip_motion(traj.t, traj.y, traj.impulse, tmp_path / "t.png", "tip")
    figures.plot_limit_cycles_and_profile(traj.x, traj.v, tmp_path / "c.png", "case", tail=500)
    tip, cycles = drawn
    assert tip.axes[0].get_xlabel() == "τ (dimensionless, eq. (3))"
    assert "dimensionless" in tip.axes[0].get_ylabel()
    labels = [ax.get_xlabel() + " | " + ax.get_ylabel() for ax in cycles.axes]
    assert "$x_{1,n}$ (dimensionless)" in labels[0] and "dimensionless" in labels[0].split("|")[1]
    assert all("dimensionless" in text for text in labels[2:3])  # the profile's u(ξ)


def test_the_alias_markers_sit_above_the_peaks_not_on_them(drawn, tmp_path):
    p = PDOParams(f1=0.024, x0=[0.0, 0.0])
    bits = iterate_map(p, 60_000).bits[-16_384:]
    freq, power = spectrum(bits)
    aliases = alias(p.f)
    figures.plot_spectrum(freq, power, aliases, p.f, tmp_path / "s.png", "case")
    (fig,) = drawn
    ax = fig.axes[0]
    markers = [ln for ln in ax.lines if ln.get_marker() == "v"]
    assert len(markers) == 2
    for line, a in zip(markers, aliases, strict=True):
        (x,), (y,) = line.get_xdata(), line.get_ydata()
        peak = power[np.abs(freq - a) <= 3 * freq[1]].max()
        assert x == pytest.approx(a) and y > 2 * peak  # above the line, not covering it
        assert y < ax.get_ylim()[1]
    # no vertical line through the whole axes (what hid the peak before)
    for line in ax.lines:
        xs = np.asarray(line.get_xdata(), dtype=float)
        assert not (xs.size == 2 and xs[0] == xs[1])


def test_sweep_legends_do_not_cover_the_data(drawn, tmp_path):
    res = sweep(np.linspace(0.01, 0.45, 12), PDOParams(sigma=-1), [[0, 0], [1e-3, 0]], 20_000)
    figures.plot_sweep(res, tmp_path / "w.png", "case")
    (fig,) = drawn
    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw(renderer)
    for ax in fig.axes:
        legend = ax.get_legend()
        assert legend is not None
        overlap = Bbox.intersection(legend.get_window_extent(renderer),
                                    ax.get_window_extent(renderer))
        assert overlap is None or overlap.width * overlap.height < 1.0
    # the states are drawn: a legend entry per state that occurs
    texts = " ".join(t.get_text() for t in fig.axes[1].get_legend().get_texts())
    assert "loop oscillating" in texts and ("latched" in texts or "chattering" in texts)


def test_titles_name_the_case_and_not_implementation_checks():
    p = PDOParams(n_modes=3, f1=0.21, gamma=0.01, L=1, sigma=-1, xi_s=0.8)
    label = figures.case_label(p)
    for part in ("M = 3", "f₁ = 0.21", "γ = 0.01", "L = 1", "σ = -1", "ξs = 0.8", "ξa = 1"):
        assert part in label
    demo_source = (Path(figures.__file__).parent / "demo.py").read_text()
    assert "bits = map" not in demo_source


def test_the_gif_is_fast_and_reports_progress(tmp_path):
    from PIL import Image

    traj = iterate_map(PDOParams(), 192)
    calls = []
    t0 = time.perf_counter()
    figures.animate_profile(traj.t, traj.x, tmp_path / "b.gif", "profile",
                            progress=lambda done, total: calls.append((done, total)))
    seconds = time.perf_counter() - t0
    with Image.open(tmp_path / "b.gif") as im:
        assert im.n_frames == 193
    assert calls[0] == (1, 193) and calls[-1] == (193, 193) and len(calls) == 193
    assert seconds < 10.0  # was ~20 s (a full constrained-layout draw per frame); now ~1 s


def test_pngs_are_reproducible(tmp_path):
    traj = iterate_map(PDOParams(), 300)
    a = figures.plot_tip_motion(traj.t, traj.y, traj.impulse, tmp_path / "a.png", "x")
    b = figures.plot_tip_motion(traj.t, traj.y, traj.impulse, tmp_path / "b.png", "x")
    assert a.read_bytes() == b.read_bytes()
    assert b"matplotlib" not in a.read_bytes()  # no "Software" metadata
