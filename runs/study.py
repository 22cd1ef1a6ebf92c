"""The study file: one TOML document with the plant, the gyro, the identification and the run.

A study file may give any subset of the tables; everything else is the default (the paper's
simulation case: the 12U spacecraft, the G364PDC0 gyro, ARMAX 8/8/8, -20 dB).  ``satid config``
prints the fully resolved default.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from acs.requirements import Requirements
from acs.star_tracker import StarTrackerConfig
from gyro import GyroConfig
from identification.settings import CampaignSettings, SettingError
from runs.experimenters.testbed import design_torque_limit
from spacecraft import DisturbanceConfig, SpacecraftConfig
from spacecraft.linear import AXES
from spacecraft.stability import spacecraft_step_check, testbed_step_check
from spacecraft.testbed import TestbedConfig
from tomlconfig import (
    ConfigError,
    TomlConfig,
    check_fields,
    setting,
)
from tomlconfig.echo import echo

__all__ = ["ControlConfig", "IdentificationConfig", "RunConfig", "StudyConfig", "folder_study"]

_CAMPAIGN = CampaignSettings()
_REQUIRED = Requirements()


@dataclass(frozen=True)
class ControlConfig:
    """The ``[control]`` table: controller synthesis after identification, and its requirements.

    ``synthesize = true`` adds the SYNTHESIZE and VALIDATE states to the campaign and writes
    ``controller.json``; the requirement fields are those of :class:`acs.Requirements` (the
    wheel's limits come from ``[spacecraft]``); ``slew_deg`` and ``hold_s`` shape the nonlinear
    validation (a slew about x, then a hold, on the Exudyn plant).

    Examples
    --------
    >>> ControlConfig().phase_margin_deg
    35.0
    >>> ControlConfig(phase_margin_deg=90.0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: phase_margin_deg must be in (0, 90) deg, got 90.0
    """

    synthesize: bool = setting(False, doc="synthesise and validate a controller after "
                               "identification")
    gain_margin_db: float = setting(_REQUIRED.gain_margin_db, doc="smallest gain margin [dB]")
    phase_margin_deg: float = setting(_REQUIRED.phase_margin_deg,
                                      doc="smallest phase margin [deg]")
    peak_sensitivity_db: float = setting(_REQUIRED.peak_sensitivity_db,
                                         doc="largest |S| [dB]")
    delay_margin_periods: float = setting(_REQUIRED.delay_margin_periods,
                                          doc="smallest delay margin [control periods]")
    flex_attenuation_db: float = setting(_REQUIRED.flex_attenuation_db,
                                         doc="|L| over the flexible mode to gain-stabilise [dB]")
    flex_band: float = setting(_REQUIRED.flex_band, doc="flexible-mode band half-width "
                               "[fraction of its frequency]")
    slew_deg: float = setting(_REQUIRED.step_deg, doc="attitude step the design and the "
                              "validation slew use [deg]")
    hold_s: float = setting(60.0, gt=0, doc="validation run length after the slew starts [s]")
    max_overshoot_percent: float = setting(_REQUIRED.max_overshoot_percent, ge=0,
                                           allow_inf=True, doc="largest overshoot of the slew "
                                           "[% of the slew]; inf: not checked")
    max_settling_s: float = setting(_REQUIRED.max_settling_s, gt=0, allow_inf=True,
                                    doc="longest 2 % settling time of the slew [s]; inf: not "
                                    "checked")

    def __post_init__(self) -> None:
        check_fields(self)
        self.requirements(torque_limit=1.0, momentum_capacity=1.0)

    def requirements(self, torque_limit: float, momentum_capacity: float,
                     min_crossover_hz: float = 0.0) -> Requirements:
        """The synthesis requirements for a wheel with these limits [N m], [N m s], and the
        lowest crossover [Hz] (the identification band's lower edge)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)
                  if f.name not in ("synthesize", "slew_deg", "hold_s")}
        try:
            return Requirements(**values, step_deg=self.slew_deg, torque_limit=torque_limit,
                                momentum_capacity=momentum_capacity,
                                min_crossover_hz=min_crossover_hz)
        except SettingError as err:
            raise ConfigError(err.field if err.field != "step_deg" else "slew_deg",
                              err.problem) from None


@dataclass(frozen=True)
class IdentificationConfig:
    """The ``[identification]`` table: orders, band, threshold, durations, limits use.

    Every field has the meaning of the :class:`identification.CampaignSettings` field of the
    same name; the wheel's torque limit and momentum capacity come from ``[spacecraft]``.

    Examples
    --------
    >>> IdentificationConfig().threshold_db
    -20.0
    >>> IdentificationConfig(max_iterations=0)
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: max_iterations must be a whole number >= 1, got 0
    """

    na: int = setting(_CAMPAIGN.na, doc="ARMAX order of A")
    nb: int = setting(_CAMPAIGN.nb, doc="ARMAX number of B coefficients")
    nc: int = setting(_CAMPAIGN.nc, doc="ARMAX order of C")
    nk: int = setting(_CAMPAIGN.nk, doc="input delay [samples]")
    structure: str = setting(_CAMPAIGN.structure, choices=("armax", "bj", "oe", "arx", "auto"),
                             doc="model structure")
    nd: int = setting(_CAMPAIGN.nd, doc="BJ order of D")
    nf: int = setting(_CAMPAIGN.nf, doc="BJ/OE order of F")
    noise_integrator: bool = setting(_CAMPAIGN.noise_integrator,
                                     doc="fixed integrator in the noise model")
    order_selection: str = setting(_CAMPAIGN.order_selection, choices=("fixed", "auto"),
                                   doc="auto: the loop chooses the structure; fixed: na, nb, nc")
    criterion: str = setting(_CAMPAIGN.criterion, choices=("bic", "validation"),
                             doc="order selection criterion")
    max_order: int = setting(_CAMPAIGN.max_order,
                             doc="largest order the structure search tries (0: up to 20)")
    structures: tuple[str, ...] = setting(_CAMPAIGN.structures,
                                          doc="structures that structure = 'auto' chooses among")
    band_hz: tuple[float, ...] = setting(_CAMPAIGN.band_hz, length=2, doc="band of interest [Hz]")
    threshold_db: float = setting(_CAMPAIGN.threshold_db, doc="stop threshold [dB]")
    stop: str = setting(_CAMPAIGN.stop, choices=("threshold", "certified"),
                        doc="stop at the threshold, or once a synthesised controller is certified")
    max_iterations: int = setting(_CAMPAIGN.max_iterations, doc="iteration limit")
    rescue: bool = setting(_CAMPAIGN.rescue,
                           doc="try Box-Jenkins when no searched structure validates")
    confirm_modes: bool = setting(_CAMPAIGN.confirm_modes,
                                  doc="stop only after a dwell over the physical modes")
    white_noise_duration: float = setting(_CAMPAIGN.white_noise_duration, doc="[s]")
    chirp_duration: float = setting(_CAMPAIGN.chirp_duration, doc="[s]")
    experiment_duration: float = setting(_CAMPAIGN.experiment_duration, doc="dwell [s]")
    momentum_margin: float = setting(_CAMPAIGN.momentum_margin, doc="fraction of capacity")
    rolloff_decades: float = setting(_CAMPAIGN.rolloff_decades, doc="weighting roll-off")
    max_bands: int = setting(_CAMPAIGN.max_bands, doc="bands per dwell experiment")
    adaptive_duration: bool = setting(_CAMPAIGN.adaptive_duration,
                                      doc="size each dwell from the uncertainty left")
    max_experiment_duration: float = setting(_CAMPAIGN.max_experiment_duration,
                                             doc="longest adaptive dwell or designed "
                                             "experiment [s]")
    design: str = setting(_CAMPAIGN.design, choices=("heuristic", "optimal"),
                          doc="experiments 3+: uncertain-band dwells or least-costly design")
    grid_points: int = setting(_CAMPAIGN.grid_points, doc="frequency grid size")
    reduce: bool = setting(_CAMPAIGN.reduce, doc="reduce the final model")

    def __post_init__(self) -> None:
        check_fields(self)
        # Everything the table decides alone; the wheel limits and the sample period come from
        # the plant, so the study checks the full settings (Nyquist included) once it has them.
        self.settings(torque_limit=1.0, momentum_capacity=1.0, seed=0,
                      dt=0.25 / max(self.band_hz[1], 1e-300))

    def settings(self, torque_limit: float, momentum_capacity: float, seed: int,
                 **wheel: Any) -> CampaignSettings:
        """Return the campaign settings for a wheel with these limits and a seed.

        ``wheel`` may add the input kind and wheel inertia of a speed-commanded wheel, and the
        control period ``dt``.
        """
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        try:
            return CampaignSettings(**values, torque_limit=torque_limit,
                                    momentum_capacity=momentum_capacity, seed=seed, **wheel)
        except SettingError as err:
            raise ConfigError(err.field, err.problem) from None


@dataclass(frozen=True)
class RunConfig:
    """The ``[run]`` table: the seed, which plant is driven, and open or closed loop.

    ``closed_loop = true`` runs every spacecraft experiment with a PD attitude hold of
    ``controller_bandwidth_hz`` (below the band of interest) on the excitation axis; the
    identification input is then the total wheel torque (:mod:`acs.attitude_hold`), and the
    excitation is designed within ``1 - controller_headroom`` of the torque limit so that the
    sum stays inside it.  ``attitude_determination`` says what the hold acts on: ``"mekf"``
    (the default) the on-board filter's estimate from the gyro and the ``[star_tracker]``,
    ``"truth"`` the plant's true attitude and rate (:mod:`runs.experimenters.closed_loop`).
    The hold acts on all three body axes, each on its own wheel.

    ``axes`` lists the body axes the campaign identifies, one campaign per axis in turn
    (:func:`runs.campaign.run_study`), each excited by its own wheel within that wheel's limits.

    Examples
    --------
    >>> RunConfig(seed=3)  # doctest: +NORMALIZE_WHITESPACE
    RunConfig(seed=3, plant='spacecraft', closed_loop=False, controller_bandwidth_hz=0.01,
              controller_damping=0.7, controller_headroom=0.3, attitude_determination='mekf',
              axes=('x',))
    >>> RunConfig(plant="rig")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: plant must be one of ...
    >>> RunConfig(axes=("x", "y", "x"))
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: axes must list distinct body axes from 'x', 'y', 'z' (at \
least one), got ['x', 'y', 'x']
    >>> RunConfig(axes=("y", "x"))
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: axes must start with 'x' when it lists x (the run folder's \
model, truth and controller are x's), got ['y', 'x']
    """

    seed: int = setting(0, ge=0, doc="seed of every random number of the run")
    plant: str = setting("spacecraft", choices=("spacecraft", "testbed"),
                         doc="plant the campaign drives: the 12U spacecraft or the testbed")
    closed_loop: bool = setting(False, doc="run experiments under the attitude hold")
    controller_bandwidth_hz: float = setting(0.01, gt=0, doc="attitude hold bandwidth [Hz]")
    controller_damping: float = setting(0.7, gt=0, le=10, doc="attitude hold damping ratio")
    controller_headroom: float = setting(0.3, ge=0, lt=1,
                                         doc="share of the torque limit kept for the hold")
    attitude_determination: str = setting("mekf", choices=("mekf", "truth"),
                                          doc="what the closed-loop hold acts on: the MEKF "
                                          "estimate or the true attitude")
    axes: tuple[str, ...] = setting(("x",), doc="body axes the campaign identifies, in order, "
                                    "each with its own wheel (x: wheels[0], y: [1], z: [2])")

    def __post_init__(self) -> None:
        check_fields(self)
        if not self.axes or any(a not in AXES for a in self.axes) or len(set(self.axes)) != len(
                self.axes):
            raise ConfigError("axes", "must list distinct body axes from 'x', 'y', 'z' (at "
                              f"least one), got {echo(list(self.axes))}")
        if "x" in self.axes and self.axes[0] != "x":  # x's model, truth and controller are
            raise ConfigError("axes", "must start with 'x' when it lists x (the run folder's "
                              f"model, truth and controller are x's), got "
                              f"{echo(list(self.axes))}")


@dataclass(frozen=True)
class StudyConfig(TomlConfig):
    """A whole study: ``[spacecraft]``, ``[disturbances]``, ``[testbed]``, ``[gyro]``,
    ``[star_tracker]``, ``[identification]``, ``[run]``.

    ``[disturbances]`` (:class:`spacecraft.DisturbanceConfig`) holds the orbit and the
    environmental torques on the spacecraft bus; all are off by default.

    ``run.plant`` says which plant table is driven; the other one is carried along unused.

    Examples
    --------
    >>> study = StudyConfig()
    >>> study.identification.na, study.run.seed
    (8, 0)
    >>> StudyConfig.from_dict({"identification": {"threshold_db": 5.0}})
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: identification.threshold_db must be a finite number < 0, got 5.0
    """

    spacecraft: SpacecraftConfig = field(default_factory=SpacecraftConfig)
    disturbances: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    testbed: TestbedConfig = field(default_factory=TestbedConfig)
    gyro: GyroConfig = field(default_factory=GyroConfig)
    star_tracker: StarTrackerConfig = field(default_factory=StarTrackerConfig)
    identification: IdentificationConfig = field(default_factory=IdentificationConfig)
    run: RunConfig = field(default_factory=RunConfig)
    control: ControlConfig = field(default_factory=ControlConfig)

    def __post_init__(self) -> None:
        check_fields(self)
        self._check_gyro_pairing()
        if self.run.plant == "spacecraft":
            self._check_wheel_axes()
        elif self.run.axes != ("x",):
            raise ConfigError("run.axes", "must be ['x'] for plant 'testbed' (its one wheel "
                              f"turns it about x), got {echo(list(self.run.axes))}")
        if self.run.closed_loop and self.run.plant != "spacecraft":
            raise ConfigError("run.closed_loop", "is only available for plant 'spacecraft' "
                              "(the testbed's wheel is speed-commanded)")
        if self.run.plant != "spacecraft":
            if self.control.synthesize:
                raise ConfigError("control.synthesize", "is only available for plant "
                                  "'spacecraft' (the testbed's wheel is speed-commanded)")
            if self.identification.stop == "certified":
                raise ConfigError("identification.stop", "'certified' is only available for "
                                  "plant 'spacecraft' (it synthesises a torque controller)")
        low = self.identification.band_hz[0]
        if self.run.closed_loop and self.run.controller_bandwidth_hz >= low:
            raise ConfigError("run.controller_bandwidth_hz", "must be below the band of "
                              f"interest, < {low:g} Hz, got "
                              f"{self.run.controller_bandwidth_hz:g}")
        try:
            for axis in self.run.axes if self.run.plant == "spacecraft" else ("x",):
                self.campaign_settings(axis)
        except ConfigError as err:
            raise err.within("identification") from None
        self._check_integration()

    def _check_wheel_axes(self) -> None:
        """Each identified axis (and, in closed loop, every axis the hold acts on) has its own
        wheel along it: ``wheels[0]`` along x, ``[1]`` along y, ``[2]`` along z."""
        wheels = self.spacecraft.wheels
        needed = AXES if self.run.closed_loop else self.run.axes
        for name in sorted(needed, key=AXES.index):
            index = AXES.index(name)
            why = ("the attitude hold acts on every axis" if name not in self.run.axes else
                   f"wheel {index} excites the identified {name} axis")
            axis = wheels[index].axis
            if len(axis) != 3 or abs(axis[index]) < 0.999 * math.hypot(*axis):
                raise ConfigError(f"spacecraft.wheels[{index}].axis", f"must be along body "
                                  f"{name}: {why}, got {list(axis)}")

    def _check_integration(self) -> None:
        """Refuse a driven plant whose integration would diverge, naming its fields."""
        check = testbed_step_check if self.run.plant == "testbed" else spacecraft_step_check
        try:
            check(self.testbed if self.run.plant == "testbed" else self.spacecraft)
        except ConfigError as err:
            raise err.within(self.run.plant) from None

    def _check_gyro_pairing(self) -> None:
        """The gyro delivers one sample per control period: ``output_rate = 1 / control_period``.

        The error names the field that left its default (the one the user set): the plant's
        ``control_period`` when the gyro rate is still the default, else ``gyro.output_rate``.
        """
        period, rate = self.control_period, self.gyro.output_rate
        if abs(rate * period - 1.0) <= 1e-9:
            return
        plant = self.run.plant
        if rate == GyroConfig().output_rate:
            raise ConfigError(f"{plant}.control_period", f"must equal 1 / gyro.output_rate = "
                              f"{1.0 / rate:g} s (one gyro sample per control period), got "
                              f"{period:g}; to change the period, set gyro.output_rate to 1 / "
                              "period as well")
        raise ConfigError("gyro.output_rate", f"must equal 1 / {plant}.control_period = "
                          f"{1.0 / period:g} Hz, got {rate:g}")

    def requirements(self) -> Requirements:
        """The ``[control]`` requirements with the x wheel's limits, and the crossover kept at
        or above the identification band's lower edge (``min_crossover_hz``).

        Examples
        --------
        >>> StudyConfig().requirements().torque_limit
        0.007
        """
        wheel = self.spacecraft.wheels[0]
        return self.control.requirements(wheel.torque_limit, wheel.momentum_capacity,
                                         self.identification.band_hz[0])

    @property
    def control_period(self) -> float:
        """Control (and gyro output) period of the driven plant [s]."""
        plant = self.testbed if self.run.plant == "testbed" else self.spacecraft
        return plant.control_period

    def campaign_settings(self, axis: str = "x") -> CampaignSettings:
        """Return the campaign's settings for the driven plant's wheel and this study's seed.

        The spacecraft's wheel of ``axis`` (x: ``wheels[0]``, y: ``[1]``, z: ``[2]``) takes
        torque commands within its torque limit and momentum capacity; the testbed's wheel
        takes speed commands, within the torque its speed loop may ask
        (:func:`runs.experimenters.testbed.design_torque_limit`) and its speed limit.

        Examples
        --------
        >>> StudyConfig().campaign_settings("y").bias_momentum
        0.0
        """
        if self.run.plant == "testbed":
            wheel = self.testbed.wheel
            return self.identification.settings(
                design_torque_limit(self.testbed), wheel.momentum_capacity, self.run.seed,
                input="speed", wheel_inertia=wheel.spin_inertia, dt=self.control_period)
        wheel = self.spacecraft.wheels[AXES.index(axis)]
        share = 1.0 - self.run.controller_headroom if self.run.closed_loop else 1.0
        return self.identification.settings(wheel.torque_limit * share, wheel.momentum_capacity,
                                            self.run.seed, dt=self.control_period,
                                            bias_momentum=wheel.initial_speed * wheel.spin_inertia)


def folder_study(text: str, path: str | Path) -> StudyConfig | None:
    """Validate a run folder's ``study.toml`` like any study file; errors name the file.

    A campaign's folder holds a whole study: it is returned.  A ``satid identify`` folder
    holds a ``[data]`` table and the ``[identification]`` settings it used: those settings
    are checked (:class:`identification.CampaignSettings`) and None is returned.

    Raises
    ------
    ConfigError
        ``PATH: <field> <problem>``, for text that is not TOML, nests too deeply, or holds a
        value a study file may not (e.g. ``band_hz = [1.0]``).

    Examples
    --------
    >>> folder_study(StudyConfig().to_toml(), "run/study.toml").run.seed
    0
    >>> folder_study('[data]\\ndt = 0.05\\n[identification]\\nband_hz = [1.0]\\n', "run/study.toml")
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: run/study.toml: identification.band_hz must be (low, high) \
with 0 < low < high, got (1.0,)
    """
    try:
        document = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, RecursionError, ValueError):
        document = None  # from_toml_text says what is wrong, naming the file
    try:
        if document is None or "data" not in document:
            return StudyConfig.from_toml_text(text, source=str(path))
        _identify_settings(document.get("identification", {}))
        return None
    except ValueError as err:
        message = str(err)
        raise ConfigError("", message if message.startswith(str(path))
                          else f"{path}: {message}") from None


def _identify_settings(table: Any) -> None:
    """Check the ``[identification]`` table a ``satid identify`` folder's study.toml holds."""
    if not isinstance(table, dict):
        raise ConfigError("identification", "must be a table")
    try:
        CampaignSettings(**{key: tuple(value) if isinstance(value, list) else value
                            for key, value in table.items()})
    except SettingError as err:
        raise ConfigError(f"identification.{err.field}", err.problem) from None
    except TypeError as err:  # a key CampaignSettings does not have, or a value of no type
        raise ConfigError("identification", f"is not a table of campaign settings ({err})"
                          ) from None
