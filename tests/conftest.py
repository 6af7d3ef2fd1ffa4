"""Shared fixtures: the HOAP-2 model for both engines and seeded random states."""

from __future__ import annotations

import tomllib
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from wbc.model import Bridge, Robot


PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"


def shipped_controllers() -> list[str]:
    """The controllers this project ships: the ``wbc.controllers`` entry points of its own
    ``pyproject.toml``. The suite tests these; a plugin installed beside them (another
    distribution's entry point) is tested by its own suite, or here only where
    ``tests/thresholds.toml`` is given rows for it (opt-in)."""
    project = tomllib.loads(PYPROJECT.read_text())["project"]
    return sorted(project["entry-points"]["wbc.controllers"])


def shipped_loaded() -> list[str]:
    """The shipped controllers whose plugin loads here (placo only with its extra)."""
    from wbc import controller as registry

    status = registry.plugin_status()
    return [name for name in shipped_controllers() if status.get(name) == "ok"]


def pytest_collection_modifyitems(config, items):
    """``bench`` tests skip at collection while pytest-benchmark is disabled (the default
    ``--benchmark-disable``), so their module fixtures (closed-loop runs) never start."""
    if not (config.getoption("benchmark_disable", False) and not config.getoption("benchmark_enable", False)):
        return
    skip = pytest.mark.skip(reason="benchmark: run with --benchmark-enable")
    for item in items:
        if item.get_closest_marker("bench"):
            item.add_marker(skip)


@pytest.fixture(scope="session")
def robot() -> Robot:
    return Robot("hoap2")


def exactness_model(robot: Robot) -> mujoco.MjModel:
    """The plain MJCF in MuJoCo with contacts and joint limits off (exactness tests)."""
    m = mujoco.MjModel.from_xml_path(str(robot.description.mjcf))
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_LIMIT
    return m


@pytest.fixture(scope="session")
def mj_model(robot) -> mujoco.MjModel:
    return exactness_model(robot)


@pytest.fixture(scope="session")
def bridge(robot, mj_model) -> Bridge:
    return Bridge(mj_model, robot.model, robot.description.free_joint)


def median_us(fn, n: int, before=None) -> tuple[float, float]:
    """Median and p99 [µs] of ``n`` timed calls of ``fn`` (``before`` runs untimed before each)."""
    import time

    clock, out = time.perf_counter, np.empty(n)
    for i in range(n):
        if before is not None:
            before()
        t0 = clock()
        fn()
        out[i] = clock() - t0
    us = out * 1e6
    return float(np.median(us)), float(np.percentile(us, 99))


def execute_timing_compute(run) -> tuple:
    """(result, compute times [µs] of every control step but the first) of ``run`` (a
    :class:`wbc.sim.runner.Run`) executed with its controller's ``compute`` timed in place."""
    import time

    ctrl, in_run, compute = run.controller, [], run.controller.compute

    def timed(state, t):
        t0 = time.perf_counter()
        cmd = compute(state, t)
        in_run.append(time.perf_counter() - t0)
        return cmd
    ctrl.compute = timed
    try:
        result = run.execute()
    finally:
        ctrl.compute = compute
    return result, np.array(in_run[1:]) * 1e6


def fresh_controller_command(run, state, t: float) -> np.ndarray:
    """τ of a new instance of ``run``'s controller, reset exactly as the runner resets one (same
    context, tasks and settings), at ``state`` and time ``t``: the reference a benchmark's timed
    controller (its state after a whole closed-loop run and thousands of repeated calls) must
    reproduce."""
    from wbc import controller as registry
    from wbc.sim.runner import frozen

    sc = run.scenario
    ctrl = registry.create(run.controller_name)
    ctrl.reset(registry.ControllerContext.of(sc, run.robot, run.q0), run.tasks,
               frozen(sc.controller_config(run.controller_name)))
    run.tasks.update(t, state)
    return np.array(ctrl.compute(state, t).tau)


def random_states(robot: Robot, n: int, seed: int = 0):
    """``n`` seeded random (q, v) pairs: joints uniform in their limits, random base pose/twist."""
    rng = np.random.default_rng(seed)
    lo, hi = robot.joint_limits
    for _ in range(n):
        q = pin.neutral(robot.model)
        q[:3] = rng.normal(scale=0.3, size=3)
        quat = pin.Quaternion(rng.normal(size=4))
        quat.normalize()
        q[3:7] = quat.coeffs()
        q[7:] = rng.uniform(lo, hi)
        v = rng.normal(scale=1.0, size=robot.nv)
        yield q, v


@pytest.fixture
def states(robot):
    return list(random_states(robot, 20))


def scenario_variant(name: str, mutate=None, source: str | None = None):
    """A shipped scenario with its raw TOML dict changed by ``mutate(raw)`` before validation."""
    import copy
    import tomllib
    from pathlib import Path

    from wbc.scenario import load_scenario, parse_scenario

    raw = copy.deepcopy(tomllib.loads(Path(load_scenario(name).source).read_text()))
    if mutate is not None:
        mutate(raw)
    return parse_scenario(raw, source or f"{name}-variant")


def short_variant(name: str, duration: float):
    """A shipped scenario cut to ``duration``: trajectory segments past it and the switch time clipped."""
    def mutate(raw):
        raw["duration"] = duration
        for hand in raw.get("tasks", {}).get("hands", {}).values():
            for key in ("position", "force"):
                for ax, segs in hand.get(key, {}).items():
                    hand[key][ax] = [s for s in segs if s["until"] <= duration]
        if "switch" in raw:
            raw["switch"]["time"] = min(raw["switch"]["time"], duration)
        dist = raw.get("disturbances", {})
        if "pushes" in dist:
            dist["pushes"] = [p for p in dist["pushes"] if p["start"] + p["duration"] <= duration]
    return scenario_variant(name, mutate)


def scenario_tasks(robot: Robot, scenario):
    """(scenario, q0, TaskSet) of a scenario (object or shipped name), built at rest in its
    initial posture: what a controller's ``reset`` receives."""
    from wbc.scenario import load_scenario
    from wbc.tasks import TaskSet

    sc = load_scenario(scenario) if isinstance(scenario, str) else scenario
    q0 = robot.configuration(sc.initial.joints)
    return sc, q0, TaskSet(sc, robot, robot.update(q0, np.zeros(robot.nv)))


def context_of(robot: Robot, tasks, scenario=None):
    """The :class:`~wbc.controller.ControllerContext` the runner gives a controller of ``robot``
    on the scenario of ``tasks`` (or ``scenario``), starting in its initial posture."""
    from wbc.controller import ControllerContext

    sc = scenario if scenario is not None else tasks.scenario
    return ControllerContext.of(sc, robot, robot.configuration(sc.initial.joints))


def tasks_at(robot: Robot, tasks, q, v, rng, t: float = 1.3):
    """The RobotState at (q, v, t) with ``tasks`` updated to it and a random 0-3 N wall force
    measured on the right hand (the paper-wipe wall hand)."""
    state = robot.update(q, v, t)
    tasks.set_measured_forces(np.array([[rng.uniform(0, 3), 0, 0], [0, 0, 0]]))
    tasks.update(t, state)
    return state


def near_stance(robot: Robot, q0, n: int, seed: int, t_range=(0.0, 4.0)):
    """Standing states: legs and base at the initial stance (feet flat where the tasks hold them),
    arm joints ± 0.05 rad with arm velocities ~ 0.2 rad/s, a random time in ``t_range``."""
    rng = np.random.default_rng(seed)
    arms = np.concatenate([robot.limbs["right_arm"], robot.limbs["left_arm"]])
    for _ in range(n):
        q, v = q0.copy(), np.zeros(robot.nv)
        q[7 + arms] += rng.normal(scale=0.05, size=len(arms))
        v[6 + arms] = rng.normal(scale=0.2, size=len(arms))
        yield q, v, rng.uniform(*t_range)
