"""``satid run [STUDY.toml] [--out DIR] [--seed N]``: the automated identification campaign."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from runs.progress import CampaignProgress

__all__ = ["add_arguments", "execute", "format_summary", "wall_time_line"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the arguments of ``satid run``.

    Examples
    --------
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> args = parser.parse_args(["--seed", "3", "--hardware", "outbox", "inbox"])
    >>> args.study, args.out, args.seed, args.hardware, args.timeout
    (None, PosixPath('out/default'), 3, [PosixPath('outbox'), PosixPath('inbox')], 3600.0)
    """
    parser.add_argument("study", nargs="?", type=Path,
                        help="study TOML file (default: the built-in study, see `satid config`)")
    parser.add_argument("--out", type=Path, default=Path("out/default"),
                        help="run folder; rerunning into it resumes (default: out/default)")
    parser.add_argument("--seed", type=int, help="override [run] seed")
    parser.add_argument("--no-report", action="store_true", help="skip figures and report.html")
    parser.add_argument("--hardware", nargs=2, metavar=("OUTBOX", "INBOX"), type=Path,
                        help="drive real hardware through files: write each command profile to "
                             "OUTBOX, wait for its measurement in INBOX")
    parser.add_argument("--timeout", type=float, default=3600.0,
                        help="with --hardware: seconds to wait for a measurement (default 3600)")
    parser.add_argument("--poll", type=float, default=1.0,
                        help="with --hardware: seconds between looks into INBOX (default 1)")
    parser.add_argument("--discard-from", type=int, metavar="N",
                        help="drop the stored experiments N, N+1, ... (and their iterations) "
                             "and measure them again; with --hardware their replies in INBOX "
                             "are moved aside")


def execute(args: argparse.Namespace) -> int:
    """Run the campaign, print the final table and return 0.

    Examples
    --------
    A whole campaign is too slow for an example (see :func:`runs.campaign.run_study` for a
    tiny one); a bad study file is refused before anything runs:

    >>> import tempfile
    >>> study = Path(tempfile.mkdtemp()) / "study.toml"
    >>> _ = study.write_text("[identification]\\nthreshold_db = 5.0\\n")
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> execute(parser.parse_args([str(study), "--out", str(study.parent / "run")]))
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: identification.threshold_db must be a finite number < 0, got 5.0
    """
    from runs.campaign import nominal_response, run_study  # the heavy imports: not for --help
    from runs.experimenters.hardware import FileExperimenter, SensorLimits
    from runs.study import StudyConfig

    if args.seed is not None and args.seed < 0:
        raise ValueError(f"--seed must be a whole number >= 0, got {args.seed}")
    for flag, value, least in (("--timeout", args.timeout, ">= 0"), ("--poll", args.poll, "> 0")):
        if not (math.isfinite(value) and (value >= 0 if least == ">= 0" else value > 0)):
            raise ValueError(f"{flag} must be a finite number of seconds {least}, got {value}")
    study = StudyConfig.from_toml(args.study) if args.study else StudyConfig()
    if args.seed is not None:
        study = study.with_value("run.seed", args.seed)
    settings = study.campaign_settings()
    progress = CampaignProgress(settings.max_iterations)
    experimenter = None
    discard = getattr(args, "discard_from", None)
    if discard is not None and discard < 1:
        raise ValueError(f"--discard-from must be a whole number >= 1, got {discard}")
    if args.hardware:
        speed = settings.input == "speed"
        experimenter = FileExperimenter(*args.hardware, timeout=args.timeout, poll=args.poll,
                                        units="rad/s" if speed else "N m",
                                        output="angle" if speed else "delta_angle",
                                        sensor=SensorLimits.of(study.gyro),
                                        model=nominal_response(study),
                                        log=lambda line: print(line, file=sys.stderr))
        if discard is not None:
            experimenter.discard_replies(discard)
    _, summary = run_study(study, args.out, experimenter=experimenter,
                           truth=experimenter is None, log=progress,
                           report=not args.no_report, discard_from=discard)
    print(format_summary(summary, args.out, report=not args.no_report))
    return 0


def wall_time_line(summary: dict) -> str:
    """The console's wall-time line: the campaign's compute time, a resume's, the process's.

    See :func:`runs.campaign.timing` for what each of ``summary.json``'s keys measures.

    Examples
    --------
    >>> wall_time_line({"wall_seconds": 12.34, "resume_wall_seconds": 0.21,
    ...                 "process_seconds": 3.5})  # doctest: +NORMALIZE_WHITESPACE
    'wall time                 12.3 s computing the campaign (first run); this resume 0.2 s;
     whole process 3.5 s (with start-up, imports and any report)'
    """
    resumed = summary.get("resume_wall_seconds")
    process = summary.get("process_seconds")
    text = f"wall time                 {summary['wall_seconds']:.1f} s computing the campaign"
    if resumed is not None:
        text += f" (first run); this resume {resumed:.1f} s"
    if process is not None:
        return text + f"; whole process {process:.1f} s (with start-up, imports and any report)"
    return text + " (without start-up and report)"


def format_summary(summary: dict, out: Path, report: bool = True) -> str:
    """The final table of ``satid run``: outcome, the checks' verdicts, then identified modes.

    Examples
    --------
    >>> summary = {"iterations": 2, "stop_reason": "threshold", "experiment_seconds": 600.0,
    ...            "max_weighted_uncertainty_db": -21.04, "worst_frequency_hz": 1.4376,
    ...            "threshold_db": -20.0, "reached_threshold": True, "wall_seconds": 12.34,
    ...            "fit_percent": 98.51, "residual_tests": {
    ...                "passed": True, "whiteness_passed": True, "autocorrelation_passed": True,
    ...                "independence_passed": True, "ljung_box_p_value": 0.42, "alpha": 0.01},
    ...            "mode_errors": [], "modes": [{"kind": "pole", "frequency_hz": 1.4376,
    ...            "frequency_sd_hz": 0.0012, "damping": 0.005, "damping_sd": 0.0003}]}
    >>> print(format_summary(summary, Path("out/default")))
    iterations                2  (stopped: threshold)
    experiment time           600 s
    max weighted uncertainty  -21.0 dB at 1.44 Hz  (threshold -20 dB, reached: yes)
    residual tests            PASS  (whiteness p = 0.42, autocorrelation PASS, independence PASS)
    simulation fit            98.5 %  (all data)
    verdict                   ACCEPT: threshold reached, residual tests pass, fit 98.5 %
    wall time                 12.3 s computing the campaign (without start-up and report)
    <BLANKLINE>
    mode    ident. Hz     ± sd  ident. ζ     ± sd
    pole       1.4376   0.0012    0.0050   0.0003
    <BLANKLINE>
    run folder: out/default  (report: out/default/report.html)
    >>> format_summary(summary, Path("out/default"), report=False).splitlines()[-1]
    'run folder: out/default'
    """
    from runs.console import mode_table, truth_table, verdict_lines
    from runs.physical import physical_lines

    reached = "yes" if summary["reached_threshold"] else "no"
    lines = [
        f"iterations                {summary['iterations']}  (stopped: {summary['stop_reason']})",
        f"experiment time           {summary['experiment_seconds']:.0f} s",
        f"max weighted uncertainty  {summary['max_weighted_uncertainty_db']:.1f} dB at "
        f"{summary['worst_frequency_hz']:.3g} Hz  (threshold {summary['threshold_db']:g} dB, "
        f"reached: {reached})",
        *verdict_lines(summary),
        wall_time_line(summary),
        "",
    ]
    lines.extend(truth_table(summary["mode_errors"], summary["modes"]) if summary["mode_errors"]
                 else mode_table(summary["modes"]))
    lines.extend(axes_lines(summary))
    shown = [row for row in summary.get("physical", [])  # axes_lines shows the inertias
             if not (summary.get("axes") and row["name"].startswith("inertia_"))]
    if shown:
        lines += ["", *physical_lines(shown)]
    tail = f"  (report: {out / 'report.html'})" if report else ""
    lines.append(f"\nrun folder: {out}{tail}")
    return "\n".join(lines)


def axes_lines(summary: dict) -> list[str]:
    """Per-axis outcome of a run of several axes, and its inertia rows (nothing for one axis).

    Examples
    --------
    >>> axis = {"iterations": 1, "experiment_seconds": 60.0, "max_weighted_uncertainty_db": -27.9,
    ...         "reached_threshold": True}
    >>> summary = {"axes": {"x": {**axis, "iterations": 2}, "y": axis},
    ...            "physical": [{"name": "inertia_yy", "value": 0.2981, "sd": 0.0003,
    ...                          "unit": "kg m^2", "truth": 0.2980}]}
    >>> print("\\n".join(axes_lines(summary)))
    <BLANKLINE>
    axis  iterations  experiment s  max weighted dB  reached
    x              2            60            -27.9  yes
    y              1            60            -27.9  yes
    <BLANKLINE>
    physical           value        ± sd        truth  unit
    inertia_yy        0.2981      0.0003       0.2980  kg m^2
    """
    axes = summary.get("axes")
    if not axes:
        return []
    lines = ["", "axis  iterations  experiment s  max weighted dB  reached"]
    for name, axis in axes.items():
        lines.append(f"{name:<4}  {axis['iterations']:>10}  {axis['experiment_seconds']:>12.0f}  "
                     f"{axis['max_weighted_uncertainty_db']:>15.1f}  "
                     f"{'yes' if axis['reached_threshold'] else 'no'}")
    rows = [row for row in summary.get("physical", []) if row["name"].startswith("inertia_")]
    if rows:
        lines += ["", "physical           value        ± sd        truth  unit"]
        for row in rows:
            truth = "" if row["truth"] is None else f"{row['truth']:.4f}"
            lines.append(f"{row['name']:<12}  {row['value']:>10.4f}  {row['sd']:>10.4f}  "
                         f"{truth:>11}  {row['unit']}")
    return lines
