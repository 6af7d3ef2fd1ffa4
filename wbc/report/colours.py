"""One colour per controller in every figure (Fig. 3 overlays, sweep figures, the report).

The shipped controllers and the placo peer have fixed colours; any other name (a plugin) gets
one of :data:`PLUGIN_COLOURS` chosen by a hash of its name, so a controller keeps its colour
whichever controllers share the figure, on every machine and in every run.
"""

from __future__ import annotations

import hashlib

CONTROLLER_COLOURS = {
    "rns": "#1f77b4",        # blue
    "rns-ns": "#17becf",     # cyan
    "osc": "#2ca02c",        # green
    "qp": "#d62728",         # red
    "placo": "#9467bd",      # purple
    "pd-hold": "#8c564b",    # brown: the reference (grey is the references' colour)
}
PLUGIN_COLOURS = ("#ff7f0e", "#7f7f7f", "#e377c2", "#bcbd22", "#393b79", "#637939", "#8c6d31", "#843c39",
                  "#7b4173", "#3182bd")


def controller_colour(name: str) -> str:
    """The colour of controller ``name``: fixed for the shipped ones, else from a hash of the name."""
    fixed = CONTROLLER_COLOURS.get(name)
    if fixed is not None:
        return fixed
    digest = hashlib.sha256(name.encode()).digest()
    return PLUGIN_COLOURS[int.from_bytes(digest[:4], "big") % len(PLUGIN_COLOURS)]
