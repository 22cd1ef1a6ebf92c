"""The Exudyn system for a :class:`~spacecraft.tree.TreeLayout`: built quietly, never writing files.

Exudyn is imported once, in its fast build (``sys.exudynFast = True``, about 1.3x faster, no
range checks) unless the process imported it before; its import notice is swallowed and
``exudyn.config.printToConsole`` is switched off, so nothing reaches the terminal.

Examples
--------
>>> from spacecraft.config import SpacecraftConfig
>>> from spacecraft.tree import tree_layout
>>> system = build_tree_system(tree_layout(SpacecraftConfig()), record=False)
>>> system.mbs.systemData.ODE2Size()
11
"""

from __future__ import annotations

import contextlib
import functools
import io
import signal
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from spacecraft.tree import TreeLayout

__all__ = ["DeadlineExpiredError", "DeferredInterrupt", "PeriodStart", "TreeSystem",
           "build_tree_system", "deadline", "exudyn_module", "recorded_steps", "solve_periods",
           "solver_settings"]


@functools.cache
def exudyn_module() -> ModuleType:
    """Import Exudyn without any terminal output and return the module.

    Examples
    --------
    >>> exudyn_module().config.printToConsole
    False
    """
    if "exudyn" not in sys.modules and not hasattr(sys, "exudynFast"):
        sys.exudynFast = True
    with DeferredInterrupt(), contextlib.redirect_stdout(io.StringIO()):
        import exudyn
    exudyn.config.printToConsole = False
    return exudyn


@dataclass
class TreeSystem:
    """An assembled Exudyn system holding the spacecraft kinematic tree.

    Attributes
    ----------
    container : exudyn.SystemContainer
        Kept so that ``mbs`` stays alive.
    mbs : exudyn.MainSystem
    tree : int
        Object number of the ``ObjectKinematicTree``.
    coordinate_sensor, velocity_sensor : int or None
        Sensors storing every step's coordinates and velocities (None if not recorded).

    Examples
    --------
    >>> from spacecraft.config import SpacecraftConfig
    >>> from spacecraft.tree import tree_layout
    >>> build_tree_system(tree_layout(SpacecraftConfig())).coordinate_sensor
    0
    """

    container: Any
    mbs: Any
    tree: int
    coordinate_sensor: int | None
    velocity_sensor: int | None


def build_tree_system(
    layout: TreeLayout,
    base_rotation: np.ndarray | None = None,
    coordinates: np.ndarray | None = None,
    velocities: np.ndarray | None = None,
    record: bool = True,
) -> TreeSystem:
    """Build and assemble the kinematic tree in a new Exudyn system (zero gravity).

    Parameters
    ----------
    layout : TreeLayout
    base_rotation : ndarray, shape (3, 3), optional
        Reference rotation of the Cardan base (identity if omitted).
    coordinates, velocities : ndarray, shape (n,), optional
        Initial joint coordinates and their rates (zero if omitted).
    record : bool
        Add sensors that store the coordinates and velocities at every step.

    Returns
    -------
    TreeSystem

    Examples
    --------
    >>> import numpy as np
    >>> from spacecraft.config import SpacecraftConfig
    >>> from spacecraft.tree import tree_layout
    >>> rates = np.zeros(11); rates[3] = 0.1
    >>> system = build_tree_system(tree_layout(SpacecraftConfig()), velocities=rates)
    >>> system.mbs.systemData.GetODE2Coordinates_t()[3]
    np.float64(0.1)
    """
    exu = exudyn_module()
    from exudyn.itemInterface import NodeGenericODE2, ObjectKinematicTree, SensorNode

    n = layout.size
    q0 = np.zeros(n) if coordinates is None else np.asarray(coordinates, dtype=float)
    v0 = np.zeros(n) if velocities is None else np.asarray(velocities, dtype=float)
    frames = np.array(layout.transformations)
    if base_rotation is not None:
        frames[3] = base_rotation
    container = exu.SystemContainer()
    mbs = container.AddSystem()
    node = mbs.AddNode(NodeGenericODE2(
        referenceCoordinates=[0.0] * n, initialCoordinates=q0.tolist(),
        initialCoordinates_t=v0.tolist(), numberOfODE2Coordinates=n))
    tree = mbs.AddObject(ObjectKinematicTree(
        nodeNumber=node,
        jointTypes=[getattr(exu.JointType, kind) for kind in layout.joint_kinds],
        linkParents=list(layout.parents),
        jointTransformations=exu.Matrix3DList(list(frames)),
        jointOffsets=exu.Vector3DList(list(layout.offsets)),
        linkInertiasCOM=exu.Matrix3DList(list(layout.inertias)),
        linkCOMs=exu.Vector3DList(list(layout.coms)),
        linkMasses=layout.masses.tolist(),
        gravity=[0.0, 0.0, 0.0],
        jointForceVector=[0.0] * n,
        jointPositionOffsetVector=[0.0] * n,
        jointVelocityOffsetVector=[0.0] * n,
        jointPControlVector=layout.stiffness.tolist(),
        jointDControlVector=layout.damping.tolist(),
        visualization={"show": False, "showLinks": False, "showJoints": False,
                       "color": [-1.0] * 4, "graphicsDataList": []},
    ))
    sensors: list[int | None] = [None, None]
    if record:
        kinds = (exu.OutputVariableType.Coordinates, exu.OutputVariableType.Coordinates_t)
        sensors = [mbs.AddSensor(SensorNode(nodeNumber=node, storeInternal=True,
                                            writeToFile=False, outputVariableType=kind))
                   for kind in kinds]
    mbs.Assemble()
    return TreeSystem(container, mbs, int(tree), sensors[0], sensors[1])


def solver_settings(steps: int, step: float) -> Any:
    """Fixed-step explicit RK44 settings that write no files and print nothing.

    Parameters
    ----------
    steps : int
        Number of integration steps.
    step : float
        Integration step [s].

    Examples
    --------
    >>> settings = solver_settings(10, 0.025)
    >>> settings.timeIntegration.endTime, settings.solution.file.write
    (0.25, False)
    """
    exu = exudyn_module()
    settings = exu.SimulationSettings()
    integration = settings.timeIntegration
    integration.startTime = 0.0
    integration.endTime = steps * step
    integration.numberOfSteps = steps
    integration.automaticStepSize = False
    integration.adaptiveStep = False
    integration.verboseMode = 0
    integration.explicit.computeEndOfStepAccelerations = False
    settings.solution.file.write = False
    settings.solution.sensors.writePeriod = 0.0
    settings.show.computationTime = False
    return settings


class DeferredInterrupt:
    """Hold Ctrl-C back while Exudyn's C++ code runs, and raise it once that code has returned.

    A ``KeyboardInterrupt`` raised inside a Python function that C++ calls (a pre-step user
    function, a property getter) turns into a ``SystemError`` with a long traceback.  Inside
    this context, SIGINT only sets :attr:`pending` (a :class:`PeriodStart` then stops the
    solver at its next call); on leaving, a pending interrupt is raised as a plain
    ``KeyboardInterrupt``.  Only Python's default handler in the main thread is replaced: a
    handler of the caller's own, an ignored SIGINT or another thread are left as they are.

    Examples
    --------
    >>> with DeferredInterrupt() as held:
    ...     held.pending
    False
    >>> try:
    ...     with DeferredInterrupt() as held:
    ...         held._hold(signal.SIGINT, None)  # what Ctrl-C does in here
    ...         print("the C++ call returns first")
    ... except KeyboardInterrupt:
    ...     print("then KeyboardInterrupt")
    the C++ call returns first
    then KeyboardInterrupt
    """

    def __init__(self) -> None:
        self.pending = False
        self._previous: Any = None

    def __enter__(self) -> DeferredInterrupt:
        if (threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGINT) is signal.default_int_handler):
            self._previous = signal.signal(signal.SIGINT, self._hold)
        return self

    def _hold(self, signum: int, frame: Any) -> None:
        self.pending = True

    def __exit__(self, kind: Any, value: Any, traceback: Any) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None
        if self.pending and (kind is None or kind is KeyboardInterrupt):
            raise KeyboardInterrupt from None


class DeadlineExpiredError(Exception):
    """This thread's :func:`deadline` passed while an Exudyn solve ran (it was stopped)."""


_DEADLINE = threading.local()


@contextlib.contextmanager
def deadline(seconds: float) -> Iterator[None]:
    """Stop every Exudyn solve of this thread once ``seconds`` have passed.

    The cooperative twin of a held Ctrl-C for threads that no signal reaches (a Dask worker
    runs its tasks in threads): :class:`PeriodStart` looks at the deadline before every
    integration step and stops the solver there; :func:`solve_periods` then raises
    :class:`DeadlineExpiredError`.  Nested deadlines keep the earliest one.

    Examples
    --------
    >>> from spacecraft.config import SpacecraftConfig
    >>> from spacecraft.tree import tree_layout
    >>> class Idle(PeriodStart):
    ...     def start_period(self, mbs, step):
    ...         pass
    >>> system = build_tree_system(tree_layout(SpacecraftConfig()), record=False)
    >>> with deadline(0.0):
    ...     solve_periods(system.mbs, Idle(substeps=2), 8, 0.025)
    Traceback (most recent call last):
    ...
    spacecraft.exudyn_model.DeadlineExpiredError: deadline passed at integration step 0
    """
    previous = getattr(_DEADLINE, "at", None)
    at = time.monotonic() + seconds
    _DEADLINE.at = at if previous is None else min(at, previous)
    try:
        yield
    finally:
        _DEADLINE.at = previous


class PeriodStart:
    """Pre-step user function that acts once, at the first integration step of each period.

    Exudyn calls a pre-step function before every step; with ``substeps`` steps per control
    period, :meth:`start_period` runs at steps 0, ``substeps``, ``2 substeps``, ... (counted
    by calls, since the time Exudyn passes is the end of the coming step).  An exception there
    is kept in :attr:`error` and stops the solver; the caller raises it after the solve.  So
    does a Ctrl-C held back by :attr:`interrupt` (set by :func:`solve_periods`), and the
    passing of the thread's :func:`deadline` (read into :attr:`deadline` by :func:`solve_periods`).
    :meth:`within_period` runs before every other step (for a sensor that samples the state
    between period starts); its errors are kept the same way.

    Examples
    --------
    >>> class Count(PeriodStart):
    ...     def start_period(self, mbs, step):
    ...         self.seen.append(step)
    >>> count = Count(substeps=2)
    >>> count.seen = []
    >>> [count(None, 0.0) for _ in range(5)], count.seen
    ([True, True, True, True, True], [0, 2, 4])
    """

    def __init__(self, substeps: int):
        self.substeps = substeps
        self.step = 0
        self.error: BaseException | None = None
        self.interrupt: DeferredInterrupt | None = None
        self.deadline: float | None = None  # the thread's deadline, read once per solve

    def __call__(self, mbs: Any, t: float) -> bool:
        if self.interrupt is not None and self.interrupt.pending:
            self.error = KeyboardInterrupt()
            return False
        if self.deadline is not None and time.monotonic() >= self.deadline:
            self.error = DeadlineExpiredError(f"deadline passed at integration step {self.step}")
            return False
        step = self.step
        self.step += 1
        try:
            if step % self.substeps:
                self.within_period(mbs, step)
            else:
                self.start_period(mbs, step)
        except BaseException as err:  # Ctrl-C too: reported after the solver returns
            self.error = err
            return False
        return True

    def start_period(self, mbs: Any, step: int) -> None:
        """Set the inputs of the control period that starts at integration step ``step``."""
        raise NotImplementedError

    def within_period(self, mbs: Any, step: int) -> None:
        """Called before the other integration steps of a period (default: nothing)."""


def recorded_steps(mbs: Any, sensor: int, steps: int, step: float) -> np.ndarray:
    """Values a sensor stored at every integration step, t = 0, h, ..., steps h (checked).

    Exudyn sometimes stores the final row twice; rows closer than half a step to the previous
    one are dropped, then the count and the times are checked.

    Raises
    ------
    RuntimeError
        If the sensor did not store exactly one row per step.

    Examples
    --------
    The spacecraft tumbling at 0.1 rad/s about its first Cardan axis, for 8 steps of 25 ms:

    >>> from spacecraft.config import SpacecraftConfig
    >>> from spacecraft.tree import tree_layout
    >>> rates = np.zeros(11); rates[3] = 0.1
    >>> system = build_tree_system(tree_layout(SpacecraftConfig()), velocities=rates)
    >>> class Idle(PeriodStart):
    ...     def start_period(self, mbs, step):
    ...         pass
    >>> solve_periods(system.mbs, Idle(substeps=2), 8, 0.025)
    >>> q = recorded_steps(system.mbs, system.coordinate_sensor, 8, 0.025)
    >>> v = recorded_steps(system.mbs, system.velocity_sensor, 8, 0.025)
    >>> q.shape, round(float(q[-1, 3]), 9), float(v[0, 3])
    ((9, 11), 0.02, 0.1)
    >>> recorded_steps(system.mbs, system.coordinate_sensor, 10, 0.025)
    Traceback (most recent call last):
    ...
    RuntimeError: Exudyn recorded 9 rows for 11 steps
    """
    data = np.asarray(mbs.GetSensorStoredData(sensor))
    data = data[np.concatenate([[True], np.diff(data[:, 0]) > 0.5 * step])]
    expected = np.arange(steps + 1) * step
    if len(data) != steps + 1 or np.max(np.abs(data[:, 0] - expected)) > 1e-6 * step * steps:
        raise RuntimeError(f"Exudyn recorded {len(data)} rows for {steps + 1} steps")
    return data[:, 1:]


def solve_periods(mbs: Any, controller: PeriodStart, steps: int, step: float) -> None:
    """Integrate ``steps`` explicit RK44 steps of ``step`` [s] with ``controller`` before each.

    Raises
    ------
    Exception
        Whatever the controller raised during the solve.
    RuntimeError
        If the solver stopped early (Exudyn returns partial data without an error).

    Examples
    --------
    A controller that acts at every second step runs at steps 0, 2, 4 and 6; an error it
    raises stops the solve and is raised again:

    >>> from spacecraft.config import SpacecraftConfig
    >>> from spacecraft.tree import tree_layout
    >>> class Log(PeriodStart):
    ...     def start_period(self, mbs, step):
    ...         if step == self.fail_at:
    ...             raise ValueError(f"no command for step {step}")
    ...         self.seen.append(step)
    >>> controller = Log(substeps=2)
    >>> controller.seen, controller.fail_at = [], None
    >>> system = build_tree_system(tree_layout(SpacecraftConfig()), record=False)
    >>> solve_periods(system.mbs, controller, 8, 0.025)
    >>> controller.seen, controller.step
    ([0, 2, 4, 6], 8)
    >>> controller = Log(substeps=2)
    >>> controller.seen, controller.fail_at = [], 4
    >>> system = build_tree_system(tree_layout(SpacecraftConfig()), record=False)
    >>> solve_periods(system.mbs, controller, 8, 0.025)
    Traceback (most recent call last):
    ...
    ValueError: no command for step 4
    """
    solver = exudyn_module().DynamicSolverType.RK44
    mbs.SetPreStepUserFunction(controller)
    controller.deadline = getattr(_DEADLINE, "at", None)
    with DeferredInterrupt() as controller.interrupt:
        solved = mbs.SolveDynamic(solver_settings(steps, step), solverType=solver,
                                  showHints=False, showCausingItems=False)
    controller.interrupt = None
    if controller.error is not None:
        raise controller.error
    if not solved or controller.step != steps:
        raise RuntimeError(f"Exudyn solver stopped after {controller.step} of {steps} steps")
