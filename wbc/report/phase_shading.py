"""Contact phases shaded on time plots: per foot a band along the bottom of every panel, coloured
by its phase (stance, unload, swing, load), the time of every foot's swing lightly shaded over
the panel's full height and, in a run's figure, a dark line through the band where the plant's
sole is pressed (the measured contact: touch-down by plan and by the floor can differ).

The phases are the scenario's schedule (:func:`wbc.scenario.contact_timeline.phase_timeline`),
the measured contact the plant's sole normal force in the log (``<foot>.wrench_fz``), never
anything a controller wrote; :func:`phase_spans` and :func:`pressed_spans` are what is drawn.
"""

from __future__ import annotations

import numpy as np
from matplotlib.patches import Patch

from wbc.tasks.contact_wrench import MIN_SOLE_LOAD

PHASE_COLOURS = {"stance": "0.82", "unload": "#f4a261", "swing": "#2a9d8f", "load": "#8ab17d"}
BAND = 0.03            # [axes fraction] height of one foot's band
SWING_ALPHA = 0.10     # full-height shade of a swing


def phase_spans(timeline) -> list[tuple[int, str, float, float]]:
    """(foot index, phase, start, end) of every interval of ``timeline`` with end > start."""
    return [(iv.index, iv.kind, iv.start, iv.end) for iv in timeline if iv.end > iv.start]


def pressed_spans(log, feet, min_load: float = MIN_SOLE_LOAD) -> list[tuple[int, float, float]]:
    """(foot index, start, end) of the log's runs of rows where the plant's sole ``feet[i]`` is
    pressed by at least ``min_load`` [N] (its ``wrench_fz``; a missing column: no spans). A run
    ends at the time of its last pressed row."""
    t = log["t"].to_numpy(dtype=float)
    out = []
    for i, foot in enumerate(feet):
        col = f"{foot}.wrench_fz"
        if col not in log or not len(t):
            continue
        on = np.nan_to_num(log[col].to_numpy(dtype=float)) >= min_load
        edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(np.int8), [0]])))
        out += [(i, float(t[a]), float(t[b - 1])) for a, b in zip(edges[::2], edges[1::2])]
    return out


def mark_pressed(axes, spans) -> None:
    """A dark line through each foot's band (:data:`BAND`) over each of ``spans``."""
    for ax in axes:
        for foot, start, end in spans:
            ax.axvspan(start, end, ymin=(foot + 0.4) * BAND, ymax=(foot + 0.6) * BAND, color="0.15",
                       lw=0, zorder=0.35)


def changes_contacts(timeline) -> bool:
    """True if some foot leaves stance (otherwise nothing is drawn)."""
    return any(iv.kind != "stance" for iv in timeline)


def shade_phases(axes, timeline) -> None:
    """The foot bands and swing shades of ``timeline`` on every axis of ``axes`` (nothing when
    every foot stands for the whole run)."""
    if not changes_contacts(timeline):
        return
    spans = phase_spans(timeline)
    for ax in axes:
        for foot, kind, start, end in spans:
            ax.axvspan(start, end, ymin=foot * BAND, ymax=(foot + 1) * BAND, color=PHASE_COLOURS[kind],
                       lw=0, zorder=0.3)
            if kind == "swing":
                ax.axvspan(start, end, color=PHASE_COLOURS[kind], alpha=SWING_ALPHA, lw=0, zorder=0.2)


def phase_legend(fig, timeline) -> bool:
    """A legend of the phase colours and the bands' feet along the figure's bottom; True if drawn."""
    if not changes_contacts(timeline):
        return False
    feet = list(dict.fromkeys(iv.foot for iv in timeline))
    kinds = [k for k in PHASE_COLOURS if any(iv.kind == k for iv in timeline)]
    handles = [Patch(color=PHASE_COLOURS[k], label=k) for k in kinds]
    fig.legend(handles, [h.get_label() for h in handles], loc="lower center", bbox_to_anchor=(0.5, 0.0),
               ncol=len(handles) + 1, fontsize=8, frameon=False,
               title="contact phases, bands from the bottom: " + ", ".join(f.replace("_", " ") for f in feet)
               + " (dark line: the sole pressed, measured)",
               title_fontsize=8)
    return True
