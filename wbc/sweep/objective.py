"""The objective of ``wbc tune`` (docs/tuning.md): the scoreboard's headline metrics of a trial's
runs, each normalised by the untuned run's value on the same variant.

score (one objective, lower is better; the untuned controller scores exactly 1)::

    s_v = (1/|M_v|) Σ_{m ∈ M_v} max(x_m, floor_m) / max(d_m, floor_m)      (status ok)
    s_v = PENALTY                                                          (any other status)
    J   = (1/K) Σ_v s_v

over the K variants v (the untuned settings score 1 on a variant where they do not fail), with x
the trial's run and d the untuned run of v, M_v the ranked
headline metrics (:data:`wbc.results.scoreboard.HEADLINE`) that d has, floor_m the scoreboard's
floor. A variant whose untuned run failed is normalised by the median of the untuned values of
the variants where it did not (by 1 SI unit when it failed everywhere).

pareto (two objectives): tracking = the same mean over the tracking metrics (hand position and
force errors, CoM error) only, and effort = ∫‖τ‖² dt (``effort_tau_sq``) / the untuned run's;
a failure is PENALTY in both.
"""

from __future__ import annotations

import math
import statistics

from wbc.results.scoreboard import HEADLINE

PENALTY = 10.0                   # a failed run (fell, diverged, saturated, error, timeout) scores this
METRICS = tuple(m for m in HEADLINE if m.ranked)
TRACKING = ("hand.pos_err_rms_task", "hand.force_err_rms_task", "com_err_max")
EFFORT = "effort_tau_sq"
FLOORS = {**{m.key: m.floor for m in METRICS}, EFFORT: 1e-9}


def _value(row: dict, key: str) -> float | None:
    v = row.get(key)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) else None


def normalisers(defaults: list[dict]) -> list[dict[str, float]]:
    """Per variant: metric -> the untuned value it is divided by (floor applied)."""
    keys = [*(m.key for m in METRICS), EFFORT]
    ok = [d for d in defaults if d.get("status") == "ok"]
    fallback = {}
    for k in keys:
        vals = [v for d in ok if (v := _value(d, k)) is not None]
        fallback[k] = statistics.median(vals) if vals else 1.0
    out = []
    for d in defaults:
        src = d if d.get("status") == "ok" else fallback
        norm = {}
        for k in keys:
            v = _value(src, k) if src is d else src[k]
            if v is not None:
                norm[k] = max(v, FLOORS[k])
        out.append(norm)
    return out


def variant_score(row: dict, norm: dict[str, float], keys) -> float:
    """s_v of one run: the mean ratio over ``keys`` the normaliser has, or PENALTY."""
    if row.get("status") != "ok":
        return PENALTY
    ratios = []
    for k in keys:
        if k in norm:
            v = _value(row, k)
            ratios.append(PENALTY if v is None else min(max(v, FLOORS[k]) / norm[k], PENALTY))
    return sum(ratios) / len(ratios) if ratios else PENALTY


def score(rows: list[dict], norms: list[dict[str, float]], objective: str = "score") -> tuple[float, ...]:
    """J of a trial (``objective = "score"``), or (tracking, effort) (``"pareto"``), from its runs
    in variant order."""
    if objective == "pareto":
        tracking = [variant_score(r, n, TRACKING) for r, n in zip(rows, norms)]
        effort = [variant_score(r, n, (EFFORT,)) for r, n in zip(rows, norms)]
        return sum(tracking) / len(tracking), sum(effort) / len(effort)
    scores = [variant_score(r, n, [m.key for m in METRICS]) for r, n in zip(rows, norms)]
    return (sum(scores) / len(scores),)
