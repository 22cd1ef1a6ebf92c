"""Linear truth models: a wheel's torque to the bus rate about its axis [rad/s per N m].

Two independent derivations that must agree:

* :func:`linear_model` linearises the Exudyn kinematic tree about rest (all coordinates and
  rates zero, wheels not spinning) with ``exudyn.ComputeLinearizedSystem``, giving
  ``M q'' + D q' + K q = b u`` in the 11 tree coordinates, and keeps the minimal part (the
  controllable and observable subspace, found by an orthogonal staircase) of the state-space
  model from the torque on wheel 0 to the bus x-rate (``axis="y"`` / ``"z"``: wheel 1 / 2 to
  the bus y / z rate); :func:`inertia_tensor` is the three-wheel model's low-frequency limit.
* :func:`analytic_model` is the closed-form single-axis Lagrange model of bus + two mirrored
  panels + x-wheel, written out below.

Analytic roll model.  Coordinates: bus roll ``theta``, the roll-following panel flap
``phi = (phi_1 + phi_2) / 2`` and the wheel angle ``psi`` relative to the bus.  With ``d`` the
hinge distance from the x axis, ``r`` half the panel length, ``D = d + r``, ``J_c`` the panel's
inertia about its own centre and x, ``I_h = J_c + m r^2``, ``J_w`` the wheel spin inertia and
``J_0`` the roll inertia of everything except the x-wheel rotor, the kinetic energy is::

    T = 1/2 J_b theta'^2 + sum_i [1/2 m v_i^2 + 1/2 J_c (theta' + phi_i')^2]
        + 1/2 J_w (theta' + psi')^2,   v_i = z' + s_i (D theta' + r phi_i')

The z translation couples only with the antisymmetric flap ``phi_1 - phi_2``, so the roll
subsystem has ``M = [[J_0 + J_w, M12, J_w], [M12, M22, 0], [J_w, 0, J_w]]`` with
``M12 = 2 (I_h + m d r)``, ``M22 = 2 I_h``, spring ``2 k`` and damper ``2 c`` on ``phi``, and the
motor torque enters the ``psi`` equation only.  Eliminating ``psi`` and ``phi``::

    omega_x / u = -(M22 s^2 + 2 c s + 2 k) / (s [(J_0 M22 - M12^2) s^2 + 2 c J_0 s + 2 k J_0])

so the anti-resonance is the clamped panel mode ``sqrt(k / I_h)`` and the resonance lies above.

Modes (:func:`modes`): complex pairs are reported once (positive imaginary part) with
``frequency_hz = |s| / 2 pi`` and ``damping = -Re(s) / |s|``; real nonzero roots get damping
+-1; roots with ``|s| < 1e-6 |s|_max`` (the rigid-body integrator pole) are left out.

Examples
--------
>>> from spacecraft.config import SpacecraftConfig
>>> [(m.kind, round(m.frequency_hz, 4)) for m in modes(analytic_model(SpacecraftConfig()))]
[('pole', 1.4376), ('zero', 0.8)]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg

from spacecraft.config import SpacecraftConfig
from spacecraft.exudyn_model import build_tree_system, exudyn_module, solver_settings
from spacecraft.tree import axis_frame, box_inertia, tree_layout

__all__ = [
    "AXES", "Mode", "analytic_model", "finite_zeros", "frequency_response", "inertia_tensor",
    "linear_model", "minimal_part", "modes",
]

_RIGID = 1e-6
_ROLL_RATE = 3


@dataclass(frozen=True)
class Mode:
    """One flexible pole or zero pair of a linear model.

    Attributes
    ----------
    kind : str
        "pole" or "zero".
    frequency_hz : float
        Natural frequency ``|s| / (2 pi)`` [Hz].
    damping : float
        Damping ratio ``-Re(s) / |s|``.

    Examples
    --------
    >>> Mode("zero", 0.8, 0.01).kind
    'zero'
    """

    kind: str
    frequency_hz: float
    damping: float


def _span(matrix: np.ndarray, tol: float) -> np.ndarray:
    if matrix.size == 0:
        return matrix
    u, sigma, _ = np.linalg.svd(matrix, full_matrices=False)
    return u[:, sigma > tol]


def _controllable_basis(a: np.ndarray, b: np.ndarray, tol: float) -> np.ndarray:
    """Orthonormal basis of the controllable subspace (block Krylov with re-orthogonalisation)."""
    basis = _span(b, tol * max(1.0, np.linalg.norm(b)))
    newest = basis
    scale = tol * max(1.0, np.linalg.norm(a))
    while newest.shape[1] and basis.shape[1] < a.shape[0]:
        grown = a @ newest
        for _ in range(2):
            grown = grown - basis @ (basis.T @ grown)
        newest = _span(grown, scale)
        basis = np.hstack([basis, newest])
    return basis


def minimal_part(a: np.ndarray, b: np.ndarray, c: np.ndarray,
                 tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Controllable and observable part of ``(A, B, C)`` by orthogonal projections.

    Examples
    --------
    >>> import numpy as np
    >>> a = np.diag([-1.0, -2.0]); b = np.array([[1.0], [0.0]]); c = np.array([[1.0, 1.0]])
    >>> [m.shape for m in minimal_part(a, b, c)]
    [(1, 1), (1, 1), (1, 1)]
    """
    basis = _controllable_basis(a, b, tol)
    a, b, c = basis.T @ a @ basis, basis.T @ b, c @ basis
    basis = _controllable_basis(a.T, c.T, tol)
    return basis.T @ a @ basis, basis.T @ b, c @ basis


AXES = ("x", "y", "z")
"""Body axes by name; the wheel of index ``i`` (``wheels[i]``) drives axis ``AXES[i]``."""


def _linearised(config: SpacecraftConfig, axes: tuple[int, ...]
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C)`` of the tree linearised about rest: wheels ``axes`` torques to bus rates.

    Column ``i`` of B is the torque of wheel ``axes[i]``, row ``i`` of C the bus rate about
    body axis ``axes[i]`` (the Cardan rates at rest are the body rates).
    """
    if len(config.wheels) <= max(axes):
        raise ValueError(f"axis {AXES[max(axes)]} needs wheels[{max(axes)}], the spacecraft "
                         f"has {len(config.wheels)} wheels")
    layout = tree_layout(config)
    system = build_tree_system(layout, record=False)
    mass, stiffness, damping = exudyn_module().ComputeLinearizedSystem(
        system.mbs, solver_settings(1, config.integration_step))
    n = layout.size
    inverse = np.linalg.inv(mass)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-inverse @ stiffness, -inverse @ damping]])
    force = np.zeros((n, len(axes)))
    c = np.zeros((len(axes), 2 * n))
    for column, axis in enumerate(axes):
        force[layout.wheel_index + axis, column] = 1.0
        c[column, n + _ROLL_RATE + axis] = 1.0
    b = np.vstack([np.zeros((n, len(axes))), inverse @ force])
    return a, b, c


def _axis_number(axis: str) -> int:
    if axis not in AXES:
        raise ValueError(f"axis must be one of {', '.join(AXES)}, got {axis!r}")
    return AXES.index(axis)


def linear_model(config: SpacecraftConfig | None = None, axis: str = "x") -> control.StateSpace:
    """Exudyn model linearised about rest: one wheel's torque to the bus rate about its axis.

    Parameters
    ----------
    config : SpacecraftConfig, optional
        Defaults to ``SpacecraftConfig()``.
    axis : {"x", "y", "z"}
        The input is the torque of wheel ``0``, ``1`` or ``2`` (the x, y, z wheels), the
        output the bus rate about body x, y or z.  ``"x"`` (the default) is the roll model.

    Returns
    -------
    control.StateSpace
        Minimal SISO model [rad/s per N m].  The panels hinge about x, so on the default
        spacecraft the y and z models are rigid (one state: ``-1 / (J s)``, no modes).

    Examples
    --------
    >>> model = linear_model()
    >>> model.nstates, [m.kind for m in modes(model)]
    (3, ['pole', 'zero'])
    >>> pitch = linear_model(axis="y")
    >>> pitch.nstates, modes(pitch)
    (1, [])
    """
    config = SpacecraftConfig() if config is None else config
    a, b, c = minimal_part(*_linearised(config, (_axis_number(axis),)))
    return control.ss(a, b, c, np.zeros((1, 1)))


def inertia_tensor(config: SpacecraftConfig | None = None) -> np.ndarray:
    """The inertia the three wheels' torques see at low frequency, body axes [kg m^2].

    The linearised model from the three wheel torques to the three bus rates is
    ``G(s) -> -J^-1 W / s`` as ``s -> 0``, with ``W`` the wheels' unit spin axes as columns
    (the panels follow the bus on their springs); this returns that ``J``: the whole
    spacecraft about its centre of mass, less each wheel rotor's spin inertia about its own
    axis (a torque-driven rotor does not turn with the bus).  Needs three wheels with
    independent axes.

    Examples
    --------
    >>> np.diag(inertia_tensor()).round(4).tolist()
    [0.5722, 0.298, 0.6994]
    """
    config = SpacecraftConfig() if config is None else config
    a, b, c = minimal_part(*_linearised(config, (0, 1, 2)))
    s = 2j * math.pi * 1e-6
    response = c @ np.linalg.solve(s * np.eye(a.shape[0]) - a, b)
    axes = np.array([wheel.axis for wheel in config.wheels[:3]], dtype=float).T
    inverse = -np.real(s * response) @ np.linalg.inv(axes / np.linalg.norm(axes, axis=0))
    return np.linalg.inv(0.5 * (inverse + inverse.T))


def _roll_parameters(config: SpacecraftConfig) -> dict[str, float]:
    wheel = config.wheels[0]
    if abs(abs(wheel.axis[0]) - math.hypot(*wheel.axis)) > 1e-12 * math.hypot(*wheel.axis):
        raise ValueError(f"analytic_model needs wheels[0].axis along body x, got {wheel.axis}")
    panels = config.panels
    if len(panels) not in (0, 2):
        raise ValueError(f"analytic_model needs 0 or 2 panels, got {len(panels)}")
    if panels:
        first, second = panels
        mirrored = (first.hinge_position[0], -first.hinge_position[1], first.hinge_position[2])
        same = (first.mass, first.size, first.hinge_stiffness, first.hinge_damping)
        if (second.hinge_position != mirrored or first.hinge_position[2] != 0.0
                or same != (second.mass, second.size, second.hinge_stiffness,
                            second.hinge_damping)
                or any(p.hinge_axis[2] != 0.0 for p in panels)):
            raise ValueError("analytic_model needs two identical panels hinged about x at "
                             "mirrored positions (x, +-d, 0)")
    roll = box_inertia(config.bus.mass, config.bus.size)[0, 0]
    for other in config.wheels[1:]:
        frame = axis_frame(other.axis)
        tensor = frame @ np.diag([other.spin_inertia, other.transverse_inertia,
                                  other.transverse_inertia]) @ frame.T
        roll += tensor[0, 0]
    values = {"sign": math.copysign(1.0, wheel.axis[0]), "J0": roll, "M12": 0.0, "M22": 0.0,
              "k": 0.0, "c": 0.0}
    if panels:
        panel = panels[0]
        mass, (_, length, thickness) = panel.mass, panel.size
        d, r = abs(panel.hinge_position[1]), length / 2.0
        own = mass * (length**2 + thickness**2) / 12.0
        hinge = own + mass * r * r
        values.update(J0=roll + 2.0 * (own + mass * (d + r) ** 2), M12=2.0 * (hinge + mass * d * r),
                      M22=2.0 * hinge, k=panel.hinge_stiffness, c=panel.hinge_damping)
    return values


def analytic_model(config: SpacecraftConfig | None = None) -> control.StateSpace:
    """Closed-form single-axis model: x-wheel torque to bus x-rate (continuous time).

    Valid for wheel 0 along body x and either no panels or two identical panels hinged about x
    at mirrored positions ``(x, +-d, 0)``; raises ValueError otherwise.  See the module
    docstring for the derivation.

    Examples
    --------
    >>> model = analytic_model()
    >>> model.nstates, [round(m.damping, 4) for m in modes(model)]
    (3, [0.018, 0.01])
    """
    config = SpacecraftConfig() if config is None else config
    p = _roll_parameters(config)
    if p["M22"] == 0.0:
        return control.ss(control.tf([-p["sign"]], [p["J0"], 0.0]))
    numerator = [-p["sign"] * p["M22"], -p["sign"] * 2.0 * p["c"], -p["sign"] * 2.0 * p["k"]]
    denominator = [p["J0"] * p["M22"] - p["M12"] ** 2, 2.0 * p["c"] * p["J0"],
                   2.0 * p["k"] * p["J0"], 0.0]
    return control.ss(control.tf(numerator, denominator))


def _roots_to_modes(roots: np.ndarray, kind: str, scale: float) -> list[Mode]:
    found = []
    for root in roots:
        size = abs(root)
        if size <= _RIGID * scale or root.imag < 0:
            continue
        if root.imag > 1e-9 * size:
            found.append(Mode(kind, float(size / (2 * math.pi)), float(-root.real / size)))
        else:
            found.append(Mode(kind, float(size / (2 * math.pi)), math.copysign(1.0, -root.real)))
    return found


def finite_zeros(model: control.StateSpace | control.TransferFunction) -> np.ndarray:
    """Finite invariant zeros of a SISO model from its Rosenbrock system pencil.

    With B and C scaled to unit norm, the generalized eigenvalues ``alpha / beta`` of
    ``([[A, B], [C, D]], [[I, 0], [0, 0]])`` larger than 1e8 times the pencil norm are the zeros
    at infinity and are dropped.

    Examples
    --------
    >>> import control
    >>> finite_zeros(control.tf([1, 3], [1, 2, 5])).round(12).tolist()
    [(-3+0j)]
    """
    system = control.ss(model)
    a, b, c, d = (np.atleast_2d(np.asarray(m, dtype=float))
                  for m in (system.A, system.B, system.C, system.D))
    n = a.shape[0]
    b_scale = max(float(np.linalg.norm(b)), 1e-300)
    c_scale = max(float(np.linalg.norm(c)), 1e-300)
    pencil = np.block([[a, b / b_scale], [c / c_scale, d / (b_scale * c_scale)]])
    weight = np.zeros_like(pencil)
    weight[:n, :n] = np.eye(n)
    alpha, beta = scipy.linalg.eig(pencil, weight, right=False, homogeneous_eigvals=True)
    finite = np.abs(alpha) < 1e8 * max(1.0, float(np.linalg.norm(pencil))) * np.abs(beta)
    return alpha[finite] / beta[finite]


def _continuous_roots(roots: np.ndarray, model) -> np.ndarray:
    if not model.isdtime(strict=True):
        return roots
    roots = roots[roots != 0]  # z = 0: infinitely fast, no mode
    return np.log(roots) / model.dt


def modes(model: control.StateSpace | control.TransferFunction) -> list[Mode]:
    """Flexible poles and zeros of a SISO model, poles first, each by frequency.

    Roots of a discrete-time model are mapped to the s-plane by ``s = ln(z) / dt`` first
    (roots at z = 0 are dropped; the sampling zero that ZOH discretisation puts near z = -1
    appears at the Nyquist frequency).

    Examples
    --------
    >>> import control
    >>> [(m.kind, round(m.frequency_hz, 3), round(m.damping, 3))
    ...  for m in modes(control.tf([1, 0.2, 4], [1, 0.4, 16, 0]))]
    [('pole', 0.637, 0.05), ('zero', 0.318, 0.05)]
    >>> discrete = control.c2d(control.tf([1.0], [1.0, 0.4, 16.0]), 0.05)
    >>> [(m.kind, round(m.frequency_hz, 3), round(m.damping, 3)) for m in modes(discrete)]
    [('pole', 0.637, 0.05), ('zero', 10.0, 0.002)]
    """
    poles = _continuous_roots(np.asarray(model.poles(), dtype=complex), model)
    zeros = _continuous_roots(finite_zeros(model), model)
    everything = np.concatenate([poles, zeros])
    scale = float(np.max(np.abs(everything))) if everything.size else 1.0
    found = []
    for kind, roots in (("pole", poles), ("zero", zeros)):
        found += sorted(_roots_to_modes(roots, kind, scale), key=lambda m: m.frequency_hz)
    return found


def frequency_response(model: control.StateSpace | control.TransferFunction,
                       f_hz: np.ndarray) -> np.ndarray:
    """Complex frequency response of a SISO model at frequencies in Hz.

    Discrete models are evaluated at ``z = exp(j 2 pi f dt)``.

    Examples
    --------
    >>> import control
    >>> frequency_response(control.tf([1], [1, 1]), [0.0]).tolist()
    [(1+0j)]
    """
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    if not np.all(np.isfinite(f)) or np.any(f < 0):
        raise ValueError("f_hz must be finite frequencies >= 0 [Hz]")
    omega = 2j * np.pi * f
    points = np.exp(omega * model.dt) if model.isdtime(strict=True) else omega
    return np.asarray(model.horner(points), dtype=complex).reshape(len(f))
