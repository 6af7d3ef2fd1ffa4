"""How far summaries move between floating-point kernels: the measurement behind the tolerance
policy of ``tests/test_summaries_unchanged.py`` and the margins of ``tests/thresholds.toml``.

Run the reference pairs (``python -m tests.summary_reference --out ref-X.json``) and the benchmark
(``wbc benchmark --out bench-X``) once per configuration (``OPENBLAS_CORETYPE=...``,
``OPENBLAS_NUM_THREADS=...``, another machine), then

    python -m tests.kernel_spread --config NAME=ref-X.json,bench-X ... [--csv BENCHMARK_CSV] [--write]

prints, per reference pair, the largest relative and absolute spread of every metric, and per
benchmark pair the statuses and the range of every gated metric; ``--write`` records them in
``tests/kernel_spread.json`` (read by ``tests/test_thresholds.py``: every bound keeps its margin
over the recorded range). A configuration may give only one of the two (``NAME=ref-X.json,`` or
``NAME=,bench-X``).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from tests import thresholds
from tests.summary_reference import is_timing

PATH = Path(__file__).with_name("kernel_spread.json")


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and not (isinstance(v, float) and math.isnan(v))


def reference_spread(files: list[Path]) -> dict[str, dict[str, list]]:
    """label -> metric -> [relative spread, absolute spread] (numbers) or the set of values seen."""
    runs = [json.loads(Path(f).read_text())["pairs"] for f in files]
    out: dict[str, dict[str, list]] = {}
    for label in sorted(runs[0]):
        per = {}
        for key in sorted(set().union(*(r[label] for r in runs if label in r))):
            if is_timing(key):
                continue
            vals = [r[label].get(key) for r in runs if label in r]
            if all(_number(v) for v in vals):
                lo, hi = min(vals), max(vals)
                scale = max(abs(lo), abs(hi))
                per[key] = [float(f"{(hi - lo) / scale if scale else 0.0:.3g}"), float(f"{hi - lo:.3g}")]
            elif len({json.dumps(v) for v in vals}) > 1:
                per[key] = sorted({json.dumps(v) for v in vals})
        out[label] = per
    return out


def _csv_rows(path: Path) -> dict[tuple[str, str], dict]:
    """(scenario, controller) -> row of a ``benchmark.csv`` (numbers as floats)."""
    import pandas as pd

    df = pd.read_csv(path, keep_default_na=False, na_values=[""])
    return {(r["scenario"], r["controller"]): r for r in df.to_dict("records")}


def benchmark_ranges(folders: list[Path], tables: list[Path] = ()) -> dict[str, dict[str, list]]:
    """'scenario/controller' -> metric of its thresholds rows -> [min, max] (status: values seen),
    over the run folders of benchmark ``folders`` and the rows of ``benchmark.csv`` ``tables``."""
    rows = thresholds.load()
    csvs = [_csv_rows(Path(t)) for t in tables]
    out: dict[str, dict[str, list]] = {}
    for (scenario, controller), bounds in sorted(rows.items()):
        summaries = [t[(scenario, controller)] for t in csvs if (scenario, controller) in t]
        for folder in folders:
            path = Path(folder) / scenario / controller / "summary.json"
            if path.is_file():
                summaries.append(json.loads(path.read_text()))
        if not summaries:
            continue
        per: dict[str, list] = {}
        for metric in bounds:
            vals = [thresholds._thresholds._value(s, metric) for s in summaries]
            if metric == "status" or not all(_number(v) for v in vals):
                per[metric] = sorted({str(v) for v in vals})
            else:
                per[metric] = [min(vals), max(vals)]
        per["_runs"] = [len(summaries)]
        out[f"{scenario}/{controller}"] = per
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", action="append", required=True, metavar="NAME=REF.json,BENCH_DIR")
    parser.add_argument("--reference", default=str(Path(__file__).with_name("summary_reference.json")),
                        help="the committed reference file, counted as one more configuration")
    parser.add_argument("--csv", action="append", default=[], metavar="BENCHMARK_CSV",
                        help="a benchmark.csv of another machine (e.g. results/benchmark.csv), one more configuration")
    parser.add_argument("--write", action="store_true", help=f"record in {PATH.name}")
    args = parser.parse_args(argv)
    names, refs, benches = [], [Path(args.reference)], []
    for item in args.config:
        name, _, files = item.partition("=")
        ref, _, bench = files.partition(",")
        names.append(name)
        refs += [Path(ref)] if ref else []
        benches += [Path(bench)] if bench else []
    spread = reference_spread(refs)
    for label, per in spread.items():
        nums = sorted(((v[0], k, v[1]) for k, v in per.items() if _number(v[0])), reverse=True)[:3]
        other = [k for k, v in per.items() if not _number(v[0])]
        print(f"{label:30s} " + "; ".join(f"{k} rel {r:.2e} abs {a:.2e}" for r, k, a in nums)
              + (f"; differ: {', '.join(other)}" if other else ""))
    ranges = benchmark_ranges(benches, args.csv) if benches or args.csv else {}
    for pair, per in ranges.items():
        flips = {m: v for m, v in per.items() if m != "_runs" and not _number(v[0]) and len(v) > 1}
        if flips:
            print(f"{pair}: differs between configurations: {flips}")
    if args.write:
        PATH.write_text(json.dumps({
            "_header": "measured by `python -m tests.kernel_spread` (see its docstring): configurations "
                       + ", ".join(names) + " and the machines that made tests/summary_reference.json and the --csv tables",
            "configurations": names, "tables": args.csv, "reference": spread, "benchmark": ranges}, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
