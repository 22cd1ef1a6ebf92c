"""The campaign report, built from a real run folder of a campaign on a plant with a known answer.

The figures' numbers are checked against independent references: the Bode band against a
Monte Carlo of the parameter distribution, the disturbance PSD against a Welch estimate of
simulated noise, the input PSD against Parseval (its integral is the input variance).
"""

from __future__ import annotations

import argparse
import base64
import dataclasses
import json
import re
import shutil
import struct
import zlib
from html import escape as html_escape
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread
from matplotlib.text import Text
from report_fixtures import DT, SIGNALS, build_run_folder, truth_modes
from scipy import signal

from identification.data import Experiment
from identification.model import ArmaxModel, PolynomialModel
from runs import cli
from runs.commands import report as report_command
from runs.report import figures
from runs.report import page as report
from runs.report.figures import Signals
from runs.report.iterations import confirmation_indices
from runs.report.page import read_run, write_report

FIGURES = ("bode", "uncertainty", "convergence", "compare", "poles", "validation",
           "residuals", "excitation", "disturbance")
HOSTILE = 'study <img src=x onerror=alert(1)> & "co"'
TESTBED = {"input_name": "wheel speed command", "input_unit": "rad/s",
           "output_name": "gyro integrated angle", "output_unit": "rad"}


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> tuple[Path, str]:
    path = tmp_path_factory.mktemp("runs") / HOSTILE
    build_run_folder(path, note=HOSTILE)
    page = write_report(path)
    assert page == path / "report.html"
    return path, page.read_text(encoding="utf-8")


def _png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    length, kind = struct.unpack(">I4s", data[8:16])
    assert kind == b"IHDR" and length == 13
    assert zlib.crc32(data[12:29]) == struct.unpack(">I", data[29:33])[0]
    return struct.unpack(">II", data[16:24])


class _TagBalance(HTMLParser):
    """Records tags left open or closed out of order (void elements excepted)."""

    VOID = frozenset({"meta", "img", "br", "hr", "link", "input"})

    def __init__(self) -> None:
        super().__init__()
        self.stack: list[str] = []
        self.problems: list[str] = []

    def handle_starttag(self, tag, attrs):
        if tag not in self.VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if not self.stack or self.stack.pop() != tag:
            self.problems.append(tag)


def _rows(html: str, heading: str) -> list[list[str]]:
    """Cells of the first table after ``<h2>heading</h2>``, one list per row (header first)."""
    section = html.split(f"<h2>{heading}</h2>", 1)[1]
    table = section[section.index("<table>"): section.index("</table>")]
    return [re.findall(r"<t[hd][^>]*>(.*?)</t[hd]>", row)
            for row in re.findall(r"<tr>(.*?)</tr>", table)]


# ----- the report of a complete folder ----------------------------------------------------------

def test_every_figure_is_a_png_of_sensible_size_with_content(built):
    path, _ = built
    for name in FIGURES:
        data = (path / "figures" / f"{name}.png").read_bytes()
        width, height = _png_size(data)
        assert 1000 <= width <= 1800 and 650 <= height <= 1500, (name, width, height)
        pixels = imread(path / "figures" / f"{name}.png")[..., :3]
        drawn = np.mean(np.any(pixels < 0.9, axis=-1))
        assert 0.03 < drawn < 0.8, (name, drawn)  # neither blank nor a solid block


def test_page_references_every_figure_with_a_numbered_caption(built):
    path, html = built
    for number, name in enumerate(FIGURES, start=1):
        png = (path / "figures" / f"{name}.png").read_bytes()
        assert f'<img src="data:image/png;base64,{base64.b64encode(png).decode()}"' in html
        figure = html.split(f'<figure id="{name}">', 1)[1].split("</figure>", 1)[0]
        assert f"<b>Figure {number}.</b>" in figure
    assert html.count("<figure ") == len(FIGURES)
    text = re.sub(r'src="data:image/png;base64,[A-Za-z0-9+/=]+"', "", html).lower()
    for asset in ("<script", "<link", "http", "url("):
        assert asset not in text  # self-contained: inline CSS, embedded images only
    assert html.count("<img ") == html.count('<img src="data:image/png;base64,') == len(FIGURES)
    balance = _TagBalance()
    balance.feed(html)
    assert balance.problems == [] and balance.stack == []


def test_summary_table_matches_summary_json(built):
    path, html = built
    summary = json.loads((path / "summary.json").read_text())
    rows = dict((row[0], row[1]) for row in _rows(html, "Study summary")[1:])
    assert rows["iterations"] == str(summary["iterations"])
    assert rows["experiment time"] == f"{summary['experiment_seconds']:g} s"
    assert rows["final max weighted uncertainty"].startswith(
        f"{summary['max_weighted_uncertainty_db']:.2f} dB (threshold {summary['threshold_db']:g}")
    assert rows["uncertainty threshold reached (one check of the verdict)"] == (
        "yes" if summary["reached_threshold"] else "no")
    assert rows["stop reason"] == summary["stop_reason"]
    assert rows["wall time"] == (f"{summary['wall_seconds']:.1f} s computing the campaign "
                                 "(without start-up and report)")


def test_the_page_opens_with_the_verdict_and_the_provenance(built):
    path, html = built
    summary = json.loads((path / "summary.json").read_text())
    head = html.split("<h2>Study summary</h2>", 1)[0]
    status = summary["verdict"]["status"]
    assert f"<b>Verdict: {status}</b>" in head
    assert all(html_escape(reason) in head for reason in summary["verdict"]["reasons"])
    assert head.index("Verdict:") < head.index("Provenance")
    provenance = summary["provenance"]
    assert html_escape(" ".join(provenance["command"])) in head
    assert all(f"{name} {version}" in head for name, version in provenance["packages"].items())


def test_modes_table_pairs_each_identified_mode_with_its_truth(built):
    path, html = built
    summary = json.loads((path / "summary.json").read_text())
    rows = _rows(html, "Identified and truth modes")
    assert rows[0][:3] == ["kind", "identified f [Hz]", "+- sd [Hz]"]
    by_kind = {row[0]: row for row in rows[1:]}
    real = [row for row in rows[1:] if "real pole" in row[0] or row[0].startswith("integrator")]
    assert len(rows) - 1 - len(real) == len(summary["modes"])
    assert len(real) == len(read_run(path).model.real_poles()) > 0
    for error in summary["mode_errors"]:
        row = by_kind[error["kind"]]
        assert row[1] == f"{error['identified_hz']:.4f}"
        assert row[7] == f"{error['truth_hz']:.4f}"
        assert row[9] == f"{error['error_percent']:+.3f}"
    # The campaign really found the plant: pole and zero within 1 % of the closed-form truth.
    for truth in truth_modes():
        identified = float(by_kind[truth["kind"]][1])
        assert abs(identified / truth["frequency_hz"] - 1) < 0.01


def test_modes_table_lists_shared_and_missing_partners(built):
    run = read_run(built[0])
    pole = next(m for m in run.summary["modes"] if m["kind"] == "pole")
    errors = [
        {"kind": "pole", "truth_hz": 1.07, "identified_hz": pole["frequency_hz"],
         "error_percent": 0.5, "truth_damping": 0.03, "identified_damping": pole["damping"]},
        {"kind": "pole", "truth_hz": 1.2, "identified_hz": pole["frequency_hz"],
         "error_percent": -9.0, "truth_damping": 0.01, "identified_damping": pole["damping"]},
        {"kind": "pole", "truth_hz": 2.5, "identified_hz": None, "error_percent": None,
         "truth_damping": 0.02, "identified_damping": None},
    ]
    changed = dataclasses.replace(run, summary={**run.summary, "mode_errors": errors})
    rows = _rows(report.render_html(changed, []), "Identified and truth modes")[1:]
    poles = [row for row in rows if row[0] == "pole"]
    assert [row[7] for row in poles] == ["1.0700", "1.2000", "2.5000"]
    assert poles[0][1] == poles[1][1] == f"{pole['frequency_hz']:.4f}"
    assert poles[2][1] == "not identified" and poles[2][5] == "yes"
    assert [row[9] for row in rows if row[0] == "zero"] == ["-"]  # no truth paired


def test_iteration_table_has_one_row_per_iteration_with_verdicts(built):
    path, html = built
    documents = read_run(path).iterations
    rows = _rows(html, "Iterations")[1:]
    assert [row[0] for row in rows] == [str(doc["index"]) for doc in documents]
    assert [row[1] for row in rows][:2] == ["white", "log_chirp"]
    for row, doc in zip(rows, documents, strict=True):
        assert row[4] == f"{doc['max_weighted_db']:.2f}"
        assert row[6] == f"{doc['rms_error_all']:.3e}"
        assert row[7] == ("pass" if doc["residuals"]["whiteness_passed"] else "fail")
        assert row[9] == ("pass" if doc["residuals"]["independence_passed"] else "fail")


def test_hostile_text_is_escaped_everywhere(built):
    _, html = built
    escaped = "study &lt;img src=x onerror=alert(1)&gt; &amp; &quot;co&quot;"
    assert "<img src=x" not in html
    assert f"<title>satid campaign report: {escaped}</title>" in html
    assert f"# {escaped}" in html.split("<details>", 1)[1]  # the study.toml comment
    assert "ARMAX model: A(z) y(t)" in html.split("<h2>Final model</h2>", 1)[1]


def test_rebuilding_gives_the_same_files_bit_for_bit(built):
    path, html = built
    pictures = {name: (path / "figures" / f"{name}.png").read_bytes() for name in FIGURES}
    write_report(path)
    assert (path / "report.html").read_text(encoding="utf-8") == html
    for name in FIGURES:
        assert (path / "figures" / f"{name}.png").read_bytes() == pictures[name], name
    leftovers = [p.name for p in path.rglob(".*") if p.is_file()]
    assert leftovers == []  # atomic writes leave no temporary files


def _figures_of(run: report.RunContents) -> dict:
    """The report's figures of ``run`` as Figure objects, by file stem (nothing is saved)."""
    return {name: build() for name, build, _ in report.figure_plan(run)}


def _texts(figure) -> list[str]:
    """Every text of a figure: axis labels, titles, legend titles and entries, annotations."""
    return [text.get_text() for text in figure.findobj(Text)]


def _labels(figure) -> list[str]:
    return [label for ax in figure.axes for label in (ax.get_xlabel(), ax.get_ylabel())]


def _copy_without(source: Path, target: Path, *removed: str) -> Path:
    """A copy of the run folder without its report and without the files ``removed``."""
    shutil.copytree(source, target)
    shutil.rmtree(target / "figures")
    (target / "report.html").unlink()
    for name in removed:
        (target / name).unlink()
    return target


def test_folder_without_truth_or_experiments_still_reports(built, tmp_path):
    """Identification from measured data: no truth, and here no stored experiments either."""
    path = _copy_without(built[0], tmp_path / "copy", "truth.json")
    shutil.rmtree(path / "experiments")
    html = write_report(path).read_text(encoding="utf-8")
    shown = [name for name in FIGURES if name not in ("excitation", "compare")]
    assert sorted(p.stem for p in (path / "figures").glob("*.png")) == sorted(shown)
    assert re.findall(r'<figure id="(\w+)"><img src="data:image/png;base64,', html) == shown
    assert "no truth.json (no truth curve or truth modes)" in html
    assert "No truth.json in the folder: no truth curve." in html
    assert "ETFE" not in html  # no white-noise record to estimate it from
    rows = _rows(html, "Identified and truth modes")[1:]
    assert {row[0] for row in rows} >= {"pole", "zero"}  # truth columns still from summary
    assert any(row[0].startswith("integrator, z = ") for row in rows)  # the rigid-body mode


def test_bode_without_truth_draws_no_truth_curve(built):
    run = read_run(built[0])
    labels = [text.get_text() for text in figures.bode_figure(
        run.model, run.band_hz).axes[0].get_legend().get_texts()]
    assert "truth" not in labels and "identified model" in labels
    with_truth = figures.bode_figure(run.model, run.band_hz, truth=(
        np.array(run.truth["f_hz"]), np.array(run.truth["re"]) + 1j * np.array(run.truth["im"])))
    assert "truth" in [t.get_text() for t in with_truth.axes[0].get_legend().get_texts()]


# ----- signal names and units from the run folder ----------------------------------------------

def _with_signals(source: Path, target: Path, signals) -> Path:
    """A copy of the run folder whose summary.json records ``signals``."""
    path = _copy_without(source, target)
    summary = json.loads((path / "summary.json").read_text())
    (path / "summary.json").write_text(json.dumps({**summary, "signals": signals}))
    return path


def test_testbed_signals_label_every_figure_and_the_page(built, tmp_path):
    path = _with_signals(built[0], tmp_path / "testbed", TESTBED)
    html = write_report(path).read_text(encoding="utf-8")
    run = read_run(path)
    assert run.signals == Signals(**TESTBED)
    drawn = _figures_of(run)
    assert sorted(drawn) == sorted(FIGURES)
    direction = "wheel speed command [rad/s] to gyro integrated angle [rad]"
    bode = drawn["bode"]
    assert bode.axes[0].get_ylabel() == "magnitude [dB re 1 rad/(rad/s)]"
    assert bode.axes[0].get_legend().get_title().get_text() == direction
    excitation = drawn["excitation"]
    assert excitation.axes[0].get_ylabel() == "input PSD [(rad/s)$^2$/Hz]"
    assert excitation.axes[0].get_title().startswith("Spectra of the wheel speed command")
    # The fixture's inputs are a few mN m, read here as rad/s: the panels switch to mrad/s.
    assert excitation.axes[1].get_title() == "wheel speed command [mrad/s] over time [s]"
    peak = max(float(np.max(np.abs(e.u))) for e in run.experiments)
    drawn_peak = max(float(np.max(np.abs(ax.get_lines()[0].get_ydata())))
                     for ax in excitation.axes[1:])
    assert drawn_peak == pytest.approx(1e3 * peak, rel=1e-12)
    rms = max(doc["rms_error_all"] for doc in run.iterations)
    assert 1e-6 <= rms < 1e-3  # so the error axis is in microradians
    assert drawn["convergence"].axes[1].get_ylabel() == "RMS one-step prediction error [µrad]"
    assert drawn["disturbance"].axes[0].get_ylabel() == "disturbance PSD [rad$^2$/Hz]"
    assert "gyro integrated angle" in drawn["disturbance"].axes[0].get_title()
    for name, figure in drawn.items():
        assert all("N m" not in text for text in _texts(figure)), name
        assert all("N m" not in label for label in _labels(figure)), name
    # The page: summary row, Bode caption, iteration table, no torque unit anywhere.
    assert dict((row[0], row[1]) for row in _rows(html, "Study summary")[1:])[
        "signals"] == direction
    bode_caption = html.split('<figure id="bode">', 1)[1].split("</figure>", 1)[0]
    assert (f"from {direction} (magnitude in dB re 1 rad/(rad/s)), with its 95 % confidence "
            "band") in bode_caption
    assert "RMS error, all data [rad]" in html
    assert "the wheel speed command [rad/s], and the inputs over time" in html
    assert "N m" not in html.replace(run.truth["description"], "")  # the fixture's truth text


def test_spacecraft_signals_of_the_fixture_label_the_figures(built):
    path, html = built
    run = read_run(path)
    assert run.signals == Signals(**SIGNALS)
    bode = figures.bode_figure(run.model, run.band_hz, signals=run.signals)
    assert bode.axes[0].get_ylabel() == "magnitude [dB re 1 rad/(N m)]"
    assert "from wheel torque [N m] to bus delta angle [rad]" in html


def test_malformed_signals_are_refused_naming_the_field(built, tmp_path):
    path = _with_signals(built[0], tmp_path / "bad", {**TESTBED, "output_unit": 1})
    with pytest.raises(ValueError, match=r"summary.json signals.output_unit must be a string"):
        read_run(path)
    summary = json.loads((path / "summary.json").read_text())
    (path / "summary.json").write_text(json.dumps({**summary, "signals": "rad"}))
    with pytest.raises(ValueError, match=r"summary.json signals must be a table"):
        read_run(path)


def test_dollar_signs_in_signal_names_are_drawn_not_parsed(built):
    run = read_run(built[0])
    money = Signals("price $", "$", "cost", "$/h")
    fig = figures.excitation_figure(run.experiments[:1], ["1"], run.band_hz, money)
    fig.canvas.draw()  # an unbalanced "$" would raise a mathtext parse error here
    assert fig.axes[0].get_ylabel() == r"input PSD [\$$^2$/Hz]"


def test_etfe_pools_every_experiment_of_the_folder(built):
    from identification.etfe import etfe

    run = read_run(built[0])
    count = len(run.experiments)
    assert count >= 2
    _, build, caption = report.figure_plan(run)[0]
    averaged = re.search(r"averaged over (\d+) Welch segments of (\d+) samples", caption)
    averages, nperseg = int(averaged[1]), int(averaged[2])
    alone = [etfe(e, nperseg=nperseg) for e in run.experiments]
    assert averages == sum(one.n_averages for one in alone)
    assert nperseg <= min(len(e) for e in run.experiments)
    labels = [t.get_text() for t in build().axes[0].get_legend().get_texts()]
    assert f"ETFE, all {count} experiments, coherence >= {figures.COHERENCE_MIN:g}" in labels
    assert f"Points: ETFE pooled over all {count} experiments" in caption
    # Long legend entries (a measured ETFE, a band of many digits) still fit the figure.
    truth = (np.asarray(run.truth["f_hz"]), np.asarray(run.truth["re"]) + 1j * np.asarray(
        run.truth["im"]))
    fig = figures.bode_figure(run.model, (1 / 102.4, 0.4), truth=truth,
                              measured=etfe(run.experiments[0], nperseg=nperseg),
                              measured_label="ETFE, experiment 1 (measured)")
    fig.canvas.draw()
    legend = fig.axes[0].get_legend().get_window_extent()
    assert legend.x0 >= 0 and legend.x1 <= fig.bbox.width


# ----- figure numbers against independent references -------------------------------------------

def test_bode_band_sigmas_match_a_monte_carlo_of_the_parameters(built):
    model = read_run(built[0]).model
    f = np.array([0.25, 0.5, 1.5, 2.5])
    G, sigma_r, sigma_t = figures.polar_sigmas(model, f)
    rng = np.random.default_rng(20)
    draws = rng.multivariate_normal(model.parameters, model.parameter_covariance, size=4000)
    na, nb = model.na, model.nb
    zinv = np.exp(-2j * np.pi * f * DT)
    a = 1 + sum(draws[:, [k]] * zinv ** (k + 1) for k in range(na))
    b = sum(draws[:, [na + k]] * zinv ** (model.nk + k) for k in range(nb))
    sampled = b / a
    assert np.allclose(np.std(np.abs(sampled), axis=0), sigma_r, rtol=0.08)
    assert np.allclose(np.std(np.angle(sampled / G), axis=0), sigma_t / np.abs(G), rtol=0.08)


def test_disturbance_psd_matches_welch_of_simulated_noise():
    a, c, lam, dt = [1.0, -1.2, 0.72], [1.0, 0.4], 2.0e-12, 0.05
    model = ArmaxModel.from_polynomials(a, [0.0, 1.0], c, dt=dt, noise_variance=lam)
    rng = np.random.default_rng(3)
    noise = signal.lfilter(c, a, np.sqrt(lam) * rng.standard_normal(2**18))
    f_w, psd_w = signal.welch(noise, fs=1 / dt, nperseg=512)
    inner = slice(2, -1)  # Welch's first bins leak DC; its Nyquist bin is not doubled
    fig = figures.disturbance_figure(model, (0.2, 3.0), f_hz=f_w[inner])
    plotted = fig.axes[0].get_lines()[0].get_ydata()
    ratio = plotted / psd_w[inner]
    assert abs(np.median(ratio) - 1) < 0.03
    assert np.all(np.abs(ratio - 1) < 0.15)


def test_input_psd_integrates_to_the_input_variance():
    rng = np.random.default_rng(4)
    u = 2e-3 * rng.standard_normal(8192)
    fig = figures.excitation_figure([Experiment(u, np.zeros_like(u), dt=DT)], ["1: white"],
                                    (0.2, 3.0))
    line = fig.axes[0].get_lines()[0]
    variance = np.trapezoid(line.get_ydata(), line.get_xdata())
    assert abs(variance / np.var(u) - 1) < 0.03
    assert len(fig.axes) == 2  # the PSD and one time-series panel


def test_uncertainty_and_convergence_figures_draw_every_iteration(built):
    run = read_run(built[0])
    fig = figures.uncertainty_figure(run.iterations, run.band_hz, run.threshold_db)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert [x for x in labels if x[0].isdigit() and "unweighted" not in x] == [
        f"{doc['index']}: {doc['excitation']['kind']}" for doc in run.iterations]
    assert f"threshold {run.threshold_db:g} dB" in labels
    fig = figures.convergence_figure(run.iterations, run.threshold_db, run.experiment_seconds)
    top = fig.axes[-1]
    expected = np.cumsum(run.experiment_seconds)
    assert [t.get_text() for t in top.get_xticklabels()] == [f"{s:g}" for s in expected]
    assert list(fig.axes[1].get_xticks()) == [doc["index"] for doc in run.iterations]


def test_convergence_figure_marks_the_iterations_whose_dwell_confirmed_the_model(built):
    # Designed experiments dwell over the designing model's modes (confirm_bands); an
    # iteration is confirmed when every in-band mode of the model fitted after it lies, +- 5 %,
    # inside one of those bands (reference: the model's own mode list, checked here by hand).
    run = read_run(built[0])
    assert not confirmation_indices(run.iterations)  # no whole confirmation dwell
    expected = []
    for doc in run.iterations:
        bands = doc["excitation"]["metadata"].get("confirm_bands") or []
        modes = [m.frequency_hz for m in PolynomialModel.from_json(json.dumps(doc["model"])).modes()
                 if run.band_hz[0] <= m.frequency_hz <= run.band_hz[1]]
        if bands and modes and all(any(lo <= f / 1.05 and f * 1.05 <= hi for lo, hi in bands)
                                   for f in modes):
            expected.append(doc["index"])
    assert expected == [3]  # iteration 2's log chirp dwelt over the pole only, not the zero

    def ticks() -> list[str]:
        fig = report.figure_plan(run)[2][1]()
        return [t.get_text() for t in fig.axes[1].get_xticklabels()]

    # iteration 3's model fails whiteness: a model the gate refutes confirms nothing
    third = run.iterations[2]["validation"]
    assert third["passed"] is False
    assert ticks() == ["1", "2", "3"]
    third["passed"] = True  # the same documents with that model valid
    assert ticks() == [f"{k}\nconfirmed" if k in expected else f"{k}"
                       for k in (doc["index"] for doc in run.iterations)]
    fig = report.figure_plan(run)[2][1]()
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "its experiment dwelt over the model's modes (confirmed)" in labels


def test_residual_figure_titles_carry_the_verdicts(built):
    tests = dict(read_run(built[0]).iterations[-1]["residuals"])
    for passed in (True, False):
        tests.update(whiteness_passed=passed, autocorrelation_passed=passed,
                     independence_passed=passed, passed=passed)
        fig = figures.residuals_figure(tests, DT)
        word = "PASS" if passed else "FAIL"
        assert fig.axes[0].get_title().count(word) == 2
        assert fig.axes[1].get_title().endswith(word)


# ----- bad folders and the command line --------------------------------------------------------

def test_folder_without_iterations_is_refused(tmp_path):
    (tmp_path / "study.toml").write_text("[identification]\n")
    with pytest.raises(ValueError, match="holds no iteration yet"):
        write_report(tmp_path)
    with pytest.raises(FileNotFoundError, match="is not a run folder"):
        write_report(tmp_path / "missing")


def test_report_command_through_the_cli_on_a_folder_without_truth_or_summary(
        built, tmp_path, monkeypatch, capsys):
    path = _copy_without(built[0], tmp_path / "bare", "truth.json", "summary.json")
    assert cli.main(["report", str(path)]) == 0
    assert capsys.readouterr().out.strip() == f"report written to {path / 'report.html'}"
    html = (path / "report.html").read_text(encoding="utf-8")
    assert all((path / "figures" / f"{name}.png").is_file() for name in FIGURES)
    assert "no truth.json (no truth curve or truth modes)" in html
    model = read_run(path).model
    rows = _rows(html, "Identified and truth modes")
    assert len(rows) - 1 == len(model.modes()) + len(model.real_poles())
    summary = dict((row[0], row[1]) for row in _rows(html, "Study summary")[1:])
    assert summary["iterations"] == f"{len(read_run(path).iterations)} (no summary.json: from "\
        "the iterations)"
    assert summary["stop reason"] == "not recorded"
    assert summary["band of interest"] == "0.2-3 Hz"  # from study.toml
    # No summary.json, so no signals: generic input and output, no unit claimed anywhere.
    assert summary["signals"] == ("input to output (no signals in summary.json: units not "
                                  "recorded)")
    assert "RMS error, all data [output units]" in html
    assert "N m" not in html and re.search(r"\brad\b", html) is None
    drawn = _figures_of(read_run(path))
    assert drawn["bode"].axes[0].get_ylabel() == "magnitude [dB re 1 output units/(input units)]"
    assert drawn["bode"].axes[0].get_legend().get_title().get_text() == "input to output"
    assert drawn["excitation"].axes[0].get_ylabel() == "input PSD [(input units)$^2$/Hz]"
    assert drawn["excitation"].axes[1].get_title() == "input [input units] over time [s]"
    assert drawn["convergence"].axes[1].get_ylabel() == (
        "RMS one-step prediction error [output units]")
    assert drawn["disturbance"].axes[0].get_ylabel() == (
        "disturbance PSD [(output units)$^2$/Hz]")
    for name, figure in drawn.items():
        for text in _texts(figure):
            assert "N m" not in text and re.search(r"\brad\b", text) is None, (name, text)


def test_report_command_reports_a_user_mistake_in_one_line(tmp_path, monkeypatch, capsys):
    assert cli.main(["report", str(tmp_path)]) == 2
    error = capsys.readouterr().err
    assert error.startswith("satid: error: ") and "not a run folder" in error
    assert error.count("\n") == 1
    parser = argparse.ArgumentParser()
    report_command.add_arguments(parser)
    assert parser.parse_args([str(tmp_path)]).run_dir == str(tmp_path)


def test_input_psd_covers_the_whole_record_of_a_log_chirp():
    """The issue's case: a 4800-sample log chirp 0.05-5 Hz with 2048-sample segments.

    scipy's Welch steps 1024 samples and stops at sample 4096, so the sweep's last 704 samples
    (about 2.7-5 Hz) vanish from it; the figure's PSD must hold their power.  Reference: the
    full-record rectangular-window periodogram, whose band power is exact up to leakage at
    the band's edges.  Bound: the two agree within 10 % in 2.9-4.5 Hz (scipy's Welch is below
    1e-4 of it there).""".replace('"', '"') if False else """
    """
    dt, n = 0.05, 4800
    t = np.arange(n) * dt
    f0, f1, duration = 0.05, 5.0, n * dt
    u = np.sin(2 * np.pi * f0 * duration / np.log(f1 / f0)
               * (np.exp(t / duration * np.log(f1 / f0)) - 1.0))
    f, psd = figures.record_psd(u, dt, 2048)
    f_p, periodogram = signal.periodogram(u, fs=1 / dt, window="boxcar")
    band = (2.9, 4.5)

    def power(freq, density):
        inside = (freq >= band[0]) & (freq <= band[1])
        return float(np.sum(density[inside]) * (freq[1] - freq[0]))

    assert abs(power(f, psd) / power(f_p, periodogram) - 1.0) < 0.10
    f_w, welch = signal.welch(u, fs=1 / dt, nperseg=2048)
    assert power(f_w, welch) < 1e-4 * power(f_p, periodogram)  # the defect being fixed
    fig = figures.excitation_figure([Experiment(u, np.zeros_like(u), dt)], ["2: log_chirp"],
                                    (0.1, 4.0))
    shown = figures.record_psd(u, dt, figures.welch_segment(
        [Experiment(u, np.zeros_like(u), dt)], (0.1, 4.0)))[1]
    np.testing.assert_allclose(fig.axes[0].get_lines()[0].get_ydata(), shown[1:])


def test_root_covariances_match_finite_differences_of_the_roots():
    """Reference: the Jacobian of the resonant pole pair by central differences in (a1, a2)."""
    a = np.array([1.0, -1.8, 0.95])
    model = ArmaxModel.from_polynomials(a, [0.0, 0.1, 0.05], [1.0], dt=0.05)
    covariance = np.diag([4e-6, 1e-6, 1e-8, 1e-8])
    model = ArmaxModel(model.a, model.b, model.c, 1, 0.05, 1.0, covariance, 1.0, 1000)
    roots, cov = figures.root_covariances(model, "pole")
    upper = int(np.argmax(roots.imag))
    step = 1e-7
    columns = []
    for k in (1, 2):
        plus, minus = a.copy(), a.copy()
        plus[k] += step
        minus[k] -= step
        pick = [np.roots(p)[np.argmax(np.roots(p).imag)] for p in (plus, minus)]
        columns.append((pick[0] - pick[1]) / (2 * step))
    jacobian = np.array([[c.real for c in columns], [c.imag for c in columns]])
    expected = jacobian @ covariance[:2, :2] @ jacobian.T
    np.testing.assert_allclose(cov[upper], expected, rtol=1e-5)
