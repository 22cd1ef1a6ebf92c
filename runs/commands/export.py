"""``satid export RUN_DIR [--format json | mat | csv] [--out PATH]``: the final model, portable.

- ``json``: the model file itself (``identification.load_model`` reads it back exactly);
- ``mat``: a MATLAB file (``scipy.io.savemat``) with MATLAB's ``idpoly`` names ``A``, ``B``,
  ``C``, ``D``, ``F`` (row vectors in powers of ``q^-1``, B with its ``nk`` leading zeros),
  ``Ts``, ``NoiseVariance``, the parameter ``Covariance`` (order a, b, c, d, f), the
  ``Structure`` and ``NoiseIntegrator``, and on the run's frequency grid ``f_hz``, the complex
  response ``G`` with ``sigma_G`` and the disturbance spectrum ``Phi_v``;
- ``csv``: one row per frequency: f [Hz], |G|, phase [deg], sigma_G and Phi_v.

When the run identified physical parameters (``summary.json`` ``physical`` and the grey-box
model ``physical_model.json``), every format carries them: the JSON gains ``physical`` (the
rows {name, value, sd, unit, truth}) and ``physical_state_space`` (the continuous-time
physical plant ``A``, ``B``, ``C``, ``D``, torque [N m] to bus x-rate [rad/s], at the
estimate; states: the flap angle(s), the bus x-rate, the flap rate(s)); the MAT file
``PhysicalNames``, ``PhysicalValues``, ``PhysicalSD``, ``PhysicalTruth`` (NaN where
unknown), ``PhysicalUnits`` and ``PhysicalA`` .. ``PhysicalD``; the CSV starts with the same
table and matrices as ``#`` comment lines.

The model is ``RUN_DIR/model.json`` (older folders: the last ``iterations/NN.json``); the
grid is the last iteration's. Default output ``RUN_DIR/model_export.<format>``.
"""

from __future__ import annotations

import argparse
import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import scipy.io

from identification import GreyboxModel, PolynomialModel, load_model
from runs.store import atomic_write

__all__ = ["FORMATS", "Physical", "add_arguments", "execute", "export_model", "read_model",
           "read_physical"]

FORMATS = ("json", "mat", "csv")


def read_model(run_dir: Path) -> tuple[PolynomialModel, np.ndarray]:
    """The final model of a run folder and the frequency grid [Hz] of its last iteration.

    Raises FileNotFoundError (one line) when the folder holds neither file.
    """
    iterations = sorted((run_dir / "iterations").glob("[0-9][0-9].json"))
    path = run_dir / "model.json"
    if not path.is_file():
        if not iterations:
            raise FileNotFoundError(f"{run_dir}: no model.json and no iterations/NN.json "
                                    "(not a run folder of satid run or satid identify)")
        path = iterations[-1]
    model = load_model(path)
    f_hz = None
    if iterations:
        f_hz = json.loads(iterations[-1].read_text(encoding="utf-8")).get("f_hz")
    if not f_hz:
        nyquist = 0.5 / model.dt
        f_hz = np.geomspace(nyquist * 1e-3, 0.98 * nyquist, 400)
    return model, np.asarray(f_hz, dtype=float)


Physical = tuple[list[dict[str, Any]], dict[str, list[list[float]]]]
"""A run's physical rows and the continuous-time state space ``{"A", "B", "C", "D"}``."""


def read_physical(run_dir: Path) -> Physical | None:
    """The physical parameters of a run folder, or None when it identified none.

    Examples
    --------
    >>> import tempfile
    >>> read_physical(Path(tempfile.mkdtemp())) is None
    True
    """
    summary, path = run_dir / "summary.json", run_dir / "physical_model.json"
    if not (summary.is_file() and path.is_file()):
        return None
    rows = json.loads(summary.read_text(encoding="utf-8")).get("physical") or []
    if not rows:
        return None
    matrices = GreyboxModel.load(path).continuous_matrices
    return rows, {key: m.tolist() for key, m in zip("ABCD", matrices, strict=True)}


def _physical_json(physical: Physical) -> dict[str, Any]:
    rows, space = physical
    return {"physical": [{k: row[k] for k in ("name", "value", "sd", "unit", "truth")}
                         for row in rows],
            "physical_state_space": space}


def _physical_mat(physical: Physical) -> dict[str, Any]:
    rows, space = physical
    return {"PhysicalNames": np.array([r["name"] for r in rows], dtype=object),
            "PhysicalValues": np.array([r["value"] for r in rows]),
            "PhysicalSD": np.array([r["sd"] for r in rows]),
            "PhysicalTruth": np.array([np.nan if r["truth"] is None else r["truth"]
                                       for r in rows]),
            "PhysicalUnits": np.array([r["unit"] for r in rows], dtype=object),
            **{f"Physical{key}": np.array(value, dtype=float) for key, value in space.items()}}


def _physical_csv(physical: Physical) -> list[str]:
    rows, space = physical
    lines = ["# physical parameter,value,sd,unit,truth"]
    lines += [f"# {r['name']},{r['value']!r},{r['sd']!r},{r['unit']},"
              f"{'' if r['truth'] is None else repr(r['truth'])}" for r in rows]
    lines += [f"# physical state space {key} = {json.dumps(value)}"
              for key, value in space.items()]
    return lines


def export_model(model: PolynomialModel, f_hz: np.ndarray, fmt: str,
                 physical: Physical | None = None) -> bytes:
    """The bytes of ``model`` in format ``fmt`` (module docstring).

    Examples
    --------
    >>> from identification import OeModel
    >>> m = OeModel.from_polynomials(b=[0.0, 0.5], f=[1.0, -0.5], dt=0.1)
    >>> print(export_model(m, np.array([0.1, 1.0]), "csv").decode())  # doctest: +ELLIPSIS
    # OE nb=1 nf=1 nk=1, dt = 0.1 s
    f_hz,magnitude,phase_deg,sigma_G,disturbance_spectrum
    0.1,0.99...
    >>> mat = scipy.io.loadmat(io.BytesIO(export_model(m, np.array([0.1]), "mat")))
    >>> mat["F"].tolist(), float(mat["Ts"][0, 0]), str(mat["Structure"][0])
    ([[1.0, -0.5]], 0.1, 'oe')
    """
    if fmt == "json":
        if physical is None:
            return (model.to_json() + "\n").encode("utf-8")
        document = {**json.loads(model.to_json()), **_physical_json(physical)}
        return (json.dumps(document) + "\n").encode("utf-8")
    G, sigma = model.frequency_response_uncertainty(f_hz)
    with np.errstate(divide="ignore"):
        phi = model.disturbance_spectrum(f_hz)
    if fmt == "mat":
        buffer = io.BytesIO()
        scipy.io.savemat(buffer, {
            "A": model.a[None, :], "B": model.b[None, :], "C": model.c[None, :],
            "D": model.d[None, :], "F": model.f[None, :], "nk": model.nk, "Ts": model.dt,
            "NoiseVariance": model.noise_variance, "Covariance": model.parameter_covariance,
            "Structure": model.STRUCTURE, "NoiseIntegrator": int(model.integrator),
            "f_hz": f_hz[:, None], "G": G[:, None], "sigma_G": sigma[:, None],
            "Phi_v": phi[:, None], **({} if physical is None else _physical_mat(physical))})
        return buffer.getvalue()
    if fmt != "csv":
        raise ValueError(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    lines = [f"# {model.label}, dt = {model.dt:g} s",
             *([] if physical is None else _physical_csv(physical)),
             "f_hz,magnitude,phase_deg,sigma_G,disturbance_spectrum"]
    phase = np.degrees(np.unwrap(np.angle(G)))
    columns = (f_hz, np.abs(G), phase, sigma, phi)
    lines += [",".join(repr(value) for value in row) for row in zip(
        *(column.tolist() for column in columns), strict=True)]
    return ("\n".join(lines) + "\n").encode("utf-8")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register ``RUN_DIR``, ``--format`` and ``--out``.

    Examples
    --------
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> args = parser.parse_args(["out/default", "--format", "mat"])
    >>> args.run_dir, args.format, args.out
    (PosixPath('out/default'), 'mat', None)
    """
    parser.add_argument("run_dir", type=Path, metavar="RUN_DIR",
                        help="run folder of satid run or satid identify")
    parser.add_argument("--format", choices=FORMATS, default="json",
                        help="json (the model file), mat (MATLAB idpoly fields and the "
                             "frequency response with sigma) or csv (f, |G|, phase, sigma_G, "
                             "disturbance spectrum); default json")
    parser.add_argument("--out", type=Path, help="output file (default "
                        "RUN_DIR/model_export.FORMAT)")


def execute(args: argparse.Namespace) -> int:
    """Export and print where the file went.

    Examples
    --------
    >>> import tempfile
    >>> from identification import ArmaxModel
    >>> folder = Path(tempfile.mkdtemp())
    >>> ArmaxModel.from_polynomials([1.0, -0.5], [0.0, 1.0], [1.0], dt=0.1).save(
    ...     folder / "model.json")
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> execute(parser.parse_args([str(folder), "--format", "csv"]))  # doctest: +ELLIPSIS
    model exported to .../model_export.csv
    0
    """
    model, f_hz = read_model(args.run_dir)
    out = args.out if args.out is not None else args.run_dir / f"model_export.{args.format}"
    if not out.parent.is_dir():
        raise FileNotFoundError(f"--out: folder {out.parent} does not exist")
    atomic_write(out, export_model(model, f_hz, args.format, read_physical(args.run_dir)))
    print(f"model exported to {out}")
    return 0
