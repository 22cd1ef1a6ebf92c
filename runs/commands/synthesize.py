"""``satid synthesize RUN_DIR``: a controller from a finished run's model, validated on the truth.

Reads the run folder's study and final model (``model.json``, else the last iteration's),
synthesises the attitude controller (:func:`acs.synthesize` with the study's ``[control]``
requirements, its x wheel's limits and its identification band, so that the flexible mode
is the model's least damped physical pole there), validates it on the truth plant
(:func:`runs.validation.validate`), writes ``controller.json`` and ``synthesis.npz``, and
rebuilds the report with its controller-synthesis section.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from acs import synthesize
from identification import load_model
from runs.report.page import read_run, write_report
from runs.store import RunFolder, exclusive
from runs.study import folder_study
from runs.validation import save_synthesis, validate, verdict
from tomlconfig import ConfigError

__all__ = ["add_arguments", "execute", "final_model_path"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``RUN_DIR`` and ``--no-report``.

    Examples
    --------
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> args = parser.parse_args(["out/default", "--no-report"])
    >>> args.run_dir, args.no_report
    ('out/default', True)
    """
    parser.add_argument("run_dir", metavar="RUN_DIR",
                        help="run folder written by 'satid run' (with study.toml and a model)")
    parser.add_argument("--no-report", action="store_true",
                        help="write controller.json only, not the figures and report.html")


def final_model_path(folder: RunFolder) -> Path:
    """``model.json``, else the last ``iterations/NN.json``; a one-line error when neither is there.

    Examples
    --------
    >>> import tempfile
    >>> final_model_path(RunFolder(tempfile.mkdtemp()))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    FileNotFoundError: run folder ... holds no model (no model.json and no iterations/NN.json)
    """
    model = folder.path / "model.json"
    if model.is_file():
        return model
    iterations = sorted((folder.path / "iterations").glob("[0-9][0-9].json"))
    if not iterations:
        raise FileNotFoundError(f"run folder {folder.path} holds no model (no model.json and "
                                "no iterations/NN.json)")
    return iterations[-1]


def execute(args: argparse.Namespace) -> int:
    """Synthesise, validate, write ``controller.json`` (and the report); print the verdict.

    Raises
    ------
    FileNotFoundError
        If ``args.run_dir`` is not a run folder or holds no model.
    ValueError
        If its study drives the testbed (a speed-commanded wheel), files are damaged, the
        model's sample period is not the study's control period, or no loop can be shaped
        on the model (a zero or non-finite frequency response): one line naming the file.

    Examples
    --------
    >>> import tempfile
    >>> execute(argparse.Namespace(run_dir=tempfile.mkdtemp(), no_report=True))
    ... # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    FileNotFoundError: ... is not a run folder (no study.toml)
    """
    folder = RunFolder(args.run_dir)
    study = folder_study(folder.study_text(), folder.path / "study.toml")
    if study is None:
        raise ConfigError("", f"{folder.path} is a 'satid identify' folder (its study.toml has "
                          "no plant): 'satid synthesize' needs a campaign's run folder")
    if study.run.plant != "spacecraft":
        raise ConfigError("run.plant", "must be 'spacecraft' for 'satid synthesize' (the "
                          f"testbed's wheel is speed-commanded), got {study.run.plant!r}")
    path = final_model_path(folder)
    model = load_model(path)
    if not args.no_report:
        read_run(folder.path)  # a folder the report cannot be read from is refused first
    if not math.isclose(model.dt, study.control_period, rel_tol=1e-9):
        raise ValueError(f"{path}: the model's dt = {model.dt:g} s is not the study's "
                         f"spacecraft.control_period = {study.control_period:g} s")
    with exclusive(folder.path):
        try:
            result = synthesize(model, study.requirements(),
                                band_hz=study.identification.band_hz)
        except (ValueError, ArithmeticError) as err:  # a model no loop can be shaped on
            raise ValueError(f"no controller from {path}: {err}") from None
        try:
            validation = validate(study, result)
        except (ValueError, ArithmeticError) as err:
            raise ValueError(f"the controller from {path} cannot be validated on the "
                             f"truth: {err}") from None
        save_synthesis(folder, result, validation)
        if not args.no_report:
            write_report(folder.path)
    print(verdict(result, validation))
    mode = result.flex_mode
    print("no flexible mode (no lightly damped physical pole in the band)" if mode is None
          else f"flexible mode {mode.frequency_hz:.4g} Hz, damping {mode.damping:.3g} (the "
               "least damped physical pole in the band)")
    print(f"controller written to {folder.path / 'controller.json'}")
    return 0
