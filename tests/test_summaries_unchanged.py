"""Changes of code must not change a number: the summaries of the reference pairs (every
controller, every plant mode) match those in tests/summary_reference.json (``python -m
tests.summary_reference``), timings excluded, by the tolerance policy below. The same policy, in
short, is in the README ("Tests on another machine").

Tolerance policy, by class of pair (``tests/summary_reference.py`` tags each pair):

- **Same process, same machine: bit for bit.** A run twice, local vs Dask executors, the viewer's
  stepping vs the runner's: those tests (``test_runner.py::test_runs_are_deterministic``,
  ``test_sweep.py``, ``test_video.py``) stay exact; nothing below loosens them.
- **Conditioned** (status ok, no saturated step, no fall): every number to
  ``|a - b| <= RTOL max(|a|, |b|) + ATOL`` with RTOL = 1e-4 and ATOL = 1e-7 (SI units: 0.1 um,
  0.1 urad/s, 0.1 uN; a ratio to a peak, ``p_final_rel = p_final / p_peak``, gets ATOL / peak);
  integers and strings (status, reason, solver counts) exactly. Measured with
  ``python -m tests.kernel_spread`` (recorded in ``tests/kernel_spread.json``): the machine that
  made the file (mujoco 4.0.1, numpy 2.3.5) against an AMD EPYC with mujoco 4.1.0, numpy 2.4.6 and
  OpenBLAS forced to its Haswell (= Zen: the same kernels, bit-identical), Sandybridge and
  Prescott (Katmai) kernels, with 1 and 2 BLAS threads (bit-identical: the runner limits BLAS to
  one thread). The largest relative spread of a conditioned pair is 1.2e-6
  (``hand-force-step/rns-ns`` ``left_hand.pos_err_rms_task``, 5.3e-8 m), except in
  ``paper-wipe/pd-hold``, whose robot is at rest: its joint speeds (3e-7 to 5e-6 rad/s) spread up
  to 6.7e-3 relative but 1.6e-8 rad/s absolute, its momenta 1.2e-9 kg m/s, its ratios ``p_final_rel`` 3.2e-6
  (floor 2.6e-4). RTOL is 80x, ATOL 6x those; ATOL is 20x below every floor of the CI gate (2 um,
  1e-5 rad/s, 2 mN).
- **Proxsuite** (the qp keeping proxsuite's own answers): the same at PROXSUITE_RTOL = 1e-3
  (its last bits vary from one solver object to the next on one machine; see the pair's note).
- **Saturating, falling or diverging**: a torque clamped by the plant or a fall amplifies the last
  bits (``model-mismatch/rns``: ``tau_peak`` 2114, 1164, 3862, 3753 N m and ``cop_margin_min``
  -5.7 to -0.33 m across the configurations above). Compared by status (the set of statuses
  measured across the configurations) and by bounds of what the run physically did, set with at
  least a 2x margin over the measured range (SATURATING_BOUNDS).

A pair whose status differs from its class in the reference file fails
``test_reference_pairs_match_their_class``, so a pair that starts to saturate gets reclassified
deliberately.
"""

from __future__ import annotations

import json
import math

import pytest

from tests.summary_reference import CONDITIONED, PAIRS, PATH, PROXSUITE, SATURATING, run_pair
from wbc.results.thresholds import violations

REFERENCE = json.loads(PATH.read_text())["pairs"]
RTOL, ATOL, PROXSUITE_RTOL = 1e-4, 1e-7, 1e-3
RTOLS = {CONDITIONED: RTOL, PROXSUITE: PROXSUITE_RTOL}

# Bounds of the saturating pairs (wbc.results.thresholds rules), measured range across the configurations
# of the docstring in each `why`.
SATURATING_BOUNDS: dict[str, dict[str, dict]] = {
    "model-mismatch/rns": {
        "status": {"in": ["saturated"], "why": "completes, but commands beyond the motors (saturated on every configuration)"},
        "t_end": {"min": 1.0, "why": "reaches the end of the 1 s run"},
        "tau_sat_frac": {"max": 0.05, "why": "saturated on a few steps only (measured 0.6-1.1 %)"},
        "tau_over_limit_max": {"min": 10.0, "why": "the saturation is gross, not a last-bit grazing (measured 129-429 x the limit)"},
        "com_err_max": {"max": 0.015, "why": "stays balanced on its welded feet (measured 5.0-6.0 mm)"},
        "foot_drift_max": {"max": 1e-4, "why": "the welds hold (measured 6-19 um)"},
        "right_hand.pos_err_max": {"max": 0.01, "why": "the wall hand stays near its line (measured 2.3-3.1 mm)"},
        "left_hand.pos_err_max": {"max": 0.02, "why": "the free hand stays near its target (measured 3.1-7.5 mm)"},
        "right_hand.force_err_rms_task": {"max": 0.75, "why": "the wall force is still tracked, roughly (measured 0.29-0.31 N)"},
    },
}


def floor(key: str, ref: dict, atol: float = ATOL) -> float:
    """The absolute floor of ``key``: ``atol``, or for a ratio to a peak (``p_final_rel`` =
    ``p_final / p_peak``) the share ``atol / peak`` that the floor of its numerator gives it."""
    if key.endswith("_final_rel"):
        peak = ref.get(key.removesuffix("_final_rel") + "_peak")
        if isinstance(peak, float) and peak > 0:
            return atol / peak
    return atol


def differences(ref: dict, new: dict, rtol: float, atol: float = ATOL) -> list[str]:
    """One line per key that differs: floats beyond ``rtol`` relative + their floor, others exactly."""
    out = [f"{k}: missing" for k in ref if k not in new]
    out += [f"{k}: new key" for k in new if k not in ref]
    for key in ref.keys() & new.keys():
        a, b = ref[key], new[key]
        if isinstance(a, float) or isinstance(b, float):
            if math.isnan(a) and math.isnan(b):
                continue
            if not abs(a - b) <= rtol * max(abs(a), abs(b)) + floor(key, ref, atol):
                out.append(f"{key}: {a!r} -> {b!r}")
        elif a != b:
            out.append(f"{key}: {a!r} -> {b!r}")
    return out


def mismatches(label: str, cls: str, ref: dict, new: dict) -> list[str]:
    """What a fresh summary ``new`` of pair ``label`` (class ``cls``) violates."""
    if cls == SATURATING:
        scenario, controller = label.split("/", 1)
        return violations(scenario, controller, new, SATURATING_BOUNDS[label])
    return differences(ref, new, RTOLS[cls])


def test_reference_covers_every_pair():
    assert sorted(REFERENCE) == sorted(label for label, *_ in PAIRS)
    assert {label for label, *_, cls in PAIRS if cls == SATURATING} == set(SATURATING_BOUNDS)


@pytest.mark.parametrize("label, cls", [(p[0], p[-1]) for p in PAIRS], ids=[p[0] for p in PAIRS])
def test_reference_pairs_match_their_class(label, cls):
    """A conditioned pair is ok and never saturated; a saturating pair's bounds hold for the file."""
    ref = REFERENCE[label]
    if cls == SATURATING:
        assert not mismatches(label, cls, ref, ref)
    else:
        assert ref["status"] == "ok" and ref["tau_sat_frac"] == 0.0, (ref["status"], ref["tau_sat_frac"])


def test_policy_can_fail():
    """Each class rejects what it must: a 1e-3 relative change, a new status, a bound crossed."""
    ref = REFERENCE["paper-wipe/rns"]
    moved = dict(ref, tau_peak=ref["tau_peak"] * (1 + 1e-3))
    assert mismatches("paper-wipe/rns", CONDITIONED, ref, moved) == [
        f"tau_peak: {ref['tau_peak']!r} -> {moved['tau_peak']!r}"]
    assert mismatches("paper-wipe/rns", CONDITIONED, ref, dict(ref, status="saturated"))
    assert not mismatches("paper-wipe/rns", CONDITIONED, ref, dict(ref, tau_peak=ref["tau_peak"] * (1 + 1e-6)))
    assert not mismatches("paper-wipe/rns", CONDITIONED, ref, dict(ref, com_err_max=ref["com_err_max"] + 5e-8))
    sat = REFERENCE["model-mismatch/rns"]
    assert mismatches("model-mismatch/rns", SATURATING, sat, dict(sat, status="fell"))
    assert mismatches("model-mismatch/rns", SATURATING, sat, dict(sat, com_err_max=0.05))


@pytest.mark.slow
@pytest.mark.parametrize("label, scenario, controller, duration, config, cls", PAIRS, ids=[p[0] for p in PAIRS])
def test_summary_unchanged(label, scenario, controller, duration, config, cls):
    diffs = mismatches(label, cls, REFERENCE[label], run_pair(scenario, controller, duration, config))
    assert not diffs, f"{label} ({cls}): " + "; ".join(sorted(diffs))
