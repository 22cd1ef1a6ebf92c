"""Flexible-spacecraft plant: configuration, Exudyn simulation and linear truth models.

Examples
--------
>>> from spacecraft import SpacecraftConfig, analytic_model, linear_model, modes
>>> [m.kind for m in modes(linear_model(SpacecraftConfig()))]
['pole', 'zero']
"""

from spacecraft.config import BusConfig, PanelConfig, SpacecraftConfig, WheelConfig
from spacecraft.disturbances import DisturbanceConfig
from spacecraft.linear import Mode, analytic_model, frequency_response, linear_model, modes
from spacecraft.simulation import PlantState, SimulationResult, Spacecraft
from tomlconfig import ConfigError

__all__ = [
    "BusConfig",
    "ConfigError",
    "DisturbanceConfig",
    "Mode",
    "PanelConfig",
    "PlantState",
    "SimulationResult",
    "Spacecraft",
    "SpacecraftConfig",
    "WheelConfig",
    "analytic_model",
    "frequency_response",
    "linear_model",
    "modes",
]
