"""The walking reference generator (wbc.gait, docs/walking.md): Kajita's preview control on the
cart-table model, footholds, swing soles, the contact schedule and the plans it refuses.
Pure computation on HOAP-2's numbers (initial soles, CoM, leg geometry): milliseconds each."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc.errors import ScenarioError
from wbc.gait import (Generator, Pose2, Reach, StepParameters, Timing, build_walk, explicit_footholds,
                      footsteps, parametric_footholds, preview_com, preview_gains)
from wbc.gait.preview import GRAVITY

FEET = ("right_foot", "left_foot")
INITIAL = {"right_foot": Pose2(0.009, -0.039, 0.0, 0.0), "left_foot": Pose2(0.009, 0.039, 0.0, 0.0)}
COM0 = (-0.0046, 0.0, 0.2502)                   # HOAP-2's home posture
REACH = Reach(leg_length=0.237, hip_height=0.2249, hip_width=0.078, sole_width=0.063)
TIMING = Timing(start=0.5, shift_time=0.6, step_time=0.6, double_support=0.15, apex=0.02)
DURATION = 8.0


def _walk(params=StepParameters(steps=8, length=0.04, width=0.078), timing=TIMING, generator=Generator(),
          first="right_foot", points=None, reach=REACH, duration=DURATION, ground=None):
    targets = (explicit_footholds(INITIAL, FEET, points, ground) if points is not None
               else parametric_footholds(INITIAL, FEET, first, params, ground))
    steps = footsteps(INITIAL, FEET, first, targets)
    return build_walk(INITIAL, FEET, steps, COM0, timing, generator, reach, duration, "x.toml")


@pytest.fixture(scope="module")
def walk():
    return _walk()


@pytest.fixture(scope="module")
def turn():
    return _walk(StepParameters(steps=8, length=0.02, width=0.078, turn=math.pi / 2), first="left_foot")


def _cart_table_zmp_error(w):
    """|p − p_ref| (max over x, y) at the preview samples, p = c − (z_c/g) c̈ (W1), and the grid."""
    st = w.com_xy.states
    grid = np.arange(st.shape[0]) * w.com_xy.period
    zmp = st[:, 0] - w.gains.z_c / GRAVITY * st[:, 2]
    return np.abs(zmp - w.zmp_ref.sampled(grid)).max(axis=1), grid


def _outside_transitions(w, grid, margin=0.05):
    """Samples where the reference is held (single support, standing) and more than ``margin``
    from both ends of the hold: the double supports and their edges are the transitions."""
    t, v = w.zmp_ref.t, w.zmp_ref.v
    keep = grid > t[-1] + margin
    for j in range(len(t) - 1):
        if np.array_equal(v[j], v[j + 1]):
            keep |= (grid > t[j] + margin) & (grid < t[j + 1] - margin)
    return keep


@pytest.mark.parametrize("which", ["walk", "turn"])
def test_cart_table_zmp_follows_the_reference_within_1mm_outside_the_transitions(which, request):
    w = request.getfixturevalue(which)
    err, grid = _cart_table_zmp_error(w)
    keep = _outside_transitions(w, grid)
    assert keep.sum() > 0.4 * len(grid)
    assert err[keep].max() < 1e-3
    assert err.max() > 1e-3         # the transitions are where it lags (the ZMP crosses 78 mm in 0.15 s)


def test_zmp_reference_is_held_on_the_stance_sole_and_linear_in_double_support(walk):
    tm = walk.timing
    for i, st in enumerate(walk.steps):
        for t in np.linspace(tm.liftoff(i), tm.touchdown(i), 7):
            assert np.array_equal(walk.zmp(t), [st.stance.x, st.stance.y])
        if i + 1 < len(walk.steps):
            mid = tm.touchdown(i) + tm.double_support / 2
            np.testing.assert_allclose(walk.zmp(mid), [(st.stance.x + st.target.x) / 2,
                                                       (st.stance.y + st.target.y) / 2], atol=1e-15)
    np.testing.assert_array_equal(walk.zmp(0.0), COM0[:2])
    end = walk.footholds()
    np.testing.assert_allclose(walk.zmp(walk.end), [(end["right_foot"].x + end["left_foot"].x) / 2 + COM0[0]
                                                    - INITIAL["right_foot"].x, 0.0], atol=1e-15)


def test_com_is_the_discrete_cart_table_at_the_samples_and_c2_between(walk):
    tr = walk.com_xy
    T = tr.period
    for k in (0, 1, 250, 777, 1200):
        c, v, a = tr.sample(k * T)
        np.testing.assert_allclose(np.stack((c, v, a)), tr.states[k], rtol=0, atol=1e-14)
    h = 1e-4
    jmax = np.abs(tr.jerks).max()
    ts = np.arange(0.0, 7.9, 0.0123) + 0.5 * h
    for t in ts:                     # finite differences: ċ and c̈ are the derivatives of c
        c0, v0, a0 = tr.sample(t)
        cm, vm, am = tr.sample(t - h)
        cp, vp, ap = tr.sample(t + h)
        np.testing.assert_allclose((cp - cm) / (2 * h), v0, atol=jmax * h * h)
        np.testing.assert_allclose((cp - 2 * c0 + cm) / (h * h), a0, atol=jmax * h + 1e-9)
        np.testing.assert_allclose((vp - vm) / (2 * h), a0, atol=jmax * h)
    eps = 1e-9                       # across the sample boundaries: c, ċ, c̈ continuous
    rate = [np.abs(tr.states[:, 1]).max(), np.abs(tr.states[:, 2]).max(), jmax]
    for k in range(1, tr.jerks.shape[0], 37):
        lo, hi = tr.sample(k * T - eps), tr.sample(k * T + eps)
        for order in range(3):
            assert np.abs(hi[order] - lo[order]).max() <= 2 * eps * rate[order] * (1 + 1e-6) + 1e-15
    assert jmax > 1.0                # the jerk does jump: the test sees a real walk


def test_com_height_follows_the_support_smoothly_and_the_walk_ends_at_rest():
    step_up = StepParameters(steps=6, length=0.04, width=0.078)
    w = _walk(ground=lambda x, y: 0.01 if x > 0.12 else 0.0, params=step_up)
    z = [w.com(t)[0][2] for t in (0.0, w.end)]
    assert z[0] == COM0[2]
    assert z[1] == pytest.approx(COM0[2] + 0.01, abs=1e-15)
    h = 1e-4
    for t in np.arange(0.3, w.end, 0.0171):
        p0, v0, a0 = w.com(t)
        pm, pp = w.com(t - h)[0], w.com(t + h)[0]
        np.testing.assert_allclose((pp - pm) / (2 * h), v0, atol=1e-6)
        np.testing.assert_allclose((pp - 2 * p0 + pm) / (h * h), a0, atol=1e-3)
    c, v, a = w.com(DURATION)
    end = w.zmp(w.end)
    np.testing.assert_allclose(c[:2], end, atol=1e-4)
    assert np.abs(v).max() < 1e-3 and np.abs(a).max() < 1e-2


def test_integral_action_removes_the_steady_zmp_error_of_a_step():
    g = preview_gains(0.005, 0.25, 1.6)
    assert g.g_d[0] == pytest.approx(-g.k_i)
    ref = np.zeros((800, 1))
    ref[200:] = 0.05
    states, _ = preview_com(ref, np.zeros(1), g)
    zmp = states[:-1, 0, 0] - 0.25 / GRAVITY * states[:-1, 2, 0]
    assert abs(zmp[-1] - 0.05) < 1e-9 and abs(states[-1, 0, 0] - 0.05) < 1e-9
    assert states[190, 0, 0] > 1e-3 and zmp[190] < 0   # the preview moves the CoM before the step


def test_parametric_footholds_are_exact(walk):
    L, w = 0.04, 0.078
    assert [st.foot for st in walk.steps] == list(FEET) * 4
    for k, st in enumerate(walk.steps[:-1], start=1):
        side = -1 if st.foot == "right_foot" else 1
        assert (st.target.x, st.target.y, st.target.yaw) == pytest.approx((0.009 + k * L, side * w / 2, 0.0),
                                                                          abs=1e-15)
    last = walk.steps[-1]
    assert (last.target.x, last.target.y) == pytest.approx((0.009 + 7 * L, 0.039), abs=1e-15)   # closing step
    for st in walk.steps:            # the swing lands exactly on its foothold, in position and heading
        sw = walk.schedules[st.foot].phase_at(walk.timing.touchdown(walk.steps.index(st)) - 1e-9).swing
        p, R, _, _ = sw.sample(sw.t1)
        assert p.tolist() == [st.target.x, st.target.y, st.target.z]
        assert np.array_equal(R[:2, 0], [math.cos(st.target.yaw), math.sin(st.target.yaw)])


def test_explicit_footholds_are_exact():
    points = [[0.05, -0.041, 0.0], [0.093, 0.04, 0.1], [0.131, -0.037, 0.05], [0.131, 0.041, 0.0]]
    w = _walk(points=points)
    end = w.footholds()
    assert [end["right_foot"].x, end["right_foot"].y, end["right_foot"].yaw] == points[2]
    assert [end["left_foot"].x, end["left_foot"].y, end["left_foot"].yaw] == points[3]
    p, R, v, a = w.schedules["left_foot"].sole(w.end)
    assert p.tolist() == [0.131, 0.041, 0.0] and not v.any() and not a.any()
    p, R, _, _ = w.schedules["left_foot"].sole(w.timing.touchdown(1) + 0.01)
    assert p.tolist() == [0.093, 0.04, 0.0] and np.array_equal(R[:2, 0], [math.cos(0.1), math.sin(0.1)])


def test_turn_reaches_its_heading_in_equal_parts(turn):
    yaws = [st.target.yaw for st in turn.steps]
    np.testing.assert_allclose(np.diff(yaws[:-1]), math.pi / 14, atol=1e-14)
    assert yaws[-1] == yaws[-2] == pytest.approx(math.pi / 2, abs=1e-14)
    end = turn.footholds()
    dx, dy = end["left_foot"].x - end["right_foot"].x, end["left_foot"].y - end["right_foot"].y
    assert (dx, dy) == pytest.approx((-0.078, 0.0), abs=1e-15)           # side by side across the new heading


def test_swing_sole_is_c2_with_zero_velocity_and_acceleration_at_lift_off_and_touch_down(turn):
    tm = turn.timing
    st = turn.steps[2]
    sw = turn.schedules[st.foot].phase_at(tm.liftoff(2) + 1e-6).swing
    assert (sw.t0, sw.t1) == (tm.liftoff(2), tm.touchdown(2))
    for t in (sw.t0, sw.t1):
        _, _, v, a = sw.sample(t)
        assert np.abs(v).max() < 1e-15 and np.abs(a).max() < 1e-12
    mid = sw.sample((sw.t0 + sw.t1) / 2)[0]
    assert mid[2] == pytest.approx(max(st.start.z, st.target.z) + tm.apex, abs=1e-15)
    h = 1e-5
    for t in np.linspace(sw.t0 - 0.01, sw.t1 + 0.01, 41):
        p0, R0, v0, a0 = sw.sample(t)
        (pm, Rm, vm, _), (pp, Rp, vp, _) = sw.sample(t - h), sw.sample(t + h)
        np.testing.assert_allclose((pp - pm) / (2 * h), v0[:3], atol=1e-7)
        np.testing.assert_allclose((pp - 2 * p0 + pm) / (h * h), a0[:3], atol=1e-3)
        np.testing.assert_allclose((vp - vm) / (2 * h), a0, atol=1e-6)
        W = (Rp - Rm) / (2 * h) @ R0.T                   # the angular velocity's skew matrix
        np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], v0[3:], atol=1e-8)


def test_schedule_tiles_time_and_ramps_the_load(walk):
    tm = walk.timing
    for sched in walk.schedules.values():
        ph = sched.phases
        assert ph[0].start == 0.0 and ph[-1].end == math.inf
        assert all(a.end == b.start for a, b in zip(ph, ph[1:]))
    right, left = walk.schedules["right_foot"], walk.schedules["left_foot"]
    lift, down = tm.liftoff(0), tm.touchdown(0)
    assert right.phase_at(lift - 1e-9).kind == "unload" and right.phase_at(lift).kind == "swing"
    assert right.phase_at(down).kind == "load" and left.phase_at(down).kind == "unload"
    assert right.load_at(lift - tm.double_support / 4) == pytest.approx(0.25)
    assert right.load_at(down + tm.double_support / 4) == pytest.approx(0.25)
    for t in np.arange(0.0, DURATION, 0.001):        # never both feet off, the loads sum to at least 1
        kinds = {right.phase_at(t).kind, left.phase_at(t).kind}
        assert kinds != {"swing"}
        assert right.load_at(t) + left.load_at(t) >= 1.0 - 1e-9
    assert right.phase_at(DURATION).kind == left.phase_at(DURATION).kind == "stance"


def test_the_generator_is_deterministic(walk):
    again = _walk()
    assert np.array_equal(again.com_xy.states, walk.com_xy.states)
    assert np.array_equal(again.com_xy.jerks, walk.com_xy.jerks)
    assert again.steps == walk.steps and again.schedules == walk.schedules


@pytest.mark.parametrize("change, key", [
    ({"params": StepParameters(steps=4, length=0.16, width=0.078)}, "walk.step_length"),
    ({"params": StepParameters(steps=4, length=0.04, width=0.05)}, "walk.step_width"),
    ({"params": StepParameters(steps=2, length=0.0, width=0.078, turn=2.0)}, "walk.turn"),
    ({"points": [[0.05, -0.039, 0.0], [0.05, -0.02, 0.0]]}, "walk.footholds[1]"),
    ({"points": [[0.05, -0.039, 0.0], [0.3, 0.039, 0.0]]}, "walk.footholds[1]"),
    ({"timing": Timing(0.5, 0.6, 0.1, 0.15, 0.02)}, "walk.step_time"),
    ({"timing": Timing(0.5, 0.1, 0.6, 0.15, 0.02)}, "walk.shift_time"),
    ({"timing": Timing(0.5, 0.6, 0.6, 0.15, 0.2)}, "walk.apex_height"),
    ({"duration": 5.0}, "walk"),
])
def test_a_plan_the_robot_cannot_take_is_refused_with_one_line(change, key):
    with pytest.raises(ScenarioError) as exc:
        _walk(**change)
    msg = str(exc.value)
    assert msg.startswith(f"x.toml: {key}: expected ") and "\n" not in msg


# -- the [walk] table -----------------------------------------------------------------------------

WALK_RAW = {"name": "w", "robot": "hoap2", "duration": 6.5, "dt": 0.001, "feet": {"mode": "contact"},
            "walk": {"steps": 8, "step_length": 0.04, "step_time": 0.6, "double_support": 0.15,
                     "apex_height": 0.02, "hands": "com", "turn": 0.5},
            "tasks": {"trunk": {"kp": 100.0, "kd": 20.0}}}


def _scenario(**walk):
    from wbc.scenario.load import parse_scenario

    raw = {**WALK_RAW, "walk": {**WALK_RAW["walk"], **walk}}
    return parse_scenario(raw, "x.toml")


@pytest.fixture(scope="module")
def scenario():
    return _scenario()


def test_walk_table_compiles_into_the_schedule_and_the_task_references(scenario):
    walk = scenario.walk.walk
    tm = walk.timing
    assert [f.foot for f in scenario.contacts] == ["right_foot", "left_foot"]
    right = scenario.contacts[0].phases
    assert [(p.kind, p.start, p.end) for p in right[:3]] == [
        ("unload", tm.liftoff(0) - tm.double_support, tm.liftoff(0)), ("swing", tm.liftoff(0), tm.touchdown(0)),
        ("load", tm.touchdown(0), tm.liftoff(1))]
    assert right[1].trajectory is walk.schedules["right_foot"].phases[2].swing
    assert {s.name for s in scenario.specs("swing")} == {"right_foot_swing", "left_foot_swing"}
    com = scenario.com.reference
    c0 = np.array(scenario.walk.geometry.com)
    for t in (0.0, 1.3, 3.7, 6.5):
        rows = com(t)
        c, v, a = walk.com(t)
        np.testing.assert_allclose(rows, np.stack((c - c0, v, a)), atol=1e-15)
    assert np.abs(com(0.0)).max() == 0.0


@pytest.mark.parametrize("kind", ["trunk", "hand"])
def test_walking_frame_references_are_consistent_in_time(scenario, kind):
    """The trunk's heading and a hand held in the walking frame (W13, W14): ẋ and ẍ are the
    derivatives of x (finite differences), and the hand keeps its distance to the CoM reference."""
    ref = scenario.specs(kind)[0].reference
    walk = scenario.walk.walk
    h = 1e-5
    for t in np.arange(0.3, walk.end, 0.0137):
        x0, xm, xp = ref(t), ref(t - h), ref(t + h)
        np.testing.assert_allclose((xp[0] - xm[0]) / (2 * h), x0[1], atol=1e-7)
        np.testing.assert_allclose((xp[1] - xm[1]) / (2 * h), x0[2], atol=1e-4)
    if kind == "trunk":
        assert ref(walk.end)[0][2] == pytest.approx(0.5, abs=1e-12)        # the walk's turn
        return
    geo = scenario.walk.geometry
    r0 = np.array(geo.hands["right_hand"]) - geo.com
    for t in (0.0, 2.0, walk.end):
        p = np.array(geo.hands["right_hand"]) + ref(t)[0]
        assert np.linalg.norm(p - walk.com(t)[0]) == pytest.approx(np.linalg.norm(r0), abs=1e-12)


@pytest.mark.parametrize("change, message", [
    ({"step_length": 0.2}, "x.toml: walk.step_length: expected footholds within the legs' reach"),
    ({"step_width": 0.05}, "x.toml: walk.step_width: expected footholds on the foot's own side"),
    ({"footholds": [[0.05, -0.039, 0.0], "x"]}, "x.toml: walk.steps: expected no parametric key"),
    ({"double_support": 0.7}, "x.toml: walk.step_time: expected a time > the double support"),
    ({"steps": 10**18}, "x.toml: walk.steps: expected an integer in [1, 1000]"),
    ({"preview": {"r_jerk": 1e300}}, "x.toml: walk.preview: expected weights q_zmp, r_jerk for which"),
    ({"start": 1e300}, "x.toml: walk: expected a walk that ends by the scenario's duration (6.5 s)"),
    ({"apex_height": 0.2}, "x.toml: walk.apex_height: expected a height in (0, 0.1125] m"),
    ({"first_foot": "left"}, "x.toml: walk.first_foot: expected one of right_foot, left_foot"),
    ({"close": 1}, "x.toml: walk.close: expected true or false"),
    ({"preview": {"period": 0.0001}}, "x.toml: walk.preview.period: expected a number >= 0.001"),
    ({"stride": 1}, "x.toml: walk.stride: expected a known key"),
])
def test_walk_keys_are_refused_with_one_line(change, message):
    with pytest.raises(ScenarioError) as exc:
        _scenario(**change)
    assert str(exc.value).startswith(message) and "\n" not in str(exc.value)


def test_explicit_footholds_are_read_and_a_bad_one_is_named():
    from wbc.scenario.load import parse_scenario

    walk = {k: v for k, v in WALK_RAW["walk"].items() if k not in ("steps", "step_length", "turn")}
    raw = {**WALK_RAW, "walk": {**walk, "footholds": [[0.05, -0.039, 0.0], [0.09, 0.039, 0.0]]}}
    sc = parse_scenario(raw, "x.toml")
    assert (sc.walk.walk.footholds()["left_foot"].x, sc.walk.walk.footholds()["left_foot"].y) == (0.09, 0.039)
    raw["walk"]["footholds"][1] = [0.09, 0.039]
    with pytest.raises(ScenarioError, match=r"^x.toml: walk.footholds\[1\]: expected a list of 3 finite numbers"):
        parse_scenario(raw, "x.toml")
    raw["walk"]["footholds"][1] = [0.09, 0.039, 0.0]
    with pytest.raises(ScenarioError, match=r"^x.toml: contacts.right_foot.phases: expected no phases beside"):
        parse_scenario({**raw, "contacts": {"right_foot": {"phases": [
            {"kind": "unload", "start": 0.1, "end": 0.2}, {"kind": "swing", "start": 0.2, "end": 0.3},
            {"kind": "load", "start": 0.3, "end": 0.4}]}}}, "x.toml")


def test_walk_metrics_measure_the_plant_against_the_plan(scenario):
    """wbc.sim.walk_metrics on a synthetic log: soles that land 3 mm beside their footholds and
    carry the weight with their centre of pressure on the ZMP reference."""
    import pandas as pd

    from wbc.sim.walk_metrics import walk_summary

    walk = scenario.walk.walk
    t = np.arange(0.0, 6.5, 0.01)
    feet = ("right_foot", "left_foot")
    cols = {"t": t}
    ref = walk.zmp_ref.sampled(t)
    weight = 62.0
    planned = walk.footholds()
    for k, f in enumerate(feet):
        p0, p1 = walk.initial[f], planned[f]
        off = 0.003 if k else 0.0
        end = np.array([p1.x - p0.x + off, p1.y - p0.y, 0.0])
        blend = np.clip((t - 1.0) / 5.0, 0.0, 1.0)[:, None]
        drift = blend * end
        for i, a in enumerate("xyz"):
            cols[f"{f}.drift_{a}"] = drift[:, i]
        fz = np.full(t.shape, weight / 2)
        sx, sy = p0.x + drift[:, 0], p0.y + drift[:, 1]
        # each sole's CoP on the reference: s + (−m_y, m_x)/f_z = zmp_ref
        cols[f"{f}.wrench_fz"] = fz
        cols[f"{f}.wrench_my"] = -(ref[:, 0] - sx) * fz
        cols[f"{f}.wrench_mx"] = (ref[:, 1] - sy) * fz

    class Facts:
        foot_names = feet
        mj_model = type("M", (), {"body_mass": np.array([weight / 9.81])})()

    out = walk_summary(pd.DataFrame(cols), scenario, Facts, energy=2.0)
    ends = {f: np.array([planned[f].x, planned[f].y]) for f in feet}
    mid_plan = (ends["right_foot"] + ends["left_foot"]) / 2
    start = np.array([(walk.initial[f].x, walk.initial[f].y) for f in feet]).mean(axis=0)
    assert out["walk_distance_planned"] == pytest.approx(np.linalg.norm(mid_plan - start), abs=1e-15)
    assert out["walk_distance"] == pytest.approx(np.linalg.norm(mid_plan + [0.0015, 0] - start), abs=1e-12)
    assert out["footstep_err_final_max"] == pytest.approx(0.003, abs=1e-12)
    assert out["zmp_err_rms"] < 1e-12 and out["zmp_err_max"] < 1e-12
    assert out["cost_of_transport"] == pytest.approx(2.0 / (weight * out["walk_distance"]))
