"""Reference summaries that speed work must leave unchanged: (scenario, controller) pairs covering
every controller and the plant modes (weld / contact feet, spring / geom wall, sensor noise,
model mismatch, pushes, torque limits, the QP's two-level and shortcut paths), shortened where
the run still crosses what matters (trajectory segments, the switch, contact changes).

    python -m tests.summary_reference          # rewrite tests/summary_reference.json

writes the summaries of the current code; ``tests/test_summaries_unchanged.py`` compares a
fresh run of every pair with that file (by the pair's class, timings excluded). Regenerate only when
a change of numbers is intended, and say so in the commit.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from tests.conftest import scenario_variant

PATH = Path(__file__).with_name("summary_reference.json")

# The class of each pair decides how a fresh run is compared with the file (the tolerance policy,
# stated with its measurements in tests/test_summaries_unchanged.py):
#   CONDITIONED  status ok, no saturation, no fall: every number to a relative tolerance that
#                survives other machines' floating-point kernels, with an absolute floor;
#   PROXSUITE    the same, at a looser relative tolerance: proxsuite's dense solver returns results
#                that differ in the last bits from one solver object to the next with the same
#                inputs (the alignment of its internal buffers picks the SIMD summation order) and
#                the closed loop amplifies them (up to 1e-5 relative on torque-limits). The qp's
#                default path does not depend on them (the equality-constrained optimum where no
#                inequality is active, else proxsuite's active set re-solved exactly, ``polish``);
#                daqp is bit-reproducible too. Only a pair that keeps proxsuite's own answers is here;
#   SATURATING   a pair that saturates, falls or diverges amplifies last bits into different
#                numbers: compared by its status and physical bounds that hold on every machine.
CONDITIONED, PROXSUITE, SATURATING = "conditioned", "proxsuite", "saturating"

# (label, scenario, controller, duration [s], controller config overrides, class)
PAIRS: tuple[tuple[str, str, str, float, dict, str], ...] = (
    ("paper-wipe/pd-hold", "paper-wipe", "pd-hold", 1.0, {}, CONDITIONED),
    ("paper-wipe/rns", "paper-wipe", "rns", 4.3, {}, CONDITIONED),     # both segments, the switch at 4 s
    ("paper-wipe/rns-ns", "paper-wipe", "rns-ns", 1.0, {}, CONDITIONED),
    ("paper-wipe/osc", "paper-wipe", "osc", 1.0, {}, CONDITIONED),
    ("paper-wipe/qp", "paper-wipe", "qp", 4.3, {}, CONDITIONED),
    ("paper-wipe/qp-daqp-levels2", "paper-wipe", "qp", 0.5, {"levels": 2, "solver": "daqp"}, CONDITIONED),
    ("paper-wipe/qp-proxsuite", "paper-wipe", "qp", 1.0, {"equality_shortcut": False, "polish": False},
     PROXSUITE),
    ("paper-wipe-contact/rns", "paper-wipe-contact", "rns", 1.0, {}, CONDITIONED),
    ("paper-wipe-contact/qp", "paper-wipe-contact", "qp", 1.0, {}, CONDITIONED),
    ("paper-wipe-contact/qp-daqp", "paper-wipe-contact", "qp", 1.0, {"solver": "daqp"}, CONDITIONED),
    ("paper-wipe-contact/osc", "paper-wipe-contact", "osc", 1.0, {}, CONDITIONED),
    ("paper-wipe-lowmu/rns-ns", "paper-wipe-lowmu", "rns-ns", 1.0, {}, CONDITIONED),
    ("sensor-noise/rns", "sensor-noise", "rns", 1.0, {}, CONDITIONED),
    ("sensor-noise/qp", "sensor-noise", "qp", 1.0, {}, CONDITIONED),
    ("model-mismatch/rns", "model-mismatch", "rns", 1.0, {}, SATURATING),
    ("model-mismatch/osc", "model-mismatch", "osc", 1.0, {}, CONDITIONED),
    ("push-recovery/qp", "push-recovery", "qp", 1.5, {}, CONDITIONED),
    ("push-recovery/pd-hold", "push-recovery", "pd-hold", 1.5, {}, CONDITIONED),
    ("hand-force-step/rns-ns", "hand-force-step", "rns-ns", 1.0, {}, CONDITIONED),
    ("torque-limits/qp", "torque-limits", "qp", 1.0, {}, CONDITIONED),
    ("torque-limits/qp-daqp", "torque-limits", "qp", 1.0, {"solver": "daqp"}, CONDITIONED),
    ("com-sway/osc", "com-sway", "osc", 1.0, {}, CONDITIONED),
)


def is_timing(key: str) -> bool:
    """Summary keys that are wall-clock measurements (never compared)."""
    return key.startswith("time_") or key.endswith("_us")


def pair_scenario(scenario: str, controller: str, duration: float, config: dict):
    """The shipped scenario with ``duration`` and the controller's config table overridden.
    A script (trajectories, switch time) longer than the run is compressed in time to end at
    3/4 of it (sine frequencies kept), so the short run still crosses every segment boundary,
    the switch and the hold after the task."""
    def mutate(raw):
        raw["duration"] = duration
        tasks = raw.get("tasks", {})
        axes = [hand.get(key, {}) for hand in tasks.get("hands", {}).values() for key in ("position", "force")]
        axes.append(tasks.get("com", {}).get("trajectory", {}))
        segments = [s for table in axes for segs in table.values() for s in segs]
        end = max([s["until"] for s in segments] + [raw.get("switch", {}).get("time", 0.0)])
        if end > duration:
            k = 0.75 * duration / end
            for s in segments:
                s["until"] *= k
            if "switch" in raw:
                raw["switch"]["time"] *= k
        if config:
            raw.setdefault("controllers", {}).setdefault(controller, {}).update(config)
    return scenario_variant(scenario, mutate, f"{scenario}-reference")


def run_pair(scenario: str, controller: str, duration: float, config: dict) -> dict:
    from wbc.sim.runner import run

    summary = run(pair_scenario(scenario, controller, duration, config), controller).summary
    return {k: v for k, v in summary.items() if not is_timing(k)}


def main(argv: list[str] | None = None) -> None:
    import argparse

    parser = argparse.ArgumentParser(description="Rewrite tests/summary_reference.json.")
    parser.add_argument("--commit", help="commit of the code being run (default: git HEAD)")
    parser.add_argument("--out", type=Path, default=PATH, help="file to write (default: %(default)s)")
    args = parser.parse_args(argv)
    commit = args.commit or subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True,
                                           text=True, cwd=Path(__file__).parent).stdout.strip()
    out = {"_header": f"summaries of tests/summary_reference.py PAIRS, generated by "
                      f"`python -m tests.summary_reference` from the code of commit {commit}; "
                      "timings excluded; compared by each pair's class",
           "pairs": {}}
    for label, scenario, controller, duration, config, _ in PAIRS:
        print(label, file=sys.stderr)
        out["pairs"][label] = run_pair(scenario, controller, duration, config)
    args.out.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
