"""Scenario loader errors: every malformed file gives ONE line naming the file and the key path.

Each case starts from the shipped paper-wipe TOML text, applies one textual mutation, writes it
to a temporary file and loads it with :func:`wbc.scenario.load_scenario`.
"""

from __future__ import annotations

import re
from collections.abc import Callable

import pytest

from wbc.errors import ConfigError, ScenarioError
from wbc.model.description import shipped_robots
from wbc.scenario import load_scenario, resolve_scenario_path, shipped_scenarios

PAPER = resolve_scenario_path("paper-wipe").read_text(encoding="utf-8")

Mutation = Callable[[str], str]


# -- mutation helpers ------------------------------------------------------------------------
def sub(old: str, new: str) -> Mutation:
    """Replace ``old`` (which must occur exactly once) by ``new``."""

    def f(text: str) -> str:
        assert text.count(old) == 1, f"mutation anchor {old!r} is not unique in paper-wipe.toml"
        return text.replace(old, new)

    return f


def top(line: str) -> Mutation:
    """Add a top-level key (before the first table header)."""
    return lambda text: f"{line}\n{text}"


def end(block: str) -> Mutation:
    """Append tables at the end of the file."""
    return lambda text: f"{text}\n{block}\n"


def drop(header: str) -> Mutation:
    """Remove the table ``[header]`` and its body (up to the next table header)."""

    def f(text: str) -> str:
        out, skipping, found = [], False, False
        for line in text.splitlines(keepends=True):
            if line.startswith("["):
                skipping = line.split("#")[0].strip() == f"[{header}]"
                found |= skipping
            if not skipping:
                out.append(line)
        assert found, f"no table [{header}] in paper-wipe.toml"
        return "".join(out)

    return f


def joints(inline_table: str) -> Mutation:
    """Add ``initial.joints = <inline_table>``."""
    return sub('posture = "wall-reach"', f'posture = "wall-reach"\njoints = {inline_table}')


def seq(*fs: Mutation) -> Mutation:
    def f(text: str) -> str:
        for g in fs:
            text = g(text)
        return text

    return f


UNLOAD = 'kind = "unload"\nstart = 1.0\nend = 1.5'
SWING = 'kind = "swing"\nstart = 1.5\nend = 2.5\ntarget = [0.0, 0.0, 0.0]\napex = 0.02'
LOAD = 'kind = "load"\nstart = 2.5\nend = 3.0'


def _phases(foot: str, *phases: str) -> str:
    """``[[contacts.<foot>.phases]]`` tables, one per phase body."""
    return "\n".join(f"[[contacts.{foot}.phases]]\n{p}" for p in phases)


PUSH = """[[disturbances.pushes]]
body = "base"
start = 1.0
duration = 0.1
force = [10.0, 0.0, 0.0]"""

RH = "tasks.hands.right_hand"
# anchors of the four trajectory segments of paper-wipe.toml
Z0 = '{ kind = "quintic", until = 2.0, to = 0.02 }'
Z1 = '{ kind = "quintic", until = 4.0, to = 0.0 },\n]\nforce.x'
FORCE_X = PAPER[PAPER.index("force.x = ["):PAPER.index("\n\n[tasks.hands.left_hand]")]
X1 = '{ kind = "quintic", until = 4.0, to = 0.0 },\n]\n\n[tasks.hands.left_hand]'

# (id, mutation, key path, fragment of the message after the key path)
CASES = [
    # required keys
    ("missing-name", sub('name = "paper-wipe"\n', ""), "name", "missing; expected a string"),
    ("missing-duration", sub("duration = 10.0\n", ""), "duration", "missing; expected a number"),
    ("missing-dt", sub("dt = 0.001\n", ""), "dt", "missing; expected a number"),
    # wrong types
    ("string-duration", sub("duration = 10.0", 'duration = "10"'), "duration",
     "expected a finite number"),
    ("bool-dt", sub("dt = 0.001", "dt = true"), "dt", "expected a finite number, got True"),
    ("list-for-table-initial", seq(drop("initial"), top('initial = ["wall-reach"]')), "initial",
     "expected a table"),
    ("list-for-table-position", sub("position.z = [", "position = ["), f"{RH}.position",
     "expected a table"),
    ("table-for-segment-list", sub(FORCE_X, 'force.x = { kind = "hold", until = 1.0 }'),
     f"{RH}.force.x", "expected a list of segments"),
    ("number-for-segment", sub(Z0, "0.02"), f"{RH}.position.z[0]", "expected a segment table"),
    ("string-name", sub('name = "paper-wipe"', "name = 3"), "name", "expected a string, got 3"),
    ("float-control-every", top("control_every = 2.5"), "control_every",
     "expected an integer >= 1"),
    ("string-robot", sub('robot = "hoap2"', "robot = 2"), "robot", "expected a string"),
    # unknown keys
    ("unknown-top-level", top("durration = 3.0"), "durration", "expected a known key"),
    ("unknown-nested-kpp", sub("[tasks.com]", "[tasks.com]\nkpp = 1.0"), "tasks.com.kpp",
     "expected a known key (kp, kd, trajectory, weight, priority)"),
    # task weights and priorities
    ("weight-negative", sub("[tasks.com]", "[tasks.com]\nweight = -1.0"), "tasks.com.weight",
     "expected a number >= 0.0, got -1.0"),
    ("weight-wrong-length", sub("[tasks.com]", "[tasks.com]\nweight = [1.0, 2.0]"), "tasks.com.weight",
     "expected a list of 3 finite numbers"),
    ("weight-row-negative", sub("[tasks.momentum]", "[tasks.momentum]\nweight = [0, 0, 0, 1, -1, 1]"),
     "tasks.momentum.weight", "expected a number >= 0 or a list of 6 numbers >= 0"),
    ("weight-string", sub("[tasks.posture]", '[tasks.posture]\nweight = "high"'), "tasks.posture.weight",
     "expected a finite number"),
    ("priority-zero", sub("[tasks.hands.left_hand]", "[tasks.hands.left_hand]\npriority = 0"),
     "tasks.hands.left_hand.priority", "expected an integer >= 1, got 0"),
    ("priority-float", sub("[tasks.com]", "[tasks.com]\npriority = 1.5"), "tasks.com.priority",
     "expected an integer >= 1"),
    ("force-weight-list", sub(f"[{RH}]", f"[{RH}]\nforce_weight = [1.0]"), f"{RH}.force_weight",
     "expected a list of 3 finite numbers"),
    ("feet-priority", end("[tasks.feet]\npriority = 1"), "tasks.feet.priority",
     "expected a known key (kp, kd)"),
    ("trunk-offset", end("[tasks.trunk]\noffset = [0.1, 0.0]"), "tasks.trunk.offset",
     "expected a list of 3 finite numbers"),
    ("trunk-unknown", end("[tasks.trunk]\nkpp = 1.0"), "tasks.trunk.kpp",
     "expected a known key (kp, kd, offset, weight, priority)"),
    # settings that moved to the tasks: one line naming the new place
    ("moved-k-angular", sub("[tasks.com]", "[tasks.com]\nk_angular = 10.0"), "tasks.com.k_angular",
     "expected no such key: it moved to tasks.momentum.k_angular"),
    ("moved-qp-w-com", end("[controllers.qp]\nw_com = 1e4"), "controllers.qp.w_com",
     "expected no such key: it moved to tasks.com.weight"),
    ("moved-qp-w-force", end("[controllers.qp]\nw_force = 1e6"), "controllers.qp.w_force",
     "it moved to tasks.hands.<hand>.force_weight"),
    ("unknown-wall-key", sub("stiffness = 2000.0", "stifness = 2000.0"), "wall.stifness",
     "expected a known key"),
    ("unknown-axis", sub("position.z = [", "position.w = ["), f"{RH}.position.w",
     "expected a known key (x, y, z)"),
    # numeric ranges
    ("negative-dt", sub("dt = 0.001", "dt = -0.001"), "dt", "expected a number > 0"),
    ("dt-above-0.01", sub("dt = 0.001", "dt = 0.02"), "dt", "expected a number <= 0.01"),
    ("duration-below-dt", sub("duration = 10.0", "duration = 0.0005"), "duration",
     "expected a number >= dt (0.001)"),
    ("zero-control-every", top("control_every = 0"), "control_every", "expected an integer >= 1"),
    ("negative-torque-limit", top("torque_limit = -1.0"), "torque_limit", "expected a number > 0"),
    ("negative-gain", sub("kp = 100.0", "kp = -100.0"), "tasks.com.kp", "expected a number >= 0.0"),
    ("zero-wall-stiffness", sub("stiffness = 2000.0", "stiffness = 0.0"), "wall.stiffness",
     "expected a number > 0"),
    ("nan-literal", sub("stiffness = 2000.0", "stiffness = nan"), "wall.stiffness",
     "expected a finite number, got nan"),
    ("inf-literal", sub("kf = 1.0", "kf = inf"), f"{RH}.kf", "expected a finite number, got inf"),
    ("huge-integer", sub("duration = 10.0", "duration = " + "9" * 400), "duration",
     "expected a finite number"),
    # trajectory segments
    ("bad-segment-kind", sub(Z1, Z1.replace("quintic", "cubic")), f"{RH}.position.z[1].kind",
     "expected one of hold, linear, quintic, sine, got 'cubic'"),
    ("missing-segment-kind", sub(Z0, "{ until = 2.0, to = 0.02 }"), f"{RH}.position.z[0].kind",
     "missing"),
    ("until-not-increasing", sub(Z1, Z1.replace("until = 4.0", "until = 2.0")),
     f"{RH}.position.z[1].until", "expected a time >= 2.001"),
    ("until-zero", sub(Z0, Z0.replace("until = 2.0", "until = 0.0")), f"{RH}.position.z[0].until",
     "expected a time >= 0.001"),
    ("segment-shorter-than-dt", sub(Z0, Z0.replace("until = 2.0", "until = 1e-300")), f"{RH}.position.z[0].until",
     "last at least dt = 0.001 s"),
    ("until-beyond-duration", sub(X1, X1.replace("until = 4.0", "until = 12.0")),
     f"{RH}.force.x[1].until", "expected a time <= duration (10.0)"),
    ("segment-missing-to", sub(Z0, '{ kind = "quintic", until = 2.0 }'), f"{RH}.position.z[0].to",
     "missing; expected a number"),
    ("segment-missing-until", sub(Z0, '{ kind = "linear", to = 0.02 }'),
     f"{RH}.position.z[0].until", "missing"),
    ("segment-extra-key", sub(X1, X1.replace("to = 0.0", "to = 0.0, speed = 1.0")),
     f"{RH}.force.x[1].speed", "expected a known key (kind, until, to)"),
    ("hold-with-to", sub(Z0, '{ kind = "hold", until = 2.0, to = 0.02 }'), f"{RH}.position.z[0].to",
     "expected a known key (kind, until)"),
    ("sine-missing-amplitude", sub(Z0, '{ kind = "sine", until = 2.0, frequency = 1.0 }'),
     f"{RH}.position.z[0].amplitude", "missing"),
    ("sine-zero-frequency",
     sub(Z0, '{ kind = "sine", until = 2.0, amplitude = 0.01, frequency = 0.0 }'),
     f"{RH}.position.z[0].frequency", "expected a number > 0"),
    ("com-trajectory-bad-until",
     sub("[tasks.com]", '[tasks.com]\ntrajectory.y = [{ kind = "hold", until = 11.0 }]'),
     "tasks.com.trajectory.y[0].until", "expected a time <= duration"),
    # robot names
    ("unknown-robot", sub('robot = "hoap2"', 'robot = "asimo"'), "robot",
     f"expected one of {shipped_robots()} or a path to a .toml, got 'asimo'"),
    ("unknown-joint", joints("{ r_knee = 0.5, r_wrist = 0.1 }"), "initial.joints.r_wrist",
     "expected a hinge joint of the robot"),
    ("free-joint-override", joints("{ root = 0.0 }"), "initial.joints.root",
     "expected a hinge joint of the robot"),
    ("joint-string-value", joints('{ r_knee = "bent" }'), "initial.joints.r_knee",
     "expected a finite number"),
    ("unknown-posture", sub('posture = "wall-reach"', 'posture = "crouch"'), "initial.posture",
     "expected one of home, wall-reach, got 'crouch'"),
    ("unknown-hand", sub("[tasks.hands.left_hand]", "[tasks.hands.left_hnd]"),
     "tasks.hands.left_hnd", "expected a known key (right_hand, left_hand)"),
    # feet
    ("bad-feet-mode", sub('mode = "weld"', 'mode = "glued"'), "feet.mode",
     "expected one of weld, contact"),
    ("negative-friction", sub('mode = "weld"', 'mode = "weld"\nfriction = -0.1'), "feet.friction",
     "expected a number >= 0.0"),
    ("weld-solimp-length", sub('mode = "weld"', 'mode = "weld"\nweld_solimp = [0.9, 0.95, 0.001]'),
     "feet.weld_solimp", "expected a list of 5 finite numbers"),
    ("weld-solref-inf", sub('mode = "weld"', 'mode = "weld"\nweld_solref = [0.002, inf]'),
     "feet.weld_solref", "expected a list of 2 finite numbers"),
    ("bad-friction-cone", sub('mode = "weld"', 'mode = "weld"\ncone = "round"'), "feet.cone",
     "expected one of pyramidal, elliptic"),
    ("impratio-below-one", sub('mode = "weld"', 'mode = "weld"\nimpratio = 0.5'), "feet.impratio",
     "expected a number >= 1.0"),
    # wall
    ("bad-wall-kind", sub('kind = "spring"', 'kind = "magnet"'), "wall.kind",
     "expected one of none, spring, geom"),
    ("no-wall-with-force", sub('kind = "spring"', 'kind = "none"'), "wall.kind",
     "expected spring or geom (a hand task has a force trajectory)"),
    ("bad-wall-normal", sub('normal = "x"', 'normal = "+x"'), "wall.normal",
     "expected one of x, -x, y, -y, z, -z, got '+x'"),
    ("bad-wall-hand", sub('hand = "right_hand"', 'hand = "right_foot"'), "wall.hand",
     "expected one of right_hand, left_hand"),
    # force / motion axes
    ("force-on-motion-axis", sub("force.x = [", "force.y = ["), f"{RH}.force.y",
     f"expected a force axis listed in {RH}.force_axes"),
    ("position-on-force-axis", sub("position.z = [", "position.x = ["), f"{RH}.position.x",
     "expected a motion axis (not in force_axes)"),
    ("force-axes-non-axis", sub('force_axes = ["x"]', 'force_axes = ["x", "w"]'),
     f"{RH}.force_axes", "expected a list of distinct axes from x, y, z"),
    ("force-axes-duplicate", sub('force_axes = ["x"]', 'force_axes = ["x", "x"]'),
     f"{RH}.force_axes", "expected a list of distinct axes"),
    ("force-axes-string", sub('force_axes = ["x"]', 'force_axes = "x"'), f"{RH}.force_axes",
     "expected a list of distinct axes"),
    # switch
    ("switch-after-duration", sub("time = 4.0", "time = 12.0"), "switch.time",
     "expected a time <= duration (10.0)"),
    ("switch-negative", sub("time = 4.0", "time = -1.0"), "switch.time",
     "expected a number >= 0.0"),
    # disturbances
    ("push-unknown-body", end(PUSH.replace('"base"', '"tail"')), "disturbances.pushes[0].body",
     "expected a body of the robot, got 'tail'"),
    ("push-missing-force", end(PUSH.replace("force = [10.0, 0.0, 0.0]", "")),
     "disturbances.pushes[0].force", "missing; expected a list of 3 numbers"),
    ("push-short-force", end(PUSH.replace("[10.0, 0.0, 0.0]", "[10.0, 0.0]")),
     "disturbances.pushes[0].force", "expected a list of 3 finite numbers"),
    ("push-extra-key", end(PUSH + "\nfrom = 2.0"), "disturbances.pushes[0].from",
     "expected a known key"),
    ("push-second-zero-duration",
     end(PUSH + "\n" + PUSH.replace("duration = 0.1", "duration = 0.0")),
     "disturbances.pushes[1].duration", "expected a number > 0"),
    ("pushes-as-table", end("[disturbances.pushes]\nbody = 'base'"), "disturbances.pushes",
     "expected a list of push tables"),
    ("noise-negative-std", end("[disturbances.noise]\nseed = 1\nq_std = -0.01"),
     "disturbances.noise.q_std", "expected a number >= 0.0"),
    ("noise-float-seed", end("[disturbances.noise]\nseed = 1.5"), "disturbances.noise.seed",
     "expected an integer >= 0"),
    ("inertia-scale-unknown-joint",
     end("[disturbances.model_mismatch.inertia_scale]\nr_wrist = 1.1"),
     "disturbances.model_mismatch.inertia_scale.r_wrist", "expected '*' or a joint name"),
    ("inertia-scale-zero", end("[disturbances.model_mismatch.inertia_scale]\n'*' = 0.0"),
     "disturbances.model_mismatch.inertia_scale.*", "expected a number > 0"),
    # contacts (the schedule)
    ("contacts-unknown-foot", end(_phases("middle_foot", UNLOAD, SWING, LOAD)), "contacts.middle_foot",
     "expected a known key (force_max, right_foot, left_foot)"),
    ("contacts-swing-before-unload", end(_phases("right_foot", SWING, LOAD)),
     "contacts.right_foot.phases[0].kind", "a swing starts once the load is off"),
    ("contacts-swing-before-load-is-off", end(_phases("right_foot", UNLOAD.replace("end = 1.5", "end = 1.6"),
                                                      SWING, LOAD)),
     "contacts.right_foot.phases[1].start", "phases in order, not overlapping"),
    ("contacts-gap-before-swing", end(_phases("right_foot", UNLOAD.replace("end = 1.5", "end = 1.4"), SWING, LOAD)),
     "contacts.right_foot.phases[1].kind", "swing right after a unload phase ending at its start (1.5)"),
    ("contacts-unordered", end(_phases("right_foot", LOAD, UNLOAD)), "contacts.right_foot.phases[0].kind",
     "a foot loads after its swing"),
    ("contacts-no-touch-down", end(_phases("right_foot", UNLOAD, SWING)), "contacts.right_foot.phases[1].kind",
     "the last phase a load"),
    ("contacts-unload-then-load", end(_phases("right_foot", UNLOAD, LOAD.replace("start = 2.5", "start = 1.5"))),
     "contacts.right_foot.phases[1].kind", "load right after a swing phase ending at its start (1.5)"),
    ("contacts-unload-twice", end(_phases("right_foot", UNLOAD, UNLOAD.replace("start = 1.0", "start = 1.5")
                                          .replace("end = 1.5", "end = 1.6"))),
     "contacts.right_foot.phases[1].kind", "swing after the unload phase 0"),
    ("contacts-bad-kind", end(_phases("right_foot", UNLOAD.replace('"unload"', '"hop"'))),
     "contacts.right_foot.phases[0].kind", "expected one of unload, swing, load"),
    ("contacts-end-before-start", end(_phases("right_foot", UNLOAD.replace("end = 1.5", "end = 0.5"))),
     "contacts.right_foot.phases[0].end", "expected a time > start (1.0)"),
    ("contacts-past-the-end", end(_phases("right_foot", UNLOAD, SWING, LOAD.replace("end = 3.0", "end = 99.0"))),
     "contacts.right_foot.phases[2].end", "expected a number <= "),
    ("contacts-hold-too-long", end(_phases("right_foot", UNLOAD, SWING.replace("apex = 0.02", "hold = 1.0"), LOAD)),
     "contacts.right_foot.phases[1].hold", "expected a time < the swing's duration (1)"),
    ("contacts-target-on-unload", end(_phases("right_foot", UNLOAD + "\napex = 0.01", SWING, LOAD)),
     "contacts.right_foot.phases[0].apex", "a key of swing phases only"),
    ("contacts-bad-frame", end(_phases("right_foot", UNLOAD, SWING + '\nframe = "foot"', LOAD)),
     "contacts.right_foot.phases[1].frame", "expected one of relative, absolute"),
    ("contacts-flight", end(_phases("right_foot", UNLOAD, SWING, LOAD) + "\n" + _phases("left_foot", UNLOAD, SWING, LOAD)),
     "contacts.right_foot.phases", "at least one foot in contact at every time"),
    ("contacts-force-max-zero", end("[contacts]\nforce_max = 0.0"), "contacts.force_max", "expected a number > 0"),
    ("contacts-phases-not-list", end("[contacts.right_foot]\nphases = 3"), "contacts.right_foot.phases",
     "expected a list of phase tables"),
    # controllers
    ("controller-not-table", top("controllers = { qp = 3 }"), "controllers.qp",
     "expected a table of controller settings, got 3"),
    # file level
    ("invalid-toml-syntax", sub("dt = 0.001", "dt = 0.001 0.002"), "<file>", "expected valid TOML"),
    ("duplicate-key", sub("dt = 0.001", "dt = 0.001\ndt = 0.002"), "<file>", "expected valid TOML"),
]


@pytest.mark.parametrize(
    ("mutate", "key", "fragment"), [pytest.param(m, k, f, id=i) for i, m, k, f in CASES]
)
def test_malformed_scenario(tmp_path, mutate, key, fragment):
    path = tmp_path / "bad.toml"
    path.write_text(mutate(PAPER), encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    exc = info.value
    msg = str(exc)
    assert isinstance(exc, ConfigError)
    assert "\n" not in msg, msg
    assert msg.startswith(f"{path}: {key}: "), msg
    assert exc.source == str(path) and exc.key == key
    assert fragment in msg, msg
    assert re.fullmatch(r".+: .+: (expected .+, got .+|missing; expected .+)", msg), msg


def test_case_ids_are_distinct():
    ids = [c[0] for c in CASES]
    assert len(ids) == len(set(ids)) >= 20


def _one_line(exc: ScenarioError) -> str:
    msg = str(exc)
    assert "\n" not in msg, msg
    return msg


def test_file_does_not_exist(tmp_path):
    path = tmp_path / "absent.toml"
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    msg = _one_line(info.value)
    assert msg.startswith(f"{path}: <file>: expected an existing scenario file")


def test_directory_is_not_a_scenario(tmp_path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(tmp_path)
    assert _one_line(info.value).startswith(f"{tmp_path}: <file>: expected a readable file")


def test_not_utf8(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(PAPER.encode().replace(b'name = "paper-wipe"', b'name = "papier-\xe9"'))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert _one_line(info.value).startswith(f"{path}: <file>: expected UTF-8 text")


def test_unknown_shipped_name_lists_the_shipped_ones():
    with pytest.raises(ScenarioError) as info:
        load_scenario("no-such-scenario")
    msg = _one_line(info.value)
    assert msg.startswith("scenario: name: expected one of ")
    for name in shipped_scenarios():
        assert name in msg
    assert "'no-such-scenario'" in msg


def test_name_too_long_for_the_file_system():
    with pytest.raises(ScenarioError) as info:
        load_scenario("x" * 5000)
    assert len(_one_line(info.value)) < 400


def test_dates_in_controller_tables_load(tmp_path):
    """The table of a controller that is not installed is free-form: it may hold any TOML value
    (the hash must not crash); installed controllers' tables are checked against their settings."""
    path = tmp_path / "dated.toml"
    extra = "\n[controllers.not-installed]\ncalibrated = 2024-05-01\nkp = 10.0\n"
    path.write_text(PAPER + extra, encoding="utf-8")
    s = load_scenario(path)
    assert s.controller_config("not-installed")["kp"] == 10.0
    assert s.controller_config("absent") == {}


# -- the shipped scenarios -------------------------------------------------------------------
@pytest.mark.parametrize("name", ["stand", "paper-wipe"])
def test_shipped_scenarios_load(name):
    assert name in shipped_scenarios()
    s = load_scenario(name)
    assert s.name == name
    assert s.n_steps == round(s.duration / s.dt)
    assert load_scenario(s.source).hash == s.hash       # by name and by path: same experiment
    assert re.fullmatch(r"[0-9a-f]{16}", s.hash)


def test_paper_wipe_contents():
    s = load_scenario("paper-wipe")
    rh = s.hands["right_hand"]
    assert rh.force_axes == (True, False, False)
    assert rh.force[0](2.0)[0] == pytest.approx(3.0)            # pushes 3 N at 2 s
    assert rh.force[0](6.0) == (0.0, 0.0, 0.0)                  # final value held
    assert rh.position[2](2.0)[0] == pytest.approx(0.02)
    assert rh.position[1](1.0) == (0.0, 0.0, 0.0)               # no segments: offset 0
    assert s.wall.kind == "spring" and s.wall.axis == 0 and s.wall.sign == 1.0
    assert s.switch_time == 4.0 and s.feet.mode == "weld"
    assert s.initial.posture == "wall-reach"


def test_hash_stable_and_sensitive_to_gains(tmp_path):
    a, b = load_scenario("paper-wipe"), load_scenario("paper-wipe")
    assert a.hash == b.hash
    path = tmp_path / "gain.toml"
    path.write_text(sub("kf = 1.0", "kf = 1.5")(PAPER), encoding="utf-8")
    changed = load_scenario(path)
    assert changed.hands["right_hand"].kf == 1.5
    assert changed.hash != a.hash
    same = tmp_path / "copy.toml"
    same.write_text(PAPER, encoding="utf-8")
    assert load_scenario(same).hash == a.hash                    # the hash is of content, not path


def test_force_trajectory_only_on_the_wall_hand():
    from tests.conftest import scenario_variant
    from wbc.errors import ScenarioError

    with pytest.raises(ScenarioError, match=r"tasks\.hands\.left_hand\.force: expected no force trajectory"):
        scenario_variant("paper-wipe", lambda raw: raw["tasks"]["hands"]["left_hand"].update(
            force_axes=["x"], force={"x": [{"kind": "hold", "until": 1.0}]}))
