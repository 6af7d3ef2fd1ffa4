"""Summary tables: the key metrics of runs as a DataFrame, markdown and CSV (written atomically)."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from wbc.results.outputs import write_text


def key_columns() -> list[str]:
    """The key metrics of a run; ``hand.*`` are those of the scenario's wall hand."""
    return ["controller", "status", "t_end",
            "hand.pos_err_rms_task", "hand.pos_err_final",
            "hand.force_err_rms_task", "hand.force_err_final",
            "com_err_max", "com_err_final", "p_peak_after_startup", "p_final_rel", "l_peak_after_startup",
            "l_final_rel", "dq_absmax_final", "tau_peak_after_startup", "foot_drift_max", "cop_margin_min", "friction_ratio_max",
            "time_control_median_us", "time_control_p99_us"]


def summary_frame(summaries: list[dict], hand: str, full: bool = False) -> pd.DataFrame:
    """Runs as rows with the wall ``hand``'s metrics named ``hand.*`` (the names of the
    benchmark and the scoreboard): the key columns, or every metric with ``full``."""
    df = pd.DataFrame(summaries).rename(columns=lambda c: "hand." + c[len(hand) + 1:]
                                        if c.startswith(hand + ".") else c)
    if full:
        return df
    return df[[c for c in key_columns() if c in df.columns]]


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


def write_tables(df: pd.DataFrame, stem: Path, md_text: str | None = None) -> tuple[Path, Path]:
    """Write ``stem.csv`` (``df``, every column) and ``stem.md`` (``md_text``, default the
    markdown of ``df``) atomically."""
    csv, md = stem.with_suffix(".csv"), stem.with_suffix(".md")
    write_text(csv, df.to_csv(index=False))
    write_text(md, to_markdown(df) if md_text is None else md_text)
    return csv, md
