"""Summary tables: the key metrics of runs as a DataFrame, markdown and CSV (written atomically)."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from wbc.runner import write_atomic_text


def key_columns(hand: str) -> list[str]:
    """The headline metrics of a run, with ``hand`` the hand that works (wall hand)."""
    return ["controller", "status", "t_end",
            f"{hand}.pos_err_rms_task", f"{hand}.pos_err_final",
            f"{hand}.force_err_rms_task", f"{hand}.force_err_final",
            "com_err_max", "com_err_final", "p_peak", "p_final_rel", "l_peak", "l_final_rel",
            "dq_absmax_final", "tau_peak", "foot_drift_max", "cop_margin_min", "friction_ratio_max",
            "time_control_median_us", "time_control_p99_us"]


def summary_frame(summaries: list[dict], hand: str) -> pd.DataFrame:
    df = pd.DataFrame(summaries)
    cols = [c for c in key_columns(hand) if c in df.columns]
    return df[cols]


def _fmt(x) -> str:
    if x is None:                       # an undefined metric (null in summary.json)
        return "—"
    if isinstance(x, float):
        if math.isnan(x):
            return "—"
        if x == 0 or 1e-3 <= abs(x) < 1e4:
            return f"{x:.4g}"
        return f"{x:.3e}"
    return str(x)


def to_markdown(df: pd.DataFrame) -> str:
    head = "| " + " | ".join(df.columns) + " |"
    sep = "|" + "|".join("---" for _ in df.columns) + "|"
    rows = ["| " + " | ".join(_fmt(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join([head, sep, *rows]) + "\n"


def write_tables(df: pd.DataFrame, stem: Path) -> tuple[Path, Path]:
    """Write ``stem.csv`` and ``stem.md`` atomically."""
    csv, md = stem.with_suffix(".csv"), stem.with_suffix(".md")
    write_atomic_text(csv, df.to_csv(index=False))
    write_atomic_text(md, to_markdown(df))
    return csv, md
