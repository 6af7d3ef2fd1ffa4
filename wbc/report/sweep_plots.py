"""Figures of a sweep table and its section of the HTML report.

* ``vs-<parameter>.png``: each headline metric against one swept parameter, a line per
  controller: the median over the other parameters and seeds of the runs that stayed ``ok``,
  the band their min–max; a red × at the bottom marks a value where a run failed.
* ``success-map.png``: the fraction of runs that stayed ``ok`` per cell; for a 2-D sweep one
  panel per controller over the two parameters, for a 1-D sweep one panel of controller ×
  value.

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


def _unit(metric: str) -> str:
    unit = METRICS.get(metric, ("", None))[0]
    return f" [{unit}]" if unit and unit != "-" else ""


def metric_figure(df: pd.DataFrame, param: str, metrics: list[str]) -> Figure:
    n = len(metrics)
    cols = min(3, n)
    rows = -(-n // cols)
    fig = Figure(figsize=(4.2 * cols, 2.9 * rows), dpi=DPI, layout="constrained")
    x_all, labels = _axis(df[param])
    df = df.assign(_x=x_all, _ok=df["status"] == "ok")
    for k, metric in enumerate(metrics):
        ax = fig.add_subplot(rows, cols, k + 1)
        for ctrl, g in df.groupby("controller", sort=False):
            ok = g[g["_ok"]]
            stats = pd.to_numeric(ok[metric], errors="coerce").groupby(ok["_x"]).agg(["median", "min", "max"])
            line, = ax.plot(stats.index, stats["median"], marker="o", ms=3, label=ctrl)
            ax.fill_between(stats.index, stats["min"], stats["max"], color=line.get_color(), alpha=0.15, lw=0)
            bad = np.unique(g.loc[~g["_ok"], "_x"])
            if len(bad):
                ax.plot(bad, np.zeros_like(bad), "x", color=line.get_color(), ms=7, mew=2,
                        transform=ax.get_xaxis_transform(), clip_on=False)
        v = pd.to_numeric(df.loc[df["_ok"], metric], errors="coerce")
        v = v[v > 0]
        if len(v) and v.max() / v.min() > 100:
            ax.set_yscale("log")
        else:
            ax.ticklabel_format(axis="y", useOffset=False, style="sci", scilimits=(-3, 4))
        ax.set_title(metric + _unit(metric), fontsize=9)
        ax.set_xlabel(param, fontsize=8)
        if labels is not None:
            ax.set_xticks(range(len(labels)), labels, fontsize=7, rotation=20)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    fig.axes[0].legend(fontsize=7)
    fig.suptitle(f"headline metrics vs {param} (median of ok runs, band min–max, × a failed run)", fontsize=10)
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
    xlab, ylab, grids = success_grid(df, params)
    if len(params) == 1:                     # one panel: a row per controller
        fig = Figure(figsize=(1.6 + 0.7 * len(xlab), 0.9 + 0.45 * len(grids)), dpi=DPI, layout="constrained")
        ax = fig.add_subplot()
        _cells(ax, np.vstack(list(grids.values())), xlab, list(grids))
        ax.set_xlabel(params[0], fontsize=8)
        fig.suptitle("fraction of runs that stay ok", fontsize=10)
        return fig
    fig = Figure(figsize=(min(1.2 + 3.6 * len(grids), 18), 3.6), dpi=DPI, layout="constrained")
    for k, (c, grid) in enumerate(grids.items()):
        ax = fig.add_subplot(1, len(grids), k + 1)
        _cells(ax, grid, xlab, ylab if k == 0 else None)
        ax.set_title(c, fontsize=9)
        ax.set_xlabel(params[0], fontsize=8)
        if k == 0:
            ax.set_ylabel(params[1], fontsize=8)
    fig.suptitle("where each controller stays ok (fraction of runs)", fontsize=10)
    return fig


def _cells(ax, grid: np.ndarray, xlabels: list[str], ylabels: list[str] | None) -> None:
    ax.imshow(grid, cmap="RdYlGn", vmin=0.0, vmax=1.0, aspect="auto", origin="lower")
    ax.set_xticks(range(len(xlabels)), xlabels, fontsize=7, rotation=30)
    ax.set_yticks(range(grid.shape[0]), ylabels or [""] * grid.shape[0], fontsize=7)
    for (i, j), v in np.ndenumerate(grid):
        if np.isfinite(v):
            ax.text(j, i, f"{v:.0%}" if 0 < v < 1 else ("ok" if v == 1 else "×"), ha="center", va="center",
                    fontsize=6)


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    tmp = path.with_name(f".{path.name}.tmp")
    fig.savefig(tmp, format="png")
    tmp.replace(path)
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
        counts = df.groupby(["controller", "status"]).size().unstack(fill_value=0)
        imgs = "".join(figure_html(p.read_bytes(), p.name, f"<code>{html.escape(p.name)}</code>")
                       for p in sorted(folder.glob("*.png")))
        parts.append(f"<section><h2>Sweep {html.escape(manifest.get('name', folder.name))}</h2>"
                     f"<p class=\"note\">{html.escape(manifest.get('description', ''))} {len(df)} of "
                     f"{manifest.get('runs', '?')} runs in <code>{html.escape(str(folder / 'table.parquet'))}"
                     f"</code>; parameters: {html.escape(', '.join(manifest.get('parameters', [])))}.</p>"
                     f"{counts.to_html(classes='bench')}{imgs}</section>")
    return "".join(parts)
