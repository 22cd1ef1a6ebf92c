"""The spacecraft as one kinematic tree in minimal coordinates (pure data, no Exudyn).

Links, in order (one joint coordinate each):

====  ==========  ======  ==============================================
link  joint       parent  body
====  ==========  ======  ==============================================
0-2   prismatic   base    massless free base, inertial x, y, z position
3-5   revolute    2-4     massless (3, 4), then the bus (5): Cardan x-y-z
6...  revolute x  5       one per panel, hinge frame x = hinge axis
last  revolute x  5       three wheels, joint frame x = spin axis
====  ==========  ======  ==============================================

A wheel's imbalance is part of its rotor link: the static imbalance ``U`` puts the rotor's
centre of mass ``U / m`` along the link's y axis, the dynamic imbalance ``D`` is the x-y
product of inertia (inertia entry ``-D``), so both rotate with the wheel.

The bus attitude is ``R = R_ref Rx(a) Ry(b) Rz(c)``; ``R_ref`` is the joint transformation of
link 3 and lets the simulator re-zero the Cardan angles away from their singularity.

Examples
--------
>>> from spacecraft.config import SpacecraftConfig
>>> layout = tree_layout(SpacecraftConfig())
>>> layout.size, layout.panel_index, layout.wheel_index
(11, 6, 8)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from spacecraft.config import PanelConfig, SpacecraftConfig, WheelConfig

__all__ = ["BUS_LINK", "TreeLayout", "axis_frame", "box_inertia", "tree_layout"]

BUS_LINK = 5


@dataclass(frozen=True)
class TreeLayout:
    """Everything Exudyn's ``ObjectKinematicTree`` needs, as numpy arrays (SI units).

    Attributes
    ----------
    joint_kinds : tuple of str
        "PrismaticX" ... "RevoluteZ", one per link.
    parents : tuple of int
    transformations : ndarray, shape (n, 3, 3)
        Parent-joint to joint rotation per link (link 3's is the identity here).
    offsets : ndarray, shape (n, 3)
        Joint position in the parent joint frame [m].
    inertias : ndarray, shape (n, 3, 3)
        Link inertia about its centre of mass, in link coordinates [kg m^2].
    coms : ndarray, shape (n, 3)
        Centre of mass in link coordinates [m].
    masses : ndarray, shape (n,)
    stiffness, damping : ndarray, shape (n,)
        Joint spring [N m/rad] and damper [N m s/rad] (nonzero at panel hinges only).
    panel_index, wheel_index : int
        Coordinate index of the first panel hinge and of the first wheel.

    Examples
    --------
    >>> from spacecraft.config import SpacecraftConfig
    >>> layout = tree_layout(SpacecraftConfig())
    >>> layout.parents, float(layout.stiffness[layout.panel_index]) > 0
    ((-1, 0, 1, 2, 3, 4, 5, 5, 5, 5, 5), True)
    """

    joint_kinds: tuple[str, ...]
    parents: tuple[int, ...]
    transformations: np.ndarray
    offsets: np.ndarray
    inertias: np.ndarray
    coms: np.ndarray
    masses: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    panel_index: int
    wheel_index: int

    @property
    def size(self) -> int:
        """Number of links (= number of minimal coordinates)."""
        return len(self.parents)


def axis_frame(axis: tuple[float, ...]) -> np.ndarray:
    """Return a rotation matrix whose first column is the normalised ``axis``.

    Examples
    --------
    >>> frame = axis_frame((0.0, 0.0, 2.0))
    >>> frame[:, 0].tolist(), bool(np.allclose(frame.T @ frame, np.eye(3)))
    ([0.0, 0.0, 1.0], True)
    >>> axis_frame((1e300, 0.0, 0.0))[:, 0].tolist()
    [1.0, 0.0, 0.0]
    """
    x = np.asarray(axis, dtype=float)
    x = x / np.max(np.abs(x))  # scaled first: the norm of (1e300, 0, 0) must not overflow
    x = x / np.linalg.norm(x)
    helper = np.eye(3)[int(np.argmin(np.abs(x)))]
    y = np.cross(helper, x)
    y /= np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])


def box_inertia(mass: float, size: tuple[float, ...]) -> np.ndarray:
    """Inertia tensor of a uniform box about its centre, in its own axes [kg m^2].

    Examples
    --------
    >>> np.diag(box_inertia(12.0, (1.0, 2.0, 3.0))).tolist()
    [13.0, 10.0, 5.0]
    """
    a, b, c = size
    return mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def _panel_link(panel: PanelConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    frame = axis_frame(panel.hinge_axis)
    centre = np.array([0.0, panel.outward * panel.size[1] / 2.0, 0.0])
    inertia = frame.T @ box_inertia(panel.mass, panel.size) @ frame
    return frame, frame.T @ centre, inertia


def _wheel_link(wheel: WheelConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rotor frame, inertia about its centre of mass and centre of mass (imbalance included)."""
    inertia = np.diag([wheel.spin_inertia, wheel.transverse_inertia, wheel.transverse_inertia])
    inertia[0, 1] = inertia[1, 0] = -wheel.dynamic_imbalance
    com = np.array([0.0, wheel.static_imbalance / wheel.mass, 0.0])
    return axis_frame(wheel.axis), inertia, com


def tree_layout(config: SpacecraftConfig) -> TreeLayout:
    """Build the kinematic-tree description of a spacecraft configuration.

    Parameters
    ----------
    config : SpacecraftConfig

    Returns
    -------
    TreeLayout

    Examples
    --------
    >>> from spacecraft.config import SpacecraftConfig
    >>> layout = tree_layout(SpacecraftConfig())
    >>> round(float(layout.masses.sum()), 6), layout.joint_kinds[:6]
    (22.72, ('PrismaticX', 'PrismaticY', 'PrismaticZ', 'RevoluteX', 'RevoluteY', 'RevoluteZ'))
    """
    kinds = ["PrismaticX", "PrismaticY", "PrismaticZ", "RevoluteX", "RevoluteY", "RevoluteZ"]
    parents = [-1, 0, 1, 2, 3, 4]
    frames = [np.eye(3)] * 6
    offsets = [np.zeros(3)] * 6
    inertias = [np.zeros((3, 3))] * 5 + [box_inertia(config.bus.mass, config.bus.size)]
    coms = [np.zeros(3)] * 6
    masses = [0.0] * 5 + [config.bus.mass]
    stiffness = [0.0] * 6
    damping = [0.0] * 6
    for panel in config.panels:
        frame, com, inertia = _panel_link(panel)
        kinds.append("RevoluteX")
        parents.append(BUS_LINK)
        frames.append(frame)
        offsets.append(np.asarray(panel.hinge_position, dtype=float))
        inertias.append(inertia)
        coms.append(com)
        masses.append(panel.mass)
        stiffness.append(panel.hinge_stiffness)
        damping.append(panel.hinge_damping)
    for wheel in config.wheels:
        frame, inertia, com = _wheel_link(wheel)
        kinds.append("RevoluteX")
        parents.append(BUS_LINK)
        frames.append(frame)
        offsets.append(np.zeros(3))
        inertias.append(inertia)
        coms.append(com)
        masses.append(wheel.mass)
        stiffness.append(0.0)
        damping.append(0.0)
    return TreeLayout(
        joint_kinds=tuple(kinds),
        parents=tuple(parents),
        transformations=np.array(frames),
        offsets=np.array(offsets),
        inertias=np.array(inertias),
        coms=np.array(coms),
        masses=np.array(masses),
        stiffness=np.array(stiffness),
        damping=np.array(damping),
        panel_index=6,
        wheel_index=6 + len(config.panels),
    )
