"""Figures of a run log: the 9-panel layout of Fig. 3 of Okawa et al. (RNS), one run or several.

Panels (3×3, time [s] on every x axis):
(a) hand position error [mm] on the motion axes, (b) hand force error [mN] on the force axes,
(c) CoM error [mm], (d) linear momentum [g m/s], (e) angular momentum about the CoM [g m²/s],
(f)–(i) joint velocities [rad/s] of the right leg, left leg, right arm and left arm. The units are
the scoreboard's (:data:`wbc.results.scoreboard.HEADLINE`); (a) and (b) are the scenario's wall
hand (the one hand that can carry a force task). Controllers have one colour everywhere
(:mod:`wbc.report.colours`).

Figures are built with :class:`matplotlib.figure.Figure` and the Agg canvas, never with
``pyplot``, so importing or calling this module changes no global matplotlib backend.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from wbc.report.colours import controller_colour
from wbc.report.marks import draw_markers, draw_reference, run_markers, run_phases, tidy_ticks
from wbc.report.phase_shading import changes_contacts, mark_pressed, phase_legend, pressed_spans, shade_phases
from wbc.results.outputs import atomic_file, format_by_extension
from wbc.results.runs import run_hand
from wbc.results.scoreboard import is_reference
from wbc.results.store import ResultsError, load_run, run_description
from wbc.tasks.base import AXES

LIMBS = ("right_leg", "left_leg", "right_arm", "left_arm")
AXIS_STYLES = {"x": "-", "y": "--", "z": ":"}      # compare figure: line style per axis
AXIS_COLOURS = {"x": "C0", "y": "C1", "z": "C2"}   # one-run figure: same colour per axis everywhere
FIGSIZE = (13.0, 10.0)   # [in]
PHASE_LEGEND_HEIGHT = 0.05   # [figure fraction] kept at the bottom for the contact-phase legend
DPI = 120


@dataclass(frozen=True)
class Panel:
    """One subplot: lines are (label, log column); values are multiplied by ``scale``."""

    title: str
    ylabel: str
    lines: tuple[tuple[str, str], ...]
    scale: float = 1.0
    joints: bool = False          # a limb's joint velocities (plotted as a norm when comparing)
    empty_note: str = "no data"


# -- panel definitions ------------------------------------------------------------------------
def infer_force_axes(log: pd.DataFrame, hand: str = "right_hand") -> tuple[bool, bool, bool]:
    """Force-controlled axes of ``hand`` guessed from the log.

    An axis is a force axis if its ``force_err`` or ``force_des`` column is not identically
    zero (missing columns and NaN count as zero).
    """
    def nonzero(col: str) -> bool:
        return col in log and bool((log[col].fillna(0.0) != 0.0).any())

    return tuple(nonzero(f"{hand}.force_err_{a}") or nonzero(f"{hand}.force_des_{a}")
                 for a in AXES)  # type: ignore[return-value]


def _nice(name: str) -> str:
    """``right_hand`` -> ``Right hand``."""
    return name.replace("_", " ").capitalize()


def fig3_panels(hand: str, force_axes, limbs: dict[str, tuple[str, ...]]) -> list[Panel]:
    """The 9 panels of Fig. 3 in reading order (a)…(i)."""
    motion = [a for a, f in zip(AXES, force_axes) if not f]
    force = [a for a, f in zip(AXES, force_axes) if f]
    h = _nice(hand)
    panels = [
        Panel(f"(a) {h} position error", "position error [mm]",
              tuple((a, f"{hand}.pos_err_{a}") for a in motion), 1e3, empty_note="no motion axes"),
        Panel(f"(b) {h} force error", "force error [mN]",
              tuple((a, f"{hand}.force_err_{a}") for a in force), 1e3,
              empty_note="no force-controlled axes"),
        Panel("(c) CoM error", "CoM error [mm]", tuple((a, f"com_err_{a}") for a in AXES), 1e3),
        Panel("(d) Linear momentum", "linear momentum [g m/s]",
              tuple((a, f"p_{a}") for a in AXES), 1e3),
        Panel("(e) Angular momentum about the CoM", "angular momentum [g m²/s]",
              tuple((a, f"l_{a}") for a in AXES), 1e3),
    ]
    for letter, limb in zip("fghi", LIMBS):
        joints = tuple(limbs.get(limb, ()))
        panels.append(Panel(f"({letter}) {_nice(limb)} joint velocities", "joint velocity [rad/s]",
                            tuple((j, f"dq.{j}") for j in joints), joints=True,
                            empty_note=f"no joints for {limb}"))
    return panels


def _default_limbs(limbs):
    """The limbs to plot: those given (a robot description's ``limbs``), else none."""
    return {} if limbs is None else limbs


def _check_columns(log: pd.DataFrame, panels: list[Panel], name: str = "log") -> None:
    needed = ["t"] + [col for p in panels for _, col in p.lines]
    missing = [c for c in needed if c not in log]
    if missing:
        raise ValueError(f"{name} lacks columns needed for the plot: {', '.join(missing[:8])}"
                         + (f" (+{len(missing) - 8} more)" if len(missing) > 8 else ""))


# -- figure helpers ---------------------------------------------------------------------------
def _new_figure() -> tuple[Figure, np.ndarray]:
    fig = Figure(figsize=FIGSIZE, dpi=DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 3, sharex=True)
    return fig, axes.ravel()


def _style(ax, panel: Panel) -> None:
    ax.set_title(panel.title, fontsize=10)
    ax.set_ylabel(panel.ylabel, fontsize=8)
    ax.tick_params(labelsize=7, labelbottom=True)
    ax.set_xlabel("time [s]", fontsize=8)
    ax.grid(True, alpha=0.4)
    tidy_ticks(ax)
    if not panel.lines:
        ax.text(0.5, 0.5, panel.empty_note, transform=ax.transAxes, ha="center", va="center",
                color="0.5", fontsize=9)


def _finish(fig: Figure, title: str, top: float = 1.0, bottom: float = 0.0) -> None:
    """Suptitle, room for y-axis offset texts (e.g. ``1e-5``) under the titles, tight layout
    above ``bottom`` (a figure fraction kept for a legend there)."""
    if title:
        fig.suptitle(title, fontsize=12)
        top = min(top, 0.96)
    fig.draw_without_rendering()            # tick formatters decide their offset texts here
    for ax in fig.axes:
        if ax.yaxis.get_offset_text().get_text():
            ax.yaxis.get_offset_text().set_fontsize(7)
            ax.set_title(ax.get_title(), fontsize=10, pad=12)
    fig.tight_layout(rect=(0.0, bottom, 1.0, top))


FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}


def figure_format(path: Path | str) -> str:
    """The file format named by ``path``'s extension (png, svg or pdf); anything else is an error."""
    return format_by_extension(path, FORMATS, "figure")


def _save_atomic(fig: Figure, out: Path | str) -> Path:
    """Save ``fig`` in the format of ``out``'s extension (PNG at ``DPI``, or vector SVG/PDF)
    atomically (:func:`wbc.results.outputs.atomic_file`)."""
    out = Path(out)
    fmt = figure_format(out)
    if fmt != "png":
        from matplotlib.backends.backend_pdf import FigureCanvasPdf
        from matplotlib.backends.backend_svg import FigureCanvasSVG

        (FigureCanvasPdf if fmt == "pdf" else FigureCanvasSVG)(fig)
    try:
        with atomic_file(out, "wb") as fh:
            fig.savefig(fh, format=fmt, dpi=DPI, metadata=_stable_metadata(fmt))
    finally:
        fig.clear()
    return out


def _stable_metadata(fmt: str) -> dict:
    """No creation date or software version in the file: the same figure gives the same bytes."""
    if fmt == "svg":
        return {"Date": None, "Creator": None}
    if fmt == "pdf":
        return {"CreationDate": None, "Creator": None, "Producer": None}
    return {"Software": None}


# -- one run ----------------------------------------------------------------------------------
def fig3_figure(log: pd.DataFrame, *, title: str = "", limbs=None, hand: str = "right_hand",
                force_axes=None, markers=(), phases=()) -> Figure:
    """The Fig. 3 layout of one run log as a :class:`Figure` (not saved).

    ``limbs`` maps right_leg/left_leg/right_arm/left_arm to joint names (a robot description's
    ``limbs``; default: none, the joint panels say so);
    ``force_axes`` is (x, y, z) bools, True on force-controlled axes (default: inferred from
    the log, see :func:`infer_force_axes`); ``markers`` are (t [s], label) drawn as dashed
    vertical lines (:func:`wbc.report.marks.scenario_markers`); ``phases`` the scenario's contact
    timeline (:func:`wbc.scenario.contact_timeline.phase_timeline`), shaded per foot
    (:mod:`wbc.report.phase_shading`), with the plant's measured sole contact of the log. Panels (a) and (b) draw the hand's
    position and force references in grey on a right-hand axis.
    """
    force_axes = infer_force_axes(log, hand) if force_axes is None else tuple(force_axes)
    panels = fig3_panels(hand, force_axes, _default_limbs(limbs))
    _check_columns(log, panels)
    fig, axes = _new_figure()
    t = log["t"].to_numpy()
    refs = _references(axes, log, hand, force_axes, {a: "-" for a in AXES})
    for k, (ax, panel) in enumerate(zip(axes, panels)):
        for label, col in panel.lines:
            ax.plot(t, log[col].to_numpy() * panel.scale, lw=1.0, label=label,
                    color=AXIS_COLOURS.get(label) if not panel.joints else None)
        _style(ax, panel)
        if panel.lines:
            handles, labels = ax.get_legend_handles_labels()
            if refs[k] is not None:
                handles, labels = [*handles, refs[k]], [*labels, refs[k].get_label()]
            ax.legend(handles, labels, fontsize=6 if panel.joints else 7, ncol=2 if panel.joints else 4,
                      loc="best", framealpha=0.6, handlelength=1.5)
    draw_markers(axes, list(markers), label_axes=axes[:3])
    shade_phases(axes, phases)
    if changes_contacts(phases):
        mark_pressed(axes, pressed_spans(log, list(dict.fromkeys(iv.foot for iv in phases))))
    _finish(fig, title, bottom=PHASE_LEGEND_HEIGHT if phase_legend(fig, phases) else 0.0)
    return fig


def _references(axes, log: pd.DataFrame, hand: str, force_axes, styles: dict[str, str]) -> list:
    """Panel (a): the hand's reference displacement from its start [mm]; (b): the reference force
    [mN]. Returns the legend handle of each panel's reference (None where it has none)."""
    t = log["t"].to_numpy()
    motion = {a: (log[c] - log[c].iloc[0]).to_numpy() * 1e3 for a, f in zip(AXES, force_axes)
              if not f and (c := f"{hand}.pos_des_{a}") in log and (log[c] != log[c].iloc[0]).any()}
    force = {a: log[c].to_numpy() * 1e3 for a, f in zip(AXES, force_axes)
             if f and (c := f"{hand}.force_des_{a}") in log}
    return [draw_reference(axes[0], t, motion, "reference [mm]", styles),
            draw_reference(axes[1], t, force, "reference force [mN]", styles), *[None] * (len(axes) - 2)]


def plot_fig3(log: pd.DataFrame, out_png: Path | str, *, title: str = "", limbs=None,
              hand: str = "right_hand", force_axes=None, markers=(), phases=()) -> Path:
    """Render :func:`fig3_figure` to ``out_png`` (format by extension, written atomically)."""
    fig = fig3_figure(log, title=title, limbs=limbs, hand=hand, force_axes=force_axes, markers=markers,
                      phases=phases)
    return _save_atomic(fig, out_png)


def run_title(metadata: dict, summary: dict | None = None) -> str:
    """``<scenario> — <controller>``, plus the status and end time when the run did not end ok."""
    title = f"{metadata.get('scenario', '?')} — {metadata.get('controller', '?')}"
    status = (summary or {}).get("status", "ok")
    if status != "ok":
        title += f" ({status} at t = {summary.get('t_end', float('nan')):.3f} s)"
    return title


def plot_run(run_dir: Path | str, out_png: Path | str | None = None) -> Path:
    """Plot a results folder (``results/<scenario>/<controller>/``) to ``run_dir/fig3.png``."""
    run_dir = Path(run_dir)
    run = load_run(run_dir)                 # log, summary, metadata and scenario of one run
    log, summary, meta = run.log, run.summary, run.metadata
    log_path = run_dir / "log.parquet"
    if len(log) == 0:
        raise ResultsError(f"{log_path}: has no rows (nothing to plot)")
    robot = run_description(run_dir, run.scenario())
    hand = run_hand(run_dir, robot)
    if hand not in [h.name for h in robot.hands]:
        raise ResultsError(f"{run_dir / 'scenario.json'}: wall.hand: expected a hand of robot "
                           f"{robot.name!r} ({', '.join(h.name for h in robot.hands)}), got {hand!r}")
    panels = fig3_panels(hand, infer_force_axes(log, hand), _default_limbs(robot.limbs))
    try:
        _check_columns(log, panels, str(log_path))
    except ValueError as exc:
        raise ResultsError(str(exc)) from None
    plotted = [col for p in panels for _, col in p.lines]
    if not np.isfinite(log[plotted].to_numpy(dtype=float)).any():
        raise ResultsError(f"{log_path}: every value to plot is NaN or inf (nothing to plot)")
    out = run_dir / "fig3.png" if out_png is None else out_png
    return plot_fig3(log, out, title=run_title(meta, summary), limbs=robot.limbs, hand=hand,
                     markers=run_markers(run_dir, meta), phases=run_phases(run_dir, meta, robot))


# -- several controllers ----------------------------------------------------------------------
def _limb_norm(log: pd.DataFrame, panel: Panel) -> np.ndarray:
    """Euclidean norm per row of the panel's columns (a limb's joint velocities [rad/s], or an
    error/momentum vector), times nothing: callers apply ``panel.scale``."""
    return np.linalg.norm(log[[col for _, col in panel.lines]].to_numpy(), axis=1)


def compare_figure(logs: dict[str, pd.DataFrame], *, title: str = "", limbs=None,
                   hand: str = "right_hand", force_axes=None, markers=(), baseline: bool = False,
                   log_scale: bool = False, phases=()) -> Figure:
    """The Fig. 3 layout with several controllers overlaid, one colour per controller.

    Axis panels use one line style per axis (x solid, y dashed, z dotted); joint panels show the
    norm of each limb's joint velocity vector [rad/s]. ``force_axes`` defaults to the union of
    the axes inferred from every log. Reference controllers (``pd-hold``, which tracks nothing
    and would set the scale) are left out unless ``baseline`` (or they are all there is).
    ``log_scale``: every panel shows the magnitude (Euclidean norm over its axes) on a log
    axis, the view that separates controllers whose errors differ by decades. ``phases``: the
    scenario's contact timeline, shaded as in :func:`fig3_figure`.
    """
    if not logs:
        raise ValueError("plot_compare needs at least one log")

    colours = {name: controller_colour(name) for name in logs}      # the same colour in every figure
    if not baseline and any(not is_reference(n) for n in logs):
        logs = {n: lg for n, lg in logs.items() if not is_reference(n)}
    if force_axes is None:
        inferred = [infer_force_axes(log, hand) for log in logs.values()]
        force_axes = tuple(any(f[i] for f in inferred) for i in range(3))
    panels = fig3_panels(hand, force_axes, _default_limbs(limbs))
    for name, log in logs.items():
        _check_columns(log, panels, name=f"log of {name!r}")
    fig, axes = _new_figure()
    for name, log in logs.items():
        color, t = colours[name], log["t"].to_numpy()
        for ax, panel in zip(axes, panels):
            if (panel.joints or log_scale) and panel.lines:
                values = _limb_norm(log, panel) * panel.scale
                ax.plot(t, np.maximum(values, 1e-12) if log_scale else values, color=color, lw=1.0)
                continue
            for label, col in panel.lines:
                ax.plot(t, log[col].to_numpy() * panel.scale, color=color, lw=1.0,
                        ls=AXIS_STYLES.get(label, "-"))
    for ax, panel in zip(axes, panels):
        if panel.joints and panel.lines:
            panel = Panel(panel.title + " (norm)", "‖dq‖ [rad/s]", panel.lines, joints=True)
        elif log_scale and panel.lines:
            panel = Panel(panel.title + " (magnitude)", "‖" + panel.ylabel.replace(" [", "‖ ["), panel.lines,
                          panel.scale)
        _style(ax, panel)
        if log_scale and panel.lines:
            _log_axis(ax)
    refs = [None] * len(axes)
    if not log_scale:
        first = next(iter(logs.values()))
        refs = _references(axes, first, hand, force_axes, AXIS_STYLES)
    for ax, panel, ref in zip(axes, panels, refs):
        if panel.lines and not panel.joints and not log_scale:
            _axis_legend(ax, [label for label, _ in panel.lines], ref)
    draw_markers(axes, list(markers), label_axes=axes[:3])
    shade_phases(axes, phases)
    legend_y = 0.965 if title else 0.995
    _controller_legend(fig, list(logs), legend_y, [colours[n] for n in logs])
    _finish(fig, title, top=legend_y - 0.03, bottom=PHASE_LEGEND_HEIGHT if phase_legend(fig, phases) else 0.0)
    return fig


def _axis_legend(ax, labels: list[str], reference=None) -> None:
    """Line style per axis, and the grey reference curve when the panel has one."""
    handles = [Line2D([], [], color="0.3", ls=AXIS_STYLES.get(a, "-"), lw=1.0) for a in labels]
    if reference is not None:
        handles, labels = [*handles, reference], [*labels, reference.get_label()]
    ax.legend(handles, labels, fontsize=7, ncol=4, loc="best", framealpha=0.6,
              handlelength=2.0)


def _log_axis(ax, decades: float = 6.0) -> None:
    """Log y axis showing at most ``decades`` below the panel's largest value (values are
    clipped at 1e-12 before plotting; machine-precision noise is not worth a decade each)."""
    ax.set_yscale("log")
    top = max((float(np.nanmax(line.get_ydata())) for line in ax.get_lines() if len(line.get_ydata())),
              default=1.0)
    if top > 0:
        ax.set_ylim(top * 10.0 ** -decades, top * 2.0)


def _controller_legend(fig: Figure, names: list[str], y: float, colours: list[str]) -> None:
    """One colour per controller, centred above the panels at figure height ``y`` (0–1)."""
    handles = [Line2D([], [], color=c, lw=2.0) for c in colours]
    fig.legend(handles, names, loc="upper center", bbox_to_anchor=(0.5, y),
               ncol=min(len(names), 6), fontsize=9, frameon=False)


def plot_compare(logs: dict[str, pd.DataFrame], out_png: Path | str, *, title: str = "",
                 limbs=None, hand: str = "right_hand", force_axes=None, markers=(), baseline: bool = False,
                 log_scale: bool = False, phases=()) -> Path:
    """Render :func:`compare_figure` to ``out_png`` (format by extension, written atomically)."""
    fig = compare_figure(logs, title=title, limbs=limbs, hand=hand, force_axes=force_axes, markers=markers,
                         baseline=baseline, log_scale=log_scale, phases=phases)
    return _save_atomic(fig, out_png)
