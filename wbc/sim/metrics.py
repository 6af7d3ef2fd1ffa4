"""Run metrics: per-step quantities come from the log; summaries are RMS, max,
final value and settling time, one flat dict per (scenario, controller).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from wbc.model.actuators import torque_limits
from wbc.sim.phases import contact_drift, phase_summary
from wbc.tasks.base import AXES
from wbc.sim.walk_metrics import walk_summary

SETTLE_FRACTION = 0.02      # settled when |e| stays below 2 % of its peak (or the floor below)
SETTLE_FLOOR = {"com_err": 1e-4, "pos_err": 1e-4, "force_err": 0.01}   # [m], [m], [N]
CONTACT_WARMUP = 0.002      # [s] sole-wrench metrics skip the plant's first 2 steps (see summarize)
# [s] the headline peaks (``*_peak_after_startup``) skip the plant's start-up: at t = 0 MuJoCo's
# plant is released from the initial pose and its contacts settle, whatever the controller does.
# Measured with pd-hold, |p| of paper-wipe: HOAP-2 0.39 g·m/s at 2 ms -> 0.018 at 20 ms -> 0.0095
# at 50 ms; Talos 1.53 -> 0.13 -> 0.12 g·m/s; G1 2.18 -> 0.092 -> 0.047 g·m/s; on the floor
# (push-recovery, HOAP-2) 43 g·m/s at 2 ms, 6 at 50 ms, 3.8 at 100 ms for every controller alike.
STARTUP_WINDOW = 0.05


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else float("nan")


def settling_time(t: np.ndarray, err: np.ndarray, floor: float) -> float:
    """First time after which |err| stays within max(2 % of its peak, floor)."""
    if len(err) == 0:
        return float("nan")
    band = max(SETTLE_FRACTION * float(np.max(err)), floor)
    outside = np.nonzero(err > band)[0]
    if len(outside) == 0:
        return float(t[0])
    last = outside[-1]
    return float(t[last + 1]) if last + 1 < len(t) else float("nan")


def task_end_time(scenario) -> float:
    """End of the scripted task (last trajectory segment of any hand or the CoM), else duration."""
    ends = [tr.end_time for h in scenario.hands.values() for tr in (*h.position, *h.force)]
    ends += [tr.end_time for tr in scenario.com.trajectory]
    end = max(ends, default=0.0)
    return end if end > 0 else scenario.duration


def peaks_after_startup(t: np.ndarray, series: dict[str, np.ndarray], window: float = STARTUP_WINDOW) -> dict:
    """``<name>_peak_after_startup``: max of each series over t ≥ ``window`` (NaN when the run
    ended before it), the peaks the scoreboard ranks; ``<name>_peak`` keeps the whole run."""
    after = t >= window - 1e-9
    return {f"{name}_peak_after_startup": float(np.max(x[after])) if after.any() else float("nan")
            for name, x in series.items()}


def _norm(log: pd.DataFrame, cols: list[str]) -> np.ndarray:
    return np.linalg.norm(log[cols].to_numpy(), axis=1) if cols else np.zeros(len(log))


def summarize(log: pd.DataFrame, scenario, robot, *, status: str, t_end: float, reason: str) -> dict:
    """Summary metrics of one run; NaN where the log is empty."""
    out: dict = {"scenario": scenario.name, "status": status, "t_end": round(float(t_end), 6),
                 "reason": reason}
    if log.empty:
        return out
    t = log["t"].to_numpy()
    task_end = task_end_time(scenario)
    in_task = t <= task_end + 1e-9
    final = -1

    def add(name: str, series: np.ndarray, floor: float | None = None, task=True):
        out[f"{name}_rms"] = rms(series)
        out[f"{name}_max"] = float(np.max(series))
        out[f"{name}_final"] = float(series[final])
        if task:
            out[f"{name}_rms_task"] = rms(series[in_task])
            post = series[~in_task]                   # after the scripted task (paper: t > 4 s)
            out[f"{name}_rms_post"] = rms(post)
            out[f"{name}_max_post"] = float(np.max(post)) if len(post) else float("nan")
        if floor is not None:
            out[f"{name}_settle_s"] = settling_time(t, series, floor)

    add("com_err", _norm(log, [f"com_err_{a}" for a in AXES]), SETTLE_FLOOR["com_err"])
    for q in ("p", "l"):
        series = _norm(log, [f"{q}_{a}" for a in AXES])
        out[f"{q}_peak"] = float(np.max(series))
        out[f"{q}_final"] = float(series[final])
        out[f"{q}_final_rel"] = float(series[final] / out[f"{q}_peak"]) if out[f"{q}_peak"] > 0 else 0.0
    for name in robot.hand_names:
        hand = scenario.hands[name]
        motion = [f"{name}.pos_err_{a}" for a, f in zip(AXES, hand.force_axes) if not f]
        force = [f"{name}.force_err_{a}" for a, f in zip(AXES, hand.force_axes) if f]
        add(f"{name}.pos_err", _norm(log, motion), SETTLE_FLOOR["pos_err"])
        if force:
            add(f"{name}.force_err", _norm(log, force), SETTLE_FLOOR["force_err"])
    for limb, idx in robot.limbs.items():
        cols = [f"dq.{robot.joint_names[i]}" for i in idx]
        out[f"dq_{limb}_final"] = float(np.linalg.norm(log[cols].to_numpy()[final]))
    dq = log[[f"dq.{j}" for j in robot.joint_names]].to_numpy()
    out["dq_absmax_final"] = float(np.max(np.abs(dq[final])))
    out["dq_absmax"] = float(np.max(np.abs(dq)))
    tau = log[[f"tau.{j}" for j in robot.joint_names]].to_numpy()
    out["tau_peak"] = float(np.max(np.abs(tau)))
    out["tau_rms"] = rms(tau.ravel())
    # ∫ |τᵀθ̇| dt [J] and ∫ ‖τ‖² dt [N² m² s]: rectangle rule over the control steps whose torques
    # were applied (every row but the last), each held for one control period
    period = scenario.dt * scenario.control_every
    applied = slice(0, max(len(tau) - 1, 0))
    out["energy_abs_J"] = float(np.sum(np.abs(np.einsum("ij,ij->i", tau[applied], dq[applied]))) * period)
    out["effort_tau_sq"] = float(np.sum(np.square(tau[applied])) * period)
    if getattr(scenario, "walk", None) is not None:       # distance, footholds, ZMP, cost of transport
        out.update(walk_summary(log, scenario, robot, out["energy_abs_J"]))
    out.update(peaks_after_startup(t, {"p": _norm(log, [f"p_{a}" for a in AXES]),
                                       "l": _norm(log, [f"l_{a}" for a in AXES]),
                                       "tau": np.max(np.abs(tau), axis=1)}))
    if getattr(scenario, "contacts", ()):      # over the contact periods only (wbc.sim.phases)
        drift = max(contact_drift(log, f) for f in robot.foot_names)
    else:
        drift = max(float(np.max(_norm(log, [f"{f}.drift_{a}" for a in AXES]))) for f in robot.foot_names)
    out["foot_drift_max"] = drift
    # The soles start exactly on the floor (zero penetration): at t = 0 MuJoCo's soft contact
    # carries a third of the weight with its CoP on the sole edge; one step later the contact
    # has settled (measured, all controllers alike). Not the controller's doing.
    settled = log[t >= CONTACT_WARMUP] if t[-1] >= CONTACT_WARMUP else log
    # over the steps where a sole is loaded; NaN (null in summary.json) if it never is, and the
    # fraction of steps with an unloaded sole is reported beside them
    margins = settled[[f"{f}.cop_margin" for f in robot.foot_names]].to_numpy()
    ratios = settled[[f"{f}.friction_ratio" for f in robot.foot_names]].to_numpy()
    loaded = np.isfinite(margins)
    out["cop_margin_min"] = float(np.min(margins[loaded])) if loaded.any() else float("nan")
    out["friction_ratio_max"] = float(np.max(ratios[loaded])) if loaded.any() else float("nan")
    out["sole_unloaded_frac"] = float(np.mean(~loaded.all(axis=1))) if len(loaded) else float("nan")
    # commanded torque beyond the plant's per-joint limit (MJCF ctrlrange or the scenario's
    # torque_limit: MuJoCo clamps it); 1e-6 relative for solver tolerance
    limit = torque_limits(robot, scenario.torque_limit)
    over = np.abs(tau) > limit * (1 + 1e-6)
    out["tau_sat_frac"] = float(np.mean(np.any(over, axis=1)))
    out["tau_over_limit_max"] = float(np.max(np.abs(tau) / limit))     # peak |τ|/τ_max over joints
    if getattr(scenario, "contacts", ()):
        out.update(phase_summary(log, scenario, robot, t, scenario.dt * scenario.control_every, CONTACT_WARMUP))
    for col, key in (("time_state_us", "state"), ("time_control_us", "control")):
        x = log[col].to_numpy()[1:] if len(log) > 1 else log[col].to_numpy()   # first step is cold
        out[f"time_{key}_median_us"] = float(np.median(x))
        out[f"time_{key}_p99_us"] = float(np.percentile(x, 99))
    # controller event counters: a diagnostic named *_count holds the events of one step;
    # the summary reports the run total under the same name (e.g. the QP's qp_failure_count)
    for col in log.columns:
        if col.startswith("diag.") and col.endswith("_count"):
            out[col[len("diag."):]] = int(np.nansum(log[col].to_numpy()))
    return out
