"""Figures of a ``wbc tune`` study folder (``trials.csv``, ``tune.json``): the optimisation history
(each trial's score and the best so far), the parameter importances, and in pareto mode the
tracking-vs-effort plane with its Pareto front. Agg canvas, no pyplot."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from wbc.results.outputs import atomic_file


def _save(fig: Figure, dest: Path) -> Path:
    FigureCanvasAgg(fig)
    with atomic_file(dest, "wb") as fh:
        fig.savefig(fh, format="png", dpi=110)
    return dest


def plot_tune(folder: Path | str) -> list[Path]:
    """``history.png``, ``importances.png`` (when there are importances) and ``pareto.png``
    (pareto mode) in ``folder``; returns the files written."""
    folder = Path(folder)
    meta = json.loads((folder / "tune.json").read_text())
    df = pd.read_csv(folder / "trials.csv") if (folder / "trials.csv").stat().st_size > 1 else pd.DataFrame()
    if df.empty or "trial" not in df:
        return []
    df = df.sort_values("trial")
    title = f"{meta['scenario']} × {meta['controller']} ({meta['objective']}, seed {meta['seed']})"
    written = []
    labels = meta["labels"]
    fig = Figure(figsize=(7, 3.6))
    ax = fig.add_subplot()
    y = df[labels].mean(axis=1).to_numpy()
    ax.plot(df["trial"], y, "o", ms=3, color="0.5", label="trial" + (" (mean of both)" if len(labels) > 1 else ""))
    ax.plot(df["trial"], np.minimum.accumulate(y), "-", color="C0", label="best so far")
    untuned = meta.get("untuned_score") or [1.0] * len(labels)
    ax.axhline(sum(untuned) / len(untuned), color="C3", lw=0.8, ls="--", label="untuned")
    if np.nanmax(y) > 10 * np.nanmin(y):          # failures (10) beside small scores: log axis
        ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel("objective (normalised by untuned, lower is better)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    written.append(_save(fig, folder / "history.png"))
    imp = meta.get("importances") or {}
    if imp:
        fig = Figure(figsize=(7, 0.4 * len(imp) + 1.2))
        ax = fig.add_subplot()
        names = list(imp)[::-1]
        ax.barh(names, [imp[n] for n in names], color="C0")
        ax.set_xlabel("importance (PED-ANOVA, normalised to sum 1)")
        ax.set_title(title, fontsize=9)
        ax.tick_params(axis="y", labelsize=7)
        fig.tight_layout()
        written.append(_save(fig, folder / "importances.png"))
    if len(labels) == 2:
        fig = Figure(figsize=(5, 4.2))
        ax = fig.add_subplot()
        ax.plot(df[labels[1]], df[labels[0]], "o", ms=3, color="0.6", label="trial")
        front = df[df["trial"].isin(meta["best"].get("front", []))].sort_values(labels[1])
        ax.plot(front[labels[1]], front[labels[0]], "o-", ms=4, color="C0", label="Pareto front")
        ax.plot([untuned[1]], [untuned[0]], "*", ms=10, color="C3", label="untuned")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("effort ∫‖τ‖² dt / untuned")
        ax.set_ylabel("tracking error / untuned")
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=7)
        fig.tight_layout()
        written.append(_save(fig, folder / "pareto.png"))
    return written


def report_section(results_dir: Path | str) -> str:
    """HTML of every study ``<results>/tune/<name>/<controller>/tune.json`` (and the curated
    ``<results>/tuned/...``): best and held-out scores, the best parameters, and its figures."""
    import html

    from wbc.report.parts import figure_html

    root = Path(results_dir)
    parts = []
    for meta_path in sorted([*root.glob("tune/*/*/tune.json"), *root.glob("tuned/*/*/tune.json")]):
        folder = meta_path.parent
        try:
            meta = json.loads(meta_path.read_text())
            best, held = meta["best"], meta["held_out"]
        except (OSError, ValueError, KeyError) as exc:
            parts.append(f"<section><h2>Tuning {html.escape(str(folder))}</h2><p>unreadable: "
                         f"{html.escape(str(exc))}</p></section>")
            continue
        fmt = lambda vs: ", ".join(f"{v:.4g}" for v in vs) if vs else "—"   # noqa: E731
        params = "".join(f"<li><code>{html.escape(k)}</code> = {html.escape(repr(v))} "
                         f"(untuned {html.escape(repr(meta.get('untuned', {}).get(k)))})</li>"
                         for k, v in best.get("params", {}).items()) or "<li>no trial beat the untuned settings</li>"
        imgs = "".join(figure_html(p.read_bytes(), p.name, f"<code>{html.escape(p.name)}</code>")
                       for p in (folder / f for f in ("history.png", "importances.png", "pareto.png")) if p.is_file())
        title = f"{meta.get('scenario', '')} × {meta.get('controller', '')}"
        variants = ", ".join(meta.get("variants", []))
        held_names = ", ".join(held.get("variants", [])) or "none"
        note = (f"{meta.get('trials')} trials ({meta.get('objective', '')}, seed {meta.get('seed')}), variants "
                f"{variants}: best trial {best.get('number')} scores {fmt(best.get('values'))} "
                f"(untuned {fmt(meta.get('untuned_score'))}); "
                f"held out ({held_names}): untuned {fmt(held.get('untuned'))}, tuned {fmt(held.get('tuned'))}.")
        parts.append(f"<section><h2>Tuning {html.escape(title)}</h2><p class=\"note\">{html.escape(note)}</p>"
                     f"<ul>{params}</ul>{imgs}</section>")
    return "".join(parts)
