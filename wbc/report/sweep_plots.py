"""Figures of a sweep table and its section of the HTML report.

* ``vs-<parameter>.png``: each headline metric (in the scoreboard's units) against one swept
  parameter (named with its unit, :func:`parameter_label`), a line per controller in its fixed
  colour: the median over the other parameters and seeds of the runs that stayed ``ok``, the
  band their min–max; a strip under each panel marks with × the values where a run of that
  controller failed (a row per controller). A metric that varies less than its floor is shown
  as the constant it is.
* ``success-map.png``: the fraction of runs that stayed ``ok`` per cell; for a 2-D sweep one
  panel per controller over the two parameters (at most three per row), for a 1-D sweep one
  panel of controller × value.
* :func:`status_table`: runs per controller and status, and the share that stayed ok.

Built with :class:`matplotlib.figure.Figure` and the Agg canvas (no pyplot, no global state).
"""

from __future__ import annotations

import html
import json
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from wbc.results.scoreboard import HEADLINE
from wbc.report.parts import METRICS
from wbc.report.parts import figure_html

DPI = 110
NOT_PARAMETERS = ("seed",)                 # swept, but noise: aggregated, never an axis
EVERY_RUN = ("t_end",)                     # drawn over every run (how long it lasted), not the ok ones only


def headline_metrics(df: pd.DataFrame) -> list[str]:
    """``t_end`` and the scoreboard's headline metrics that the table has and that vary
    (compute times excluded: they measure the machine, not the controller)."""
    out = []
    for m in ("t_end", *(h.key for h in HEADLINE)):
        if m.startswith("time_") or m not in df.columns:
            continue
        v = pd.to_numeric(df[m], errors="coerce")
        if v.notna().any() and v.nunique() > 1:
            out.append(m)
    return out


def _axis(values: pd.Series) -> tuple[np.ndarray, list[str] | None]:
    """Positions of a parameter's values: the numbers themselves, or 0..n-1 with labels."""
    num = pd.to_numeric(values, errors="coerce")
    if num.notna().all():
        return num.to_numpy(float), None
    labels = sorted(values.astype(str).unique())
    return values.astype(str).map({v: i for i, v in enumerate(labels)}).to_numpy(float), labels


AXES_NAMES = "xyz"
PARAMETER_NAMES = (      # (pattern of a dotted scenario key, its name with {groups}, unit)
    (r"disturbances\.pushes\.(\d+)\.force\.(\d)", "push {p} force {axis}", "N"),
    (r"disturbances\.pushes\.(\d+)\.force", "push {p} force", "N"),
    (r"disturbances\.pushes\.(\d+)\.duration", "push {p} duration", "s"),
    (r"disturbances\.pushes\.(\d+)\.start", "push {p} start", "s"),
    (r"tasks\.hands\.(\w+)\.kp", "{0} gain K_p", "1/s²"),
    (r"tasks\.hands\.(\w+)\.kd", "{0} gain K_d", "1/s"),
    (r"tasks\.hands\.(\w+)\.kf", "{0} force gain K_Hf", "-"),
    (r"tasks\.(\w+)\.kp", "{0} gain K_p", "1/s²"),
    (r"tasks\.(\w+)\.kd", "{0} gain K_d", "1/s"),
    (r"wall\.stiffness", "wall stiffness", "N/m"),
    (r"wall\.damping", "wall damping", "N s/m"),
    (r"feet\.friction", "foot friction μ", "-"),
    (r"disturbances\.noise\.(\w+)", "noise {0}", ""),
    (r"duration", "duration", "s"),
    (r"dt", "time step", "s"),
    (r"torque_limit", "torque limit scale", "-"),
)


def parameter_label(key: str) -> str:
    """An axis label for a swept scenario key: its name and unit (``push 1 force x [N]`` for
    ``disturbances.pushes.0.force.0``), else the key itself."""
    import re

    for pattern, name, unit in PARAMETER_NAMES:
        m = re.fullmatch(pattern, key)
        if m:
            groups = ["CoM" if g == "com" else g.replace("_", " ") for g in m.groups()]
            text = name.format(*groups, p=int(groups[0]) + 1 if groups and groups[0].isdigit() else "",
                               axis=AXES_NAMES[int(groups[1])] if len(groups) > 1 and groups[1].isdigit() else "")
            return f"{text} [{unit}]" if unit else text
    return key


def metric_display(metric: str) -> tuple[str, float, float]:
    """(label with unit, scale, floor [SI]) of a metric in the scoreboard's units (mm, mN, g m/s, …):
    the same numbers as the scoreboard and Fig. 3."""
    for m in HEADLINE:
        if m.key == metric:
            return f"{m.label} [{m.unit}]", m.scale, m.floor
        if m.fallback and m.fallback == metric:        # the all-time peak beside the headline one
            return f"{m.label} incl. start-up [{m.unit}]", m.scale, m.floor
    if metric == "t_end":
        return "run end t_end, every run [s]", 1.0, 1e-9
    return metric + _unit(metric), 1.0, 0.0


def _unit(metric: str) -> str:
    unit = METRICS.get(metric, ("", None))[0]
    return f" [{unit}]" if unit and unit != "-" else ""


def metric_figure(df: pd.DataFrame, param: str, metrics: list[str]) -> Figure:
    """One panel per metric against ``param``; runs that did not stay ok are × in a strip under
    the panel, one row per controller (never stacked on the axis); a metric whose spread is
    below its floor (or 1e-9 of its value) is drawn as the constant it is."""
    from matplotlib.ticker import FuncFormatter

    from wbc.report.colours import controller_colour
    from wbc.report.marks import plain_tick

    n = len(metrics)
    cols = min(3, n)
    rows = -(-n // cols)
    x_all, labels = _axis(df[param])
    df = df.assign(_x=x_all, _ok=df["status"] == "ok")
    controllers = list(dict.fromkeys(df["controller"]))
    failures = bool((~df["_ok"]).any())
    fig = Figure(figsize=(4.4 * cols, (3.2 + 0.5 * failures) * rows), dpi=DPI, layout="constrained")
    grid = fig.add_gridspec(rows * 2, cols, height_ratios=[5, 1.2 if failures else 0.001] * rows)
    xlabel = parameter_label(param)
    for k, metric in enumerate(metrics):
        label, scale, floor = metric_display(metric)
        ax = fig.add_subplot(grid[2 * (k // cols), k % cols])
        strip = fig.add_subplot(grid[2 * (k // cols) + 1, k % cols], sharex=ax) if failures else None
        for c in controllers:
            g = df[df["controller"] == c]
            colour = controller_colour(c)
            ok = g if metric in EVERY_RUN else g[g["_ok"]]
            stats = (pd.to_numeric(ok[metric], errors="coerce") * scale).groupby(ok["_x"]).agg(["median", "min", "max"])
            ax.plot(stats.index, stats["median"], marker="o", ms=3, label=c, color=colour)
            ax.fill_between(stats.index, stats["min"], stats["max"], color=colour, alpha=0.15, lw=0)
            bad = np.unique(g.loc[~g["_ok"], "_x"])
            if strip is not None and len(bad):
                strip.plot(bad, np.full(len(bad), controllers.index(c)), "x", color=colour, ms=6, mew=1.8)
        v = pd.to_numeric(df[metric] if metric in EVERY_RUN else df.loc[df["_ok"], metric],
                          errors="coerce").dropna() * scale
        title = label
        if len(v) and v.max() - v.min() <= max(floor * scale, 1e-9 * float(np.abs(v).max())):
            centre = float(v.median())
            pad = max(abs(centre) * 0.05, floor * scale, 1e-12)
            ax.set_ylim(centre - pad, centre + pad)
            ax.set_yticks([centre])
            title += f" — constant (spread < {pad:g})"
        elif (v > 0).all() and len(v) and v.max() / v.min() > 100:
            ax.set_yscale("log")
        if ax.get_yscale() == "linear":
            ax.yaxis.set_major_formatter(FuncFormatter(plain_tick))
        ax.set_title(title, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        bottom = strip if strip is not None else ax
        if strip is not None:
            ax.tick_params(labelbottom=False)
            strip.set_ylim(-0.7, len(controllers) - 0.3)
            strip.set_yticks([])
            strip.set_ylabel("failed", fontsize=7, rotation=0, ha="right", va="center")
            strip.grid(axis="x", alpha=0.3)
            strip.tick_params(labelsize=7)
        bottom.set_xlabel(xlabel, fontsize=8)
        if labels is not None:
            bottom.set_xticks(range(len(labels)), labels, fontsize=7, rotation=20)
    fig.axes[0].legend(fontsize=7)
    fig.suptitle(f"headline metrics vs {xlabel} (median of the runs that stayed ok, band min–max"
                 + ("; ×: a run that failed" if failures else "") + ")", fontsize=10)
    return fig


def _levels(values: pd.Series) -> tuple[np.ndarray, list[float], list[str]]:
    """(position of every row, sorted distinct positions, their labels) of one parameter."""
    xs, labels = _axis(values)
    levels = sorted(set(xs))
    return xs, levels, [labels[int(v)] if labels else f"{v:g}" for v in levels]


def success_grid(df: pd.DataFrame, params: list[str]) -> tuple[list[str], list[str], dict[str, np.ndarray]]:
    """(x labels, y labels, controller -> fraction of ``ok`` runs per cell [rows y, columns x]).

    x is ``params[0]``, y is ``params[1]`` (a single row for a 1-D sweep); runs that differ in
    anything else (seeds, further parameters) share a cell. NaN: no run in that cell.
    """
    ok = (df["status"] == "ok").to_numpy(float)
    x, xl, xlab = _levels(df[params[0]])
    if len(params) > 1:
        y, yl, ylab = _levels(df[params[1]])
    else:
        y, yl, ylab = np.zeros(len(df)), [0.0], [""]
    grids = {}
    for c in dict.fromkeys(df["controller"]):
        mine = (df["controller"] == c).to_numpy()
        grid = np.full((len(yl), len(xl)), np.nan)
        for i, b in enumerate(yl):
            for j, a in enumerate(xl):
                sel = mine & (x == a) & (y == b)
                if sel.any():
                    grid[i, j] = ok[sel].mean()
        grids[c] = grid
    return xlab, ylab, grids


def success_figure(df: pd.DataFrame, params: list[str]) -> Figure:
    """The fraction of runs that stayed ok per cell; 2-D sweeps: one panel per controller, at
    most 3 per row (the figure stays readable at a report's width)."""
    xlab, ylab, grids = success_grid(df, params)
    if len(params) == 1:                     # one panel: a row per controller
        fig = Figure(figsize=(max(4.0, 1.8 + 0.6 * len(xlab)), 1.2 + 0.4 * len(grids)), dpi=DPI, layout="constrained")
        ax = fig.add_subplot()
        _cells(ax, np.vstack(list(grids.values())), xlab, list(grids))
        ax.set_xlabel(parameter_label(params[0]), fontsize=9)
        fig.suptitle("fraction of runs that stay ok", fontsize=10)
        return fig
    cols = min(3, len(grids))
    rows = -(-len(grids) // cols)
    cell_w = max(2.6, 0.42 * len(xlab) + 1.0)
    fig = Figure(figsize=(0.8 + cell_w * cols, 0.6 + (0.45 * len(ylab) + 1.3) * rows), dpi=DPI, layout="constrained")
    for k, (c, grid) in enumerate(grids.items()):
        ax = fig.add_subplot(rows, cols, k + 1)
        _cells(ax, grid, xlab, ylab if k % cols == 0 else None)
        ax.set_title(c, fontsize=10)
        if k // cols == rows - 1 or k + cols >= len(grids):
            ax.set_xlabel(parameter_label(params[0]), fontsize=8)
        if k % cols == 0:
            ax.set_ylabel(parameter_label(params[1]), fontsize=8)
    fig.suptitle("where each controller stays ok (fraction of runs)", fontsize=11)
    return fig


def _cells(ax, grid: np.ndarray, xlabels: list[str], ylabels: list[str] | None) -> None:
    ax.imshow(grid, cmap="RdYlGn", vmin=0.0, vmax=1.0, aspect="auto", origin="lower")
    ax.set_xticks(range(len(xlabels)), xlabels, fontsize=8, rotation=30)
    ax.set_yticks(range(grid.shape[0]), ylabels or [""] * grid.shape[0], fontsize=8)
    for (i, j), v in np.ndenumerate(grid):
        if np.isfinite(v):
            ax.text(j, i, f"{v:.0%}" if 0 < v < 1 else ("ok" if v == 1 else "×"), ha="center", va="center",
                    fontsize=8, color="white" if v < 0.2 or v > 0.85 else "black")


def status_table(df: pd.DataFrame) -> pd.DataFrame:
    """One row per controller (sweep order): runs, ``ok``, each other status that occurs, and
    ``stayed ok [%]``."""
    statuses = ["ok", *sorted(set(df["status"]) - {"ok"})]
    rows = []
    for c in dict.fromkeys(df["controller"]):
        st = df.loc[df["controller"] == c, "status"]
        rows.append({"controller": c, "runs": len(st), **{s: int((st == s).sum()) for s in statuses},
                     "stayed ok [%]": round(100.0 * float((st == "ok").mean()), 1)})
    return pd.DataFrame(rows, columns=["controller", "runs", *statuses, "stayed ok [%]"])


def status_text(df: pd.DataFrame) -> str:
    """:func:`status_table` as aligned text columns (the sweep command's summary)."""
    t = status_table(df).astype(str)
    widths = [max(len(c), *(len(v) for v in t[c])) for c in t.columns]
    lines = ["  ".join(c.ljust(w) if k == 0 else c.rjust(w) for k, (c, w) in enumerate(zip(t.columns, widths)))]
    for row in t.itertuples(index=False):
        lines.append("  ".join(v.ljust(w) if k == 0 else v.rjust(w) for k, (v, w) in enumerate(zip(row, widths))))
    return "\n".join(lines)


def status_html(df: pd.DataFrame) -> str:
    t = status_table(df)
    head = "".join(f"<th>{html.escape(c)}</th>" for c in t.columns)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(v))}</td>" for v in row) + "</tr>"
                   for row in t.itertuples(index=False))
    return f'<table class="bench"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def _save(fig: Figure, path: Path) -> Path:
    from wbc.results.outputs import atomic_file

    FigureCanvasAgg(fig)
    with atomic_file(path, "wb") as fh:
        fig.savefig(fh, format="png")
    return path


def plot_sweep(folder: Path | str) -> list[Path]:
    """Write the sweep's figures into its folder; return their paths."""
    folder = Path(folder)
    manifest = json.loads((folder / "sweep.json").read_text())
    df = pd.read_parquet(folder / "table.parquet")
    params = [p for p in manifest["parameters"] if p in df.columns and p not in NOT_PARAMETERS
              and df[p].nunique() > 1]
    metrics = headline_metrics(df)
    out = []
    for p in params:
        if metrics:
            out.append(_save(metric_figure(df, p, metrics), folder / f"vs-{p}.png"))
    if params:
        out.append(_save(success_figure(df, params), folder / "success-map.png"))
    return out


def report_section(results_dir: Path | str) -> str:
    """HTML of every sweep folder ``<results>/<name>/sweep.json``: status counts and figures."""
    parts = []
    for manifest_path in sorted(Path(results_dir).glob("*/sweep.json")):
        folder = manifest_path.parent
        try:
            manifest = json.loads(manifest_path.read_text())
            df = pd.read_parquet(folder / "table.parquet", columns=["controller", "status"])
        except (OSError, ValueError) as exc:
            parts.append(f"<section><h2>Sweep {html.escape(folder.name)}</h2><p>unreadable: "
                         f"{html.escape(str(exc))}</p></section>")
            continue
        imgs = "".join(figure_html(p.read_bytes(), p.name, f"<code>{html.escape(p.name)}</code>")
                       for p in sorted(folder.glob("*.png")))
        parts.append(f"<section><h2>Sweep {html.escape(manifest.get('name', folder.name))}</h2>"
                     f"<p class=\"note\">{html.escape(manifest.get('description', ''))} {len(df)} of "
                     f"{manifest.get('runs', '?')} runs in <code>{html.escape(str(folder / 'table.parquet'))}"
                     f"</code>; parameters: {html.escape(', '.join(manifest.get('parameters', [])))}.</p>"
                     f"{status_html(df)}{imgs}</section>")
    return "".join(parts)
