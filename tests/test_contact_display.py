"""What figures, videos and the viewer draw of the contacts: the phase timeline (from the
scenario's schedule), the shaded intervals, the support polygon of the active soles and the
swing references — checked on the data they are drawn from, not on pixels."""

from __future__ import annotations

from types import SimpleNamespace

import mujoco
import numpy as np
import pandas as pd
import pytest

from wbc.report.phase_shading import BAND, PHASE_COLOURS, phase_spans, shade_phases
from wbc.scenario.contact_timeline import active_soles, phase_at, phase_timeline
from wbc.render.overlay import support_polygon

FEET = ("right_foot", "left_foot")


def _schedule():
    """The right foot unloads over [1, 1.5), swings over [1.5, 3), loads over [3, 3.5); the left stands."""
    ph = [SimpleNamespace(kind=k, start=a, end=b) for k, a, b in
          (("unload", 1.0, 1.5), ("swing", 1.5, 3.0), ("load", 3.0, 3.5))]
    return (SimpleNamespace(foot="right_foot", phases=tuple(ph)),)


def test_timeline_is_the_schedule_with_stance_between():
    tl = phase_timeline(_schedule(), FEET, 5.0)
    got = [(iv.foot, iv.kind, iv.start, iv.end) for iv in tl]
    assert got == [("right_foot", "stance", 0.0, 1.0), ("right_foot", "unload", 1.0, 1.5),
                   ("right_foot", "swing", 1.5, 3.0), ("right_foot", "load", 3.0, 3.5),
                   ("right_foot", "stance", 3.5, 5.0), ("left_foot", "stance", 0.0, 5.0)]
    # half-open phases: the swing starts at 1.5 exactly, the load at 3.0
    assert [phase_at(tl, 0, t) for t in (0.99, 1.0, 1.4999, 1.5, 2.999, 3.0, 3.5, 9.0)] == \
        ["stance", "unload", "unload", "swing", "swing", "load", "stance", "stance"]
    np.testing.assert_array_equal(active_soles(tl, 2, 2.0), [False, True])
    np.testing.assert_array_equal(active_soles(tl, 2, 1.2), [True, True])
    # no schedule: every foot stands for the whole run
    assert [(iv.kind, iv.start, iv.end) for iv in phase_timeline((), FEET, 2.0)] == [("stance", 0.0, 2.0)] * 2


def test_shaded_intervals_equal_the_schedule():
    """Each foot's band: one rectangle per phase spanning exactly [start, end) at the foot's
    height; swings shaded over the full height; no shading at all without a schedule."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    tl = phase_timeline(_schedule(), FEET, 5.0)
    fig = Figure()
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.plot([0, 5], [0, 1])
    shade_phases([ax], tl)
    bands, shades = [], []
    for p in ax.patches:
        x0, y0 = p.get_x(), p.get_y()                      # axvspan: data x, axes-fraction y
        x1, y1 = x0 + p.get_width(), y0 + p.get_height()
        if (y0, y1) == (0.0, 1.0):
            shades.append((x0, x1))
        else:
            bands.append((round(y0 / BAND), round(y1 / BAND) - 1, x0, x1, p.get_facecolor()))
    from matplotlib.colors import to_rgba
    expected = [(iv.index, iv.index, iv.start, iv.end, to_rgba(PHASE_COLOURS[iv.kind])) for iv in tl]
    assert sorted(bands) == sorted(expected)
    assert shades == [(1.5, 3.0)]
    assert phase_spans(tl) == [(iv.index, iv.kind, iv.start, iv.end) for iv in tl]
    ax2 = fig.add_subplot()
    shade_phases([ax2], phase_timeline((), FEET, 5.0))
    assert not ax2.patches


def test_run_figure_shades_the_phases():
    """fig3_figure with a timeline draws the bands on all nine panels and the phase legend."""
    from wbc.report.plots import fig3_figure

    t = np.linspace(0.0, 5.0, 11)
    cols = {"t": t, **{f"{q}_{a}": 0.0 * t for q in ("com_err", "p", "l") for a in "xyz"},
            **{f"right_hand.{q}_{a}": 0.0 * t for q in ("pos_err", "force_err", "pos_des", "force_des") for a in "xyz"}}
    fig = fig3_figure(pd.DataFrame(cols), phases=phase_timeline(_schedule(), FEET, 5.0))
    panels = [ax for ax in fig.axes if ax.get_title()]
    assert len(panels) == 9 and all(len(ax.patches) == 7 for ax in panels)   # 6 bands + 1 swing shade
    assert any("contact phases" in (lg.get_title().get_text()) for lg in fig.legends)
    plain = fig3_figure(pd.DataFrame(cols))
    assert not any(ax.patches for ax in plain.axes) and not plain.legends


def _two_soles(p_right, p_left):
    """A MuJoCo model with two sole sites at ``p_right``, ``p_left`` (world axes, unrotated)."""
    spec = mujoco.MjSpec()
    for name, p in (("r", p_right), ("l", p_left)):
        spec.worldbody.add_site(name=name, pos=p)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    return m, d


def test_support_polygon_of_the_active_soles():
    """Both soles active: the hull spans both rectangles; one active: exactly its 4 corners; none: empty."""
    m, d = _two_soles([0.0, -0.05, 0.0], [0.0, 0.05, 0.0])
    soles = ((0.10, 0.06), (0.10, 0.06))
    both = support_polygon(d, [0, 1], soles, 0.001)
    assert sorted(map(tuple, both[:, :2].round(12))) == sorted(
        {(0.05, -0.08), (0.05, 0.08), (-0.05, 0.08), (-0.05, -0.08)})
    left = support_polygon(d, [0, 1], soles, 0.001, active=[False, True])
    assert sorted(map(tuple, left[:, :2].round(12))) == sorted(
        {(0.05, 0.02), (0.05, 0.08), (-0.05, 0.08), (-0.05, 0.02)})
    assert np.all(left[:, 2] == 0.001)
    assert support_polygon(d, [0, 1], soles, 0.0, active=[False, False]).shape == (0, 3)


LIFT = [{"kind": "unload", "start": 0.05, "end": 0.1},
        {"kind": "swing", "start": 0.1, "end": 0.5, "target": [0.02, 0.0, 0.0], "apex": 0.01},
        {"kind": "load", "start": 0.5, "end": 0.6}]


@pytest.fixture(scope="module")
def lifting_plant():
    """(scenario, robot, plant at its initial configuration) of ``stand`` with the right foot
    stepping 20 mm forward."""
    from tests.conftest import scenario_variant
    from wbc.model import Robot
    from wbc.sim.plant import Plant

    def mutate(raw):
        raw["duration"] = 1.0
        raw["feet"]["mode"] = "contact"
        raw["contacts"] = {"right_foot": {"phases": [dict(p) for p in LIFT]}}
    sc = scenario_variant("stand", mutate)
    robot = Robot(sc.robot)
    plant = Plant(sc, robot, robot.configuration(sc.initial.joints))
    mujoco.mj_kinematics(plant.model, plant.data)
    return sc, robot, plant


def test_contact_marks_are_the_schedule_and_the_plant(lifting_plant):
    """The picture's active soles flip at the scheduled times; its swing reference at t is the
    swing task's (built independently from the same scenario and initial state); the path runs
    from the lift-off sole pose to 20 mm ahead; the support polygon in swing is the left sole."""
    import numpy as np

    from wbc.render.overlay import ContactMarks
    from wbc.tasks import TaskSet

    sc, robot, plant = lifting_plant
    marks = ContactMarks(sc, robot.foot_names, plant.data, plant.foot_sites)
    assert [tuple(marks.active(t)) for t in (0.0, 0.0999, 0.1, 0.4999, 0.5)] == \
        [(True, True), (True, True), (False, True), (False, True), (True, True)]
    state0 = robot.update(robot.configuration(sc.initial.joints), np.zeros(robot.nv))
    tasks = TaskSet(sc, robot, state0)
    sole0 = plant.data.site_xpos[plant.foot_sites[0]].copy()
    np.testing.assert_allclose(sole0, state0.foot_pos[0], atol=1e-9)
    for t in (0.1, 0.25, 0.42):
        tasks.update(t, state0)
        (ref,) = marks.references(t).values()
        np.testing.assert_allclose(ref, tasks["right_foot_swing"].pos_des, atol=1e-9)
    assert marks.references(0.55) == {}
    path = marks.paths[0]
    np.testing.assert_allclose(path[0], sole0, atol=1e-9)
    np.testing.assert_allclose(path[-1], sole0 + [0.02, 0.0, 0.0], atol=1e-9)
    assert path[:, 2].max() > sole0[2] + 0.009                       # the 10 mm apex
    soles = tuple(f.sole for f in robot.description.feet)
    poly = support_polygon(plant.data, plant.foot_sites, soles, 0.0, marks.active(0.3))
    R, p = plant.data.site_xmat[plant.foot_sites[1]].reshape(3, 3), plant.data.site_xpos[plant.foot_sites[1]]
    lx, ly = soles[1]
    corners = [(p + R @ [sx * lx / 2, sy * ly / 2, 0.0])[:2] for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1))]
    assert sorted(map(tuple, poly[:, :2].round(9))) == sorted(map(tuple, np.round(corners, 9)))
    scene = mujoco.MjvScene(plant.model, maxgeom=500)
    marks.add(scene, 0.3)
    kinds = [scene.geoms[k].type for k in range(scene.ngeom)]
    assert kinds.count(mujoco.mjtGeom.mjGEOM_SPHERE) == 1 and kinds.count(mujoco.mjtGeom.mjGEOM_CAPSULE) > 10


def test_run_phases_come_from_the_run_scenario(lifting_plant, tmp_path):
    """A run folder's shading is its scenario.json's schedule (no controller output read)."""
    import json

    from wbc.report.marks import run_phases

    sc, robot, _ = lifting_plant
    (tmp_path / "scenario.json").write_text(json.dumps(sc.raw))
    tl = run_phases(tmp_path, {}, robot.description)
    assert [(iv.foot, iv.kind, iv.start, iv.end) for iv in tl if iv.foot == "right_foot"] == \
        [("right_foot", "stance", 0.0, 0.05), ("right_foot", "unload", 0.05, 0.1), ("right_foot", "swing", 0.1, 0.5),
         ("right_foot", "load", 0.5, 0.6), ("right_foot", "stance", 0.6, 1.0)]


def test_pressed_spans_are_the_plants_sole_contact():
    """The dark line of a run's figure: the rows where the logged (plant) sole force is ≥ 0.1 N."""
    from wbc.report.phase_shading import pressed_spans

    t = np.round(np.arange(0.0, 1.0001, 0.1), 9)
    fz = np.where((t >= 0.3) & (t <= 0.6), 0.0, 20.0)
    fz[-1] = 0.05                                               # under the 0.1 N floor: not pressed
    log = pd.DataFrame({"t": t, "right_foot.wrench_fz": fz, "left_foot.wrench_fz": np.full(len(t), 30.0)})
    assert pressed_spans(log, FEET) == [(0, 0.0, 0.2), (0, 0.7, 0.9), (1, 0.0, 1.0)]
    assert pressed_spans(log, ("no_foot",)) == []
