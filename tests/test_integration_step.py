"""Stiffness and damping against the step size: refused before a run, with the fields named.

These configurations used to pass ``satid config`` and crash ``satid run`` with Exudyn's
"non-finite coordinates" (or diverge silently).  The check's verdict is tested against the
simulation itself: refused at the default substeps, the plant does diverge there, and at the
substeps the message asks for it does not.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from runs.cli import main
from spacecraft import PanelConfig, Spacecraft, SpacecraftConfig
from spacecraft.stability import rk4_amplification, spacecraft_step_check
from tomlconfig import ConfigError

SPACECRAFT = "[identification]\nmax_iterations = 1\n"
TESTBED = "[run]\nplant = 'testbed'\n[gyro]\noutput_rate = 20\n"
WHEELS = "[[spacecraft.wheels]]\naxis = [0, 1, 0]\n[[spacecraft.wheels]]\naxis = [0, 0, 1]\n"


@pytest.mark.parametrize(("text", "field"), [
    (SPACECRAFT + "[[spacecraft.wheels]]\nviscous_friction = 1e6\n" + WHEELS,
     "spacecraft.wheels[0].viscous_friction"),
    (SPACECRAFT + "[[spacecraft.panels]]\nhinge_damping = 1e6\n", "spacecraft.panels[0]."),
    (SPACECRAFT + "[[spacecraft.panels]]\nsize = [1e-9, 1e-9, 1e-9]\n",
     "spacecraft.panels[0]."),
    (TESTBED + "[testbed]\ndensity = 1e-6\n", "testbed.spring_damping"),
    (TESTBED + "[testbed]\nspring_damping = 1e6\n", "testbed.spring_damping"),
])
def test_diverging_plants_are_refused_by_config_naming_the_fields(tmp_path, capsys, text,
                                                                  field):
    path = tmp_path / "study.toml"
    path.write_text(text)
    assert main(["config", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"satid: error: {field}")


def test_rk4_stability_boundary_on_the_real_axis():
    # classical result: RK4's real stability interval is (-2.7853, 0]
    assert rk4_amplification(-2.7852) < 1.0 < rk4_amplification(-2.7854)
    assert rk4_amplification(2.8j) < 1.0 < rk4_amplification(2.9j)


def test_the_verdict_matches_the_simulation():
    stiff = PanelConfig(hinge_stiffness=1e4)
    mirrored = PanelConfig(hinge_stiffness=1e4, hinge_position=(0.0, -0.11315, 0.0))
    config = SpacecraftConfig(panels=(stiff, mirrored))
    with pytest.raises(ConfigError) as refused:
        spacecraft_step_check(config)
    needed = int(re.search(r"raise substeps to >= (\d+)", str(refused.value)).group(1))
    assert needed > config.substeps
    torque = np.zeros((40, 3))
    torque[:5, 0] = 1e-3
    with pytest.raises(RuntimeError, match="non-finite"):
        Spacecraft(config).simulate(torque, config.control_period)
    followed = SpacecraftConfig(panels=(stiff, mirrored), substeps=needed)
    spacecraft_step_check(followed)
    rate = Spacecraft(followed).simulate(torque, followed.control_period).bus_rate
    assert np.all(np.isfinite(rate)) and np.max(np.abs(rate)) < 1.0
