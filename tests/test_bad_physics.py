"""Broken physics is refused, never simulated: a robot whose compiled MJCF holds a non-finite
value (gravity, a body position, a gear …) does not load, and a torque array that is not real
numbers (complex, strings, bools) is a controller error, not converted."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wbc import controller as registry
from wbc.controller import Command, check_command
from wbc.errors import RobotDescriptionError
from wbc.model import Robot
from wbc.model.description import models_dir
from wbc.model.mjcf_check import compile_mjcf, nonfinite_values

HOAP2_XML = (models_dir() / "hoap2.xml").read_text()


def _robot(tmp: Path, old: str, new: str) -> Path:
    assert old in HOAP2_XML
    (tmp / "r.xml").write_text(HOAP2_XML.replace(old, new, 1))
    (tmp / "r.toml").write_text((models_dir() / "hoap2.toml").read_text().replace('mjcf = "hoap2.xml"',
                                                                                  'mjcf = "r.xml"'))
    return tmp / "r.toml"


@pytest.mark.parametrize("old, new, where", [
    ('gravity="0 0 -9.81"', 'gravity="0 0 nan"', "option gravity"),
    ('gravity="0 0 -9.81"', 'gravity="0 0 -inf"', "option gravity"),
    ('<body name="base" pos="0 0 0.2249">', '<body name="base" pos="0 0 inf">', "body 'base' pos"),
    ('gear="1"', 'gear="inf"', "actuator 'r_hip_yaw' gear"),
    ('ctrlrange="-9 9"', 'ctrlrange="-9 inf"', "actuator 'r_hip_yaw' ctrlrange"),
    ('timestep="0.001"', 'timestep="nan"', "option timestep"),
])
def test_a_non_finite_model_value_is_refused_at_load(old, new, where, tmp_path, capfd):
    """MuJoCo compiles these models (a plant that then never moves gave status ok and passed its
    checks); the robot is refused naming the file, the element and the attribute, and MuJoCo's
    NaN warning is not printed."""
    path = _robot(tmp_path, old, new)
    with pytest.raises(RobotDescriptionError) as info:
        Robot(path)
    msg = str(info.value)
    assert msg.startswith(f"{tmp_path / 'r.xml'}: {where}: expected finite numbers") and "\n" not in msg
    assert "WARNING" not in capfd.readouterr().err


def test_the_shipped_robots_are_finite():
    for name in ("hoap2", "talos", "g1"):
        m = compile_mjcf(models_dir() / f"{name}.xml")
        assert nonfinite_values(m) == [] and m.opt.gravity[2] == -9.81


@pytest.mark.parametrize("tau, kind", [
    (np.zeros(20, dtype=complex), "complex"),
    (np.full(20, 0.5 + 0j), "complex"),
    (["0.1"] * 20, "<U"),
    (np.zeros(20, dtype=bool), "bool"),
    ([True] * 20, "bool"),
    ([object()] * 20, "object"),
])
def test_a_torque_array_that_is_not_real_numbers_is_refused(tau, kind):
    """np.asarray(τ, dtype=float) turned 0.5+0j into 0.5 (a warning only), "0.1" into 0.1 and
    True into 1.0: each is now a ValueError the runner records as controller_error."""
    with pytest.raises(ValueError, match=f"torque of dtype {kind}.*expected real numbers"):
        check_command(Command(tau=tau), 20)


def test_real_torque_arrays_are_accepted():
    for tau in (np.zeros(20), np.zeros(20, dtype=np.float32), np.arange(20), [0.0] * 20, [1] * 20):
        out, _ = check_command(Command(tau=tau), 20)
        assert out.dtype == float and out.shape == (20,)
        np.testing.assert_array_equal(out, np.asarray(tau, dtype=float))


class _Complex:
    name, version = "complex-torque", "1"

    def reset(self, context, tasks, config):
        self.nj = context.robot.nj

    def compute(self, state, t):
        return Command(tau=np.full(self.nj, 0.1 + 1e-3j))


def test_a_complex_torque_is_a_controller_error(tmp_path):
    from wbc.sim.runner import run
    from wbc.scenario import load_scenario, resolve_scenario_path

    path = tmp_path / "s.toml"
    path.write_text(resolve_scenario_path("stand").read_text().replace("duration = 5.0", "duration = 0.01"))
    registry.register("complex-torque", _Complex)
    try:
        res = run(load_scenario(path), "complex-torque")
    finally:
        registry.unregister("complex-torque")
    assert res.status == "controller_error" and "complex" in res.reason
