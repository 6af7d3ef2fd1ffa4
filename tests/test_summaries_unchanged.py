"""Speed work must not change a number: the summaries of the reference pairs (every controller,
every plant mode) equal those in tests/summary_reference.json, written by the code before the
speed work (``python -m tests.summary_reference``), to 1e-9 relative (1e-3 where proxsuite
solves: see PROXSUITE_RTOL there); timings excluded."""

from __future__ import annotations

import json
import math

import pytest

from tests.summary_reference import PAIRS, PATH, run_pair

REFERENCE = json.loads(PATH.read_text())["pairs"]

def _differences(ref: dict, new: dict, rtol: float) -> list[str]:
    out = [f"{k}: missing" for k in ref if k not in new]
    out += [f"{k}: new key" for k in new if k not in ref]
    for key in ref.keys() & new.keys():
        a, b = ref[key], new[key]
        if isinstance(a, float) or isinstance(b, float):
            if math.isnan(a) and math.isnan(b):
                continue
            if not abs(a - b) <= rtol * max(abs(a), abs(b)):
                out.append(f"{key}: {a!r} -> {b!r}")
        elif a != b:
            out.append(f"{key}: {a!r} -> {b!r}")
    return out


def test_reference_covers_every_pair():
    assert sorted(REFERENCE) == sorted(label for label, *_ in PAIRS)


@pytest.mark.slow
@pytest.mark.parametrize("label, scenario, controller, duration, config, rtol", PAIRS, ids=[p[0] for p in PAIRS])
def test_summary_unchanged(label, scenario, controller, duration, config, rtol):
    diffs = _differences(REFERENCE[label], run_pair(scenario, controller, duration, config), rtol)
    assert not diffs, f"{label}: " + "; ".join(sorted(diffs))
