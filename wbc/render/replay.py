"""A run folder made ready to draw: the world rebuilt from the run's own scenario (accepted only
if its hash matches the run's), the logged MuJoCo ``qpos`` and hand forces, and the frame times.

Replay, not re-simulation: frame k shows the last logged row at or before t_k = k / fps,
k = 0 … floor(t_end · fps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from wbc.errors import WbcError


@dataclass
class Replay:
    """A run folder ready to draw: its world (plant model), log arrays and labels."""

    run_dir: Path
    plant: object
    t: object                  # (n,) log times [s]
    qpos: object               # (n, nq) MuJoCo qpos
    force_des: dict            # hand index -> (n, 3) commanded force on the environment [N]
    force: dict                # hand index -> (n, 3) measured force on the environment [N]
    scenario: str
    controller: str
    status: str
    t_end: float
    hand_des: object = None    # (n, 3) reference position of the wall hand [m], None if not logged
    soles: tuple = ()          # (length x, width y) [m] per foot site of plant.foot_sites


def _read(run_dir: Path):
    from wbc.results.store import read_run

    return read_run(run_dir)


def replay_scenario(run_dir: Path, meta: dict):
    """The scenario the run used: ``scenario.json``, else its source file or the shipped one,
    accepted only if its hash equals the run's ``scenario_hash``."""
    from wbc.scenario.load import load_scenario, parse_scenario

    want = meta.get("scenario_hash")
    tried = []
    raw_path = run_dir / "scenario.json"
    candidates = []
    if raw_path.exists():
        from wbc.results.store import read_scenario_raw

        candidates.append(("scenario.json", lambda: parse_scenario(read_scenario_raw(run_dir),
                                                                   meta.get("scenario_source", str(raw_path)))))
    for src in (meta.get("scenario_source"), meta.get("scenario")):
        if src:
            candidates.append((src, lambda s=src: load_scenario(s)))
    for label, make in candidates:
        try:
            sc = make()
        except (WbcError, OSError, ValueError) as exc:
            tried.append(f"{label}: {exc}")
            continue
        if want is None or sc.hash == want:
            return sc
        tried.append(f"{label}: hash {sc.hash} != {want}")
    raise WbcError(f"{run_dir}: cannot rebuild the run's scenario ({'; '.join(tried) or 'no scenario named'})")


def load_replay(run_dir: Path | str) -> Replay:
    import numpy as np

    from wbc.model import Robot
    from wbc.sim.plant import Plant

    run_dir = Path(run_dir)
    log, summary, meta = _read(run_dir)
    sc = replay_scenario(run_dir, meta)
    from wbc.render.overlay import decorated_model

    robot = Robot(sc.robot)
    plant = Plant(sc, robot, robot.configuration(sc.initial.joints))
    plant.model = decorated_model(plant.spec)          # sky and floor grid; same ids, same dynamics
    plant.data = __import__("mujoco").MjData(plant.model)
    nq = plant.model.nq
    cols = [f"qpos_{i}" for i in range(nq)]
    if any(c not in log for c in cols):
        raise WbcError(f"{run_dir}: log.parquet has no qpos_0…qpos_{nq - 1} columns (written by an older wbc); "
                       f"run it again: wbc run {meta.get('scenario', 'SCENARIO')} -c {meta.get('controller', 'NAME')}")
    if len(log) == 0:
        raise WbcError(f"{run_dir}: log.parquet has no rows")
    finite = np.isfinite(log[cols].to_numpy(dtype=float)).all(axis=1)
    if not finite.all():                   # replayed up to the first non-finite configuration
        first = int(np.argmin(finite))
        if first == 0:
            raise WbcError(f"{run_dir / 'log.parquet'}: qpos_*: expected finite joint positions, got NaN or inf "
                           "from the first row (nothing to replay)")
        log = log.iloc[:first]
    force_des, force = {}, {}
    for i, h in enumerate(robot.hand_names):
        for store, q in ((force_des, "force_des"), (force, "force")):
            c = [f"{h}.{q}_{a}" for a in "xyz"]
            if all(x in log for x in c):
                store[i] = np.nan_to_num(log[c].to_numpy(dtype=float))
    des = [f"{sc.wall.hand}.pos_des_{a}" for a in "xyz"]
    hand_des = log[des].to_numpy(dtype=float) if all(c in log for c in des) else None
    return Replay(run_dir, plant, log["t"].to_numpy(dtype=float), log[cols].to_numpy(dtype=float),
                  force_des, force, str(meta.get("scenario", sc.name)), str(meta.get("controller", "?")),
                  str(summary.get("status", "?")), float(summary.get("t_end", log["t"].iloc[-1])), hand_des,
                  tuple(f.sole for f in robot.description.feet))


def frame_times(t_last: float, fps: float):
    import numpy as np

    n = math.floor(t_last * fps + 1e-9) + 1
    return np.arange(n) / fps
