"""Recorded experiments: stamped with the excitation that made them, checked on replay.

A campaign resumes by replaying its recorded experiments; each must hold the input the
campaign designs for its iteration.  In closed loop the measured input is excitation plus
controller, so the check compares the SHA-256 stamp of the excitation rather than the input.
"""

from __future__ import annotations

import hashlib

import numpy as np

from identification.data import Experiment
from identification.excitation import Excitation

__all__ = ["check_measured", "check_replay", "excitation_digest", "stamped"]


def excitation_digest(u: np.ndarray) -> str:
    """The SHA-256 (hex) of an input's samples as little-endian float64.

    Examples
    --------
    >>> excitation_digest(np.zeros(3)) == excitation_digest([0.0, 0.0, 0.0])
    True
    >>> len(excitation_digest(np.ones(2)))
    64
    """
    return hashlib.sha256(np.ascontiguousarray(u, dtype="<f8").tobytes()).hexdigest()


def stamped(measured: Experiment, excitation: Excitation) -> Experiment:
    """The experiment with the SHA-256 of the excitation that produced it in its metadata.

    In closed loop the measured input is excitation plus controller, so the replay check
    compares this stamp rather than the input itself.  The period is the excitation's (the
    experimenter's may differ from it in the last bits, and joint fits need one period).

    Examples
    --------
    >>> excitation = Excitation(np.ones(4), 0.05, "white", (0.1, 1.0))
    >>> record = stamped(Experiment(np.ones(4), np.zeros(4), 0.05 + 1e-17), excitation)
    >>> record.metadata["excitation_sha256"] == excitation_digest(excitation.u), record.dt
    (True, 0.05)
    """
    metadata = {**measured.metadata, "excitation_sha256": excitation_digest(excitation.u)}
    return Experiment(measured.u, measured.y, excitation.dt, measured.name, metadata)


def check_replay(index: int, excitation: Excitation, measured: Experiment) -> None:
    """Raise ValueError unless recorded experiment ``index`` came from ``excitation``.

    Its ``excitation_sha256`` stamp is compared when it has one, else its input.

    Examples
    --------
    >>> excitation = Excitation(np.ones(4), 0.05, "white", (0.1, 1.0))
    >>> check_replay(1, excitation, Experiment(np.ones(4), np.zeros(4), 0.05))
    >>> check_replay(2, excitation, Experiment(np.zeros(4), np.zeros(4), 0.05))
    Traceback (most recent call last):
    ...
    ValueError: recorded experiment 2 does not hold the input this study designs for \
iteration 2; it was made by a different study, seed or satid version (use another --out, or \
delete the folder to start over)
    """
    stamp = measured.metadata.get("excitation_sha256")
    same = (stamp == excitation_digest(excitation.u) if stamp is not None
            else np.array_equal(measured.u, excitation.u))
    if len(measured) != len(excitation) or not same:
        raise ValueError(
            f"recorded experiment {index} does not hold the input this study designs for "
            f"iteration {index}; it was made by a different study, seed or satid version "
            "(use another --out, or delete the folder to start over)"
        )


def check_measured(index: int, excitation: Excitation, measured: Experiment) -> None:
    """Raise ValueError unless a new measurement has the excitation's length and period.

    Examples
    --------
    >>> excitation = Excitation(np.ones(4), 0.05, "white", (0.1, 1.0))
    >>> check_measured(1, excitation, Experiment(np.ones(3), np.zeros(3), 0.05))
    Traceback (most recent call last):
    ...
    ValueError: experiment 1 returned 3 samples for an excitation of 4
    """
    if len(measured) != len(excitation):
        raise ValueError(f"experiment {index} returned {len(measured)} samples for an "
                         f"excitation of {len(excitation)}")
    if not np.isclose(measured.dt, excitation.dt, rtol=1e-9):
        raise ValueError(f"experiment {index} has dt = {measured.dt} s, expected {excitation.dt}")
