"""What a figure of a run needs beside its curves: time markers of the scenario (phase
boundaries of the hand references, the controller switch, pushes), the hand references drawn
on a second axis, and tick labels without long decimals.

Markers are ``(t [s], label)``; :func:`scenario_markers` reads them from a
:class:`~wbc.scenario.Scenario`, :func:`run_markers` from a run folder (its ``scenario.json``,
or the shipped scenario the metadata names when the hash matches).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from matplotlib.ticker import FuncFormatter, MaxNLocator

from wbc.errors import WbcError
from wbc.scenario.contact_timeline import phase_timeline
from wbc.scenario.load import load_scenario, parse_scenario

MARK_STYLE = {"color": "0.45", "lw": 0.8, "ls": (0, (4, 3)), "zorder": 0.5}
REF_COLOUR = "0.65"


def scenario_markers(scenario, hand: str | None = None) -> list[tuple[float, str]]:
    """Phase boundaries of ``hand``'s (default: the wall hand's) position and force references
    and of the CoM reference (start and end of each moving segment strictly inside the run),
    the switch time and push starts."""
    hand = hand or scenario.wall.hand
    task = scenario.hands.get(hand)
    trajs = [*scenario.com.trajectory, *((*task.position, *task.force) if task is not None else ())]
    marks: dict[float, str] = {}
    for traj in trajs:
        for seg in traj.segments:
            for t in ((seg.t0, seg.t1) if seg.kind != "hold" else ()):
                if 0.0 < t < scenario.duration:
                    marks.setdefault(round(t, 9), "phase")
    for push in scenario.disturbances.pushes:
        marks[round(push.start, 9)] = "push"
    if scenario.switch_time is not None and 0.0 < scenario.switch_time < scenario.duration:
        t = round(scenario.switch_time, 9)
        marks[t] = "phase / switch" if marks.get(t) == "phase" else "switch"
    return sorted(marks.items())


def run_scenario(run_dir: Path | str, metadata: dict | None = None):
    """The scenario a run folder was made with (its ``scenario.json``, or the shipped scenario the
    metadata names when the hash matches); None if it cannot be rebuilt."""
    run_dir = Path(run_dir)
    meta = metadata or {}
    try:
        raw = run_dir / "scenario.json"
        if raw.is_file():
            return parse_scenario(json.loads(raw.read_text()), str(raw))
        if meta.get("scenario"):
            sc = load_scenario(meta["scenario"])
            return None if meta.get("scenario_hash") and sc.hash != meta["scenario_hash"] else sc
    except (WbcError, OSError, ValueError):
        return None
    return None


def run_markers(run_dir: Path | str, metadata: dict | None = None) -> list[tuple[float, str]]:
    """:func:`scenario_markers` of the scenario a run folder was made with; [] if it cannot be
    rebuilt (a figure is still drawn, without markers)."""
    sc = run_scenario(run_dir, metadata)
    return [] if sc is None else scenario_markers(sc)


def scenario_phases(scenario, robot=None) -> tuple:
    """The contact timeline of ``scenario`` (:func:`wbc.scenario.contact_timeline.phase_timeline`)
    for the feet of ``robot`` (a robot description; default the scenario's)."""
    robot = robot or scenario.robot
    return phase_timeline(getattr(scenario, "contacts", ()), [f.name for f in robot.feet], scenario.duration)


def run_phases(run_dir: Path | str, metadata: dict | None = None, robot=None) -> tuple:
    """:func:`scenario_phases` of the scenario a run folder was made with; () if it cannot be rebuilt."""
    sc = run_scenario(run_dir, metadata)
    return () if sc is None else scenario_phases(sc, robot)


LABEL_GAP = 0.07      # [fraction of the time axis] closer labels go one row down (up to 3 rows)


def label_rows(times: list[float], span: float, rows: int = 3) -> list[int]:
    """Row (0 = top) of each marker label so that labels closer than ``LABEL_GAP`` of the time
    axis ``span`` never share a row (they would overprint: "pbhase"); ``times`` sorted."""
    out, last = [], {}
    for t in times:
        row = next((r for r in range(rows) if t - last.get(r, -float("inf")) >= LABEL_GAP * span), None)
        if row is None:                      # every row busy: the one whose label is oldest
            row = min(range(rows), key=lambda r: last[r])
        out.append(row)
        last[row] = t
    return out


def draw_markers(axes, markers: list[tuple[float, str]], label_axes=()) -> None:
    """A dashed vertical line per marker on every axis; its label above the axes in ``label_axes``,
    close labels on separate rows (:func:`label_rows`)."""
    for ax in axes:
        for t, _ in markers:
            ax.axvline(t, **MARK_STYLE)
    for ax in label_axes:
        lo, hi = ax.get_xlim()
        rows = label_rows([t for t, _ in markers], max(hi - lo, 1e-12))
        for (t, label), row in zip(markers, rows):
            ax.annotate(label, xy=(t, 1.0), xycoords=("data", "axes fraction"), xytext=(2, -2 - 7 * row),
                        textcoords="offset points", ha="left", va="top", fontsize=6, color="0.35")


def draw_reference(ax, t, series: dict[str, object], ylabel: str, styles: dict[str, str]):
    """The references (``series``: axis label -> values) in grey on a twin y axis labelled
    ``ylabel``; returns a legend handle labelled ``reference`` (None without references)."""
    if not series:
        return None
    twin = ax.twinx()
    for label, values in series.items():
        twin.plot(t, values, color=REF_COLOUR, lw=0.9, ls=styles.get(label, "-"), zorder=0.4)
    twin.set_ylabel(ylabel, fontsize=7, color="0.4")
    twin.tick_params(labelsize=6, colors="0.4")
    tidy_ticks(twin)
    ax.set_zorder(twin.get_zorder() + 1)        # the curves above the reference
    ax.patch.set_visible(False)
    from matplotlib.lines import Line2D

    return Line2D([], [], color=REF_COLOUR, lw=1.5, label="reference")


def tidy_ticks(ax) -> None:
    """At most 6 y ticks labelled as plain numbers in the unit the axis shows (its values are
    already scaled to mm, mN, g m/s, …): never a shared factor (×10⁻²) or an additive offset."""
    if ax.get_yscale() != "linear":
        return
    ax.yaxis.set_major_locator(MaxNLocator(nbins=6, steps=[1, 2, 2.5, 5, 10]))
    ax.yaxis.set_major_formatter(FuncFormatter(plain_tick))


def plain_tick(value: float, _pos=None) -> str:
    """A tick label: at most 4 significant digits, positional (0.0125, 250, 1.2e+05 only past 1e5)."""
    if value == 0 or not math.isfinite(value):
        return "0" if value == 0 else ""
    if 1e-4 <= abs(value) < 1e5:
        return f"{value:.4g}" if abs(value) >= 1e-3 else f"{value:.6f}".rstrip("0")
    return f"{value:.2g}"
