"""The figures a new user found wanting: what each must now show, checked on the drawn artists.

Each test draws the figure and reads back what a reader would see (the plotted data, the
labels, where the legend sits) against an independent computation of the same quantity.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.patches import Circle
from report_fixtures import build_run_folder
from scipy import signal

from acs import synthesize
from acs.synthesis import rigid_body_model
from gyro.allan import noise_coefficients
from identification.data import Experiment
from identification.model import ArmaxModel
from runs.report import figures, synthesis
from runs.report.page import ONE_ITERATION_NOTE, write_report
from runs.trade import sensitivity
from runs.trade.report import Metric

PLANT = ArmaxModel.from_polynomials([1.0, -1.8, 0.95], [0.0, 0.1, 0.05], [1.0], dt=0.05)


def _drawn(figure):
    FigureCanvasAgg(figure).draw()
    return figure


def _overlaps(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_compare_has_a_residual_panel_per_experiment_in_named_units():
    rng = np.random.default_rng(3)
    u = rng.standard_normal(600)
    noise = 2e-5 * rng.standard_normal(600)
    experiment = Experiment(u, PLANT.simulate(u) + noise, dt=0.05)
    fig = figures.compare_figure(PLANT, [experiment, experiment], ["1: white", "2: white"],
                                 signals=figures.Signals("torque", "N m", "angle", "rad"))
    assert len(fig.axes) == 4  # two panels per experiment
    top, below = fig.axes[:2]
    assert top.get_ylabel() == "angle\n[rad]"
    assert below.get_ylabel() == "measured - model\n[µrad]"
    miss = below.get_lines()[0].get_ydata() * 1e-6
    expected = experiment.y - signal.lfilter(PLANT.b, PLANT.a, u)  # simulation, independently
    # the figure's simulation starts from the record's first samples, lfilter from rest: the
    # difference decays as the plant's poles (|z| = 0.975)
    assert np.allclose(miss[-200:], expected[-200:], atol=1e-9)
    rms = float(np.sqrt(np.mean(miss**2)))
    assert f"RMS {1e6 * rms:.3g} µrad" in below.get_legend().get_texts()[0].get_text()
    assert rms == pytest.approx(2e-5, rel=0.15)  # the residual is the added noise


def test_pole_zero_legend_hides_no_root_region():
    fig = _drawn(figures.poles_figure(PLANT, (0.2, 3.0)))
    assert fig.axes[0].get_legend() is None and len(fig.legends) == 1
    legend = fig.legends[0].get_window_extent()
    assert not any(_overlaps(legend, ax.get_window_extent()) for ax in fig.axes)


def test_allan_legend_lies_beside_the_curves(tmp_path, monkeypatch):
    import matplotlib.figure

    saved = []
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig",
                        lambda self, *a, **k: saved.append(_drawn(self)))
    taus = np.logspace(-1, 3, 41)
    adev = 1e-5 / np.sqrt(taus) + 5e-6 * np.sqrt(taus / 1e3)
    from gyro.plot import plot_allan
    plot_allan(tmp_path / "a.png", taus, adev, noise_coefficients(taus, adev, 1e4), 1e4)
    (fig,) = saved
    (axes,) = fig.axes
    assert axes.get_legend() is None and len(fig.legends) == 1
    assert not _overlaps(fig.legends[0].get_window_extent(), axes.get_window_extent())


def test_dispersion_histogram_of_one_value_is_one_bar_and_no_offset_text():
    rows = [{"status": "ok", "wheel_speed_fraction": repr(0.5389 + 1e-7 * k),
             "iterations": repr(float(k % 3))} for k in range(8)]
    fig = _drawn(sensitivity._outcome_figure(rows, [
        Metric("wheel_speed_fraction", "peak wheel speed / speed limit"),
        Metric("iterations", "iterations")]))
    constant, spread = fig.axes
    assert len(constant.patches) == 1 and constant.get_title().startswith("all 8 within")
    assert [t.get_text() for t in constant.get_xticklabels()] == ["0.5389"]
    assert spread.xaxis.get_offset_text().get_text() == ""


@pytest.fixture(scope="module")
def designed():
    model = rigid_body_model(0.5722, 0.05, 0.01)
    result = synthesize(model)
    data = {"f_hz": result.f_hz, "loop": result.loop, "truth_loop": result.loop,
            "sigma_ratio": result.sigma_ratio, "index": result.index}
    document = {"num": result.num.tolist(), "den": result.den.tolist(), "dt": result.dt,
                "structure": result.structure.name, "margins": result.margins.to_dict(),
                "requirements": {"peak_sensitivity_db": 6.0}}
    return result, data, document


def test_controller_bode_is_c_of_z_with_the_crossover_marked(designed):
    result, data, document = designed
    fig = synthesis.controller_figure(data, document)
    magnitude = fig.axes[0]
    size = max(result.num.size, result.den.size)
    c = control.tf(np.pad(result.num, (0, size - result.num.size)),
                   np.pad(result.den, (0, size - result.den.size)), result.dt)
    response = c(np.exp(2j * np.pi * result.f_hz * result.dt))  # python-control, independent
    assert np.allclose(magnitude.get_lines()[0].get_ydata(), 20 * np.log10(np.abs(response)))
    crossing = [line for line in magnitude.get_lines() if line.get_marker() == "o"]
    assert crossing and crossing[0].get_xdata()[0] == pytest.approx(result.margins.crossover_hz)


def test_sensitivity_plot_is_titled_and_its_axis_named(designed):
    _, data, document = designed
    ax = synthesis.sensitivity_figure(data, document).axes[0]
    assert ax.get_ylabel() == "|S|, |T| [dB]" and "Sensitivity S = 1 / (1 + L)" in ax.get_title()


def test_nyquist_discs_show_and_the_zoom_holds_the_closest_one(designed):
    result, data, _ = designed
    fig = _drawn(synthesis.nyquist_figure(data))
    overview, zoom = fig.axes
    radius = np.abs(result.loop) * result.sigma_ratio
    gap = np.abs(result.loop + 1.0) - radius
    closest = result.loop[int(np.argmin(np.where(np.abs(result.loop) > 0.05, gap, np.inf)))]
    discs = [p for p in zoom.patches if isinstance(p, Circle)]
    assert len(discs) >= 10 and all(p.get_edgecolor()[3] > 0 for p in discs)  # outlined
    low, high = zoom.get_xlim()
    assert low < closest.real < high
    pixels = [zoom.transData.transform((d.center[0] + d.radius, 0))[0]
              - zoom.transData.transform((d.center[0], 0))[0] for d in discs]
    assert max(pixels) > 3.0  # at least one disc is wider than a line in the zoom
    assert len([p for p in overview.patches if isinstance(p, Circle)]) >= 10


def test_one_iteration_report_leaves_out_the_iteration_figures_and_says_why(tmp_path):
    build_run_folder(tmp_path / "one", max_iterations=1)
    page = write_report(tmp_path / "one").read_text(encoding="utf-8")
    assert 'id="convergence"' not in page and 'id="validation"' not in page
    assert ONE_ITERATION_NOTE.split(":")[0] in page and 'id="compare"' in page
