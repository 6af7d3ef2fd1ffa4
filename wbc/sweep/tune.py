"""``wbc tune``: one controller's settings and task gains tuned on a scenario by Optuna, its trials
run as sweep runs (same executors, same run keys, same journal: a run already made is not made
again), the study in Optuna storage (a journal file in the output folder by default).

Determinism: trials are asked, run and told in batches of ``spec.batch`` (batch k: trials kB to
kB + B − 1); every trial of a batch is asked before any of its runs starts, every run finishes
before any trial is told, and they are told in trial order, so the executor's completion order
never reaches the sampler. Trial n is asked by a sampler seeded from (seed, n), so it depends only
on the study's trials before it. On resume, a batch the killed study left is completed first: its
missing trials are asked (as they would have been), then its trials not told are run from the
runs already journaled, so only the missing runs execute and the study goes on as one run
straight through.

Outputs of ``OUT/tune/<tune name>/<controller>/``: ``study.journal`` (Optuna's), ``rows.jsonl`` and
``table.{parquet,csv}`` (one row per run), ``trials.csv``, ``tune.json`` (best parameters, tuning
and held-out scores, importances, throughput) and ``tuned.toml`` (the overlay in the ``--set``
format that ``--tuned`` applies).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wbc.errors import WbcError
from wbc.results.outputs import check_slug, confine, write_text
from wbc.sweep import objective as obj
from wbc.sweep.run import RunSpec, SweepSpec, run_spec, run_sweep
from wbc.sweep.tunefile import Parameter, TuneSpec, Variant, assignments, check_disjoint, parameters, resolve

UNTUNED = -1                  # the trial column of the untuned runs
OVERLAY = "tuned.toml"


def _optuna():
    try:
        import optuna
    except ImportError:
        raise WbcError("wbc tune needs Optuna: pip install 'wbc[tune]'") from None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna


def study_folder(out: Path | str, spec: TuneSpec, controller: str) -> Path:
    return confine(Path(out), "tune", spec.name, check_slug(controller, "--controller", "controller"))


def _seed(seed: int, trial_number: int) -> int:
    import numpy as np

    return int(np.random.SeedSequence([seed, trial_number]).generate_state(1)[0])


def sampler(spec: TuneSpec, seed: int, trial_number: int):
    """Seeded TPE (one objective) or NSGA-II (pareto) that asks trial ``trial_number``."""
    optuna = _optuna()
    s = _seed(seed, trial_number)
    if spec.objective == "pareto":
        return optuna.samplers.NSGAIISampler(seed=s, population_size=max(spec.batch, 2))
    return optuna.samplers.TPESampler(seed=s, constant_liar=True)


def storage_of(url: str | None, folder: Path):
    """Optuna storage: an RDB URL as given (``postgresql://...``, ``sqlite:///...``), else the
    journal file ``folder/study.journal``."""
    optuna = _optuna()
    if url:
        try:
            return optuna.storages.RDBStorage(url)
        except Exception as exc:  # noqa: BLE001 - a bad URL or an unreachable database: one line
            text = str(exc).strip().splitlines()
            raise WbcError(f"--storage {url}: {type(exc).__name__}: {text[0] if text else ''}") from None
    from optuna.storages.journal import JournalFileBackend

    folder.mkdir(parents=True, exist_ok=True)
    return optuna.storages.JournalStorage(JournalFileBackend(str(folder / "study.journal")))


def suggest(trial, p: Parameter):
    s = p.space
    if s.kind == "choice":
        return trial.suggest_categorical(p.name, list(s.choices))
    if s.kind == "integer":
        return trial.suggest_int(p.name, int(s.low), int(s.high))
    return trial.suggest_float(p.name, s.low, s.high, log=s.kind == "log")


@dataclass
class Throughput:
    runs: int = 0
    elapsed_s: float = 0.0        # wall time of the batches (client view)
    busy_s: float = 0.0           # Σ run wall times (worker view)
    slots: int = 1

    @property
    def overhead(self) -> float:
        """Fraction of worker time not spent in runs (scheduling, start-up, waiting for a batch's last run)."""
        return max(1.0 - self.busy_s / (self.elapsed_s * self.slots), 0.0) if self.elapsed_s else 0.0


@dataclass
class TuneOutcome:
    folder: Path
    study: Any
    params: list[Parameter]
    best: dict                    # number, values, params, overrides
    held_out: dict                # variant names, untuned and tuned scores
    ran: int                      # runs executed now
    told: int                     # trials told now
    throughput: Throughput = field(default_factory=Throughput)


class Tuner:
    """One study: ``spec`` × ``controller`` into ``out/tune/<spec.name>/<controller>/``."""

    def __init__(self, spec: TuneSpec, controller: str, out: Path | str = "runs", executor=None, *,
                 storage: str | None = None, on_trial: Callable[[int, tuple, float], None] | None = None,
                 on_start: Callable[[int, float], None] | None = None):
        from wbc.sweep.executors import LocalPool

        self.spec, self.controller = spec, controller
        self.hashes = check_disjoint(spec)                          # every variant validated, held-out disjoint
        self.sc0 = resolve(spec, spec.variants[0])[2]
        self.params = parameters(controller, spec, self.sc0)        # spaces checked against their ranges
        self.folder = study_folder(out, spec, controller)
        self.executor = executor or LocalPool()
        self.storage_url = storage
        self.on_trial, self.on_start = on_trial, on_start
        self.runs: list[RunSpec] = []
        self.by_key: dict[tuple, RunSpec] = {}
        self.sweep = SweepSpec(name=controller, description=f"wbc tune {spec.name} x {controller}",
                               source=spec.source, scenarios=(spec.scenario,), controllers=(controller,),
                               robots=(), seeds=(), fixed=spec.fixed, grid={}, cases=({},))
        self.throughput = Throughput(slots=getattr(self.executor, "slots", 1) or 1)
        self.ran = 0

    # -- runs ------------------------------------------------------------------------------------
    @property
    def study_name(self) -> str:
        """Keyed by what decides the trials' values: variants, spaces, objective, seed."""
        import hashlib

        key = {"variants": [self.hashes[v.name] for v in self.spec.variants], "objective": self.spec.objective,
               "seed": self.spec.seed, "batch": self.spec.batch,
               "space": [(p.name, p.space.describe(), p.keys) for p in self.params]}
        return f"{self.spec.name}-{self.controller}-" + hashlib.sha256(json.dumps(key).encode()).hexdigest()[:8]

    def run_of(self, trial: int, variant: Variant, values: dict[str, Any]) -> RunSpec:
        ov = assignments(self.params, values)
        key = (variant.name, json.dumps(ov, sort_keys=True))
        if key not in self.by_key:
            resolved, source, sc = resolve(self.spec, variant, ov)
            cols = {"scenario": sc.name, "robot": sc.robot.name, "trial": trial, "variant": variant.name,
                    "overrides": json.dumps({**self.spec.fixed, **variant.overrides, **ov}, sort_keys=True)}
            self.by_key[key] = run_spec(len(self.runs), sc, self.controller, resolved, source, cols)
            self.runs.append(self.by_key[key])
        return self.by_key[key]

    def execute(self, wanted: list[RunSpec]) -> dict[str, dict]:
        """Run what the journal lacks of ``wanted`` (all runs so far are the table's rows); run_id -> row."""
        from wbc.sweep.table import SweepTable

        table = SweepTable(self.folder)
        done = table.finished()
        if any(r.run_id not in done for r in wanted):
            t0 = time.perf_counter()
            outcome = run_sweep(self.sweep, self.folder.parent, self.executor, runs=self.runs)
            self.throughput.elapsed_s += time.perf_counter() - t0
            self.ran += len(outcome.ran)
            self.throughput.runs += len(outcome.ran)
            done = table.finished()
            self.throughput.busy_s += sum(float(done[k].get("wall_s") or 0.0) for k in outcome.ran if k in done)
        missing = [r.run_id for r in wanted if r.run_id not in done]
        if missing:
            raise WbcError(f"{self.folder}: {len(missing)} runs did not finish (another tune on this folder "
                           "holds them, or their workers were lost); rerun to resume")
        return done

    # -- the study -------------------------------------------------------------------------------
    def run(self, trials: int | None = None) -> TuneOutcome:
        optuna = _optuna()
        from optuna.trial import TrialState

        spec = self.spec
        n_trials = trials or spec.trials
        directions = ["minimize", "minimize"] if spec.objective == "pareto" else ["minimize"]
        study = optuna.create_study(storage=storage_of(self.storage_url, self.folder), study_name=self.study_name,
                                    directions=directions, load_if_exists=True,
                                    sampler=sampler(spec, spec.seed, 0))
        every = (*spec.variants, *spec.held_out)
        base = [self.run_of(UNTUNED, v, {}) for v in every]
        rows = self.execute(base)
        norms = obj.normalisers([rows[r.run_id] for r in base])
        self.norms = dict(zip((v.name for v in every), norms))
        # the untuned settings' own score: 1 per variant where they do not fail, the penalty where they do
        self.untuned = list(obj.score([rows[r.run_id] for r in base[:len(spec.variants)]],
                                      [self.norms[v.name] for v in spec.variants], spec.objective))
        told = 0
        names = {p.name for p in self.params}
        if self.on_start is not None:
            self.on_start(sum(t.state == TrialState.COMPLETE for t in study.get_trials(deepcopy=False)),
                          self.best_value(study))
        while True:
            trials_now = study.get_trials(deepcopy=False)
            for t in trials_now:            # killed while its parameters were drawn: nothing to run
                if t.state == TrialState.RUNNING and set(t.params) != names:
                    study.tell(t.number, state=TrialState.FAIL)
            trials_now = study.get_trials(deepcopy=False)
            running = [t.number for t in trials_now if t.state == TrialState.RUNNING]
            complete = sum(t.state == TrialState.COMPLETE for t in trials_now)
            # the batch: the one a killed study left (its first trial's), else the next one
            start = (min(running) // spec.batch) * spec.batch if running else len(trials_now)
            if not running and complete >= n_trials:
                break
            before = sum(t.state == TrialState.COMPLETE and t.number < start for t in trials_now)
            while len(study.get_trials(deepcopy=False)) < start + min(spec.batch, n_trials - before):
                study.sampler = sampler(spec, spec.seed, len(study.get_trials(deepcopy=False)))
                t = study.ask()             # the trials of a batch are all asked before any runs
                for p in self.params:
                    suggest(t, p)
            pending = [(t.number, dict(t.params)) for t in study.get_trials(deepcopy=False)
                       if t.state == TrialState.RUNNING]
            runs = {(n, v.name): self.run_of(n, v, values) for n, values in pending for v in spec.variants}
            rows = self.execute(list(runs.values()))
            for n, _ in sorted(pending):                # told in trial order, whatever finished first
                values = obj.score([rows[runs[(n, v.name)].run_id] for v in spec.variants],
                                   [self.norms[v.name] for v in spec.variants], spec.objective)
                study.tell(n, list(values))
                told += 1
                if self.on_trial is not None:
                    self.on_trial(n, values, self.best_value(study))
        best = self.best(study)
        held = self.held_out(best)
        outcome = TuneOutcome(self.folder, study, self.params, best, held, self.ran, told, self.throughput)
        self.write(outcome)
        return outcome

    def best_value(self, study) -> float:
        from optuna.trial import TrialState

        done = [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.COMPLETE]
        if not done:
            return math.nan
        return min(sum(t.values) / len(t.values) for t in done)

    def best(self, study) -> dict:
        """The best trial: the lowest J; in pareto mode the front trial of the lowest mean of its
        two objectives (equal weights). Untuned (no overrides) if no trial beats the untuned
        settings' own score (1, or more where they fail on a variant)."""
        from optuna.trial import TrialState

        done = [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.COMPLETE]
        front = study.best_trials if self.spec.objective == "pareto" else done
        pick = min(front, key=lambda t: (sum(t.values) / len(t.values), t.number), default=None)
        front_numbers = sorted(t.number for t in study.best_trials) if self.spec.objective == "pareto" else []
        if pick is None or sum(pick.values) / len(pick.values) >= sum(self.untuned) / len(self.untuned):
            return {"number": None, "values": list(self.untuned), "params": {},
                    "overrides": {}, "front": front_numbers}
        return {"number": pick.number, "values": list(pick.values), "params": dict(pick.params),
                "overrides": assignments(self.params, pick.params), "front": front_numbers}

    def held_out(self, best: dict) -> dict:
        """The best trial and the untuned controller scored on the held-out variants."""
        spec = self.spec
        if not spec.held_out:
            return {"variants": [], "untuned": None, "tuned": None}
        runs = [self.run_of(best["number"] if best["number"] is not None else UNTUNED, v, best["params"])
                for v in spec.held_out]
        base = [self.run_of(UNTUNED, v, {}) for v in spec.held_out]
        rows = self.execute(runs + base)
        norms = [self.norms[v.name] for v in spec.held_out]
        return {"variants": [v.name for v in spec.held_out],
                "untuned": list(obj.score([rows[r.run_id] for r in base], norms, spec.objective)),
                "tuned": list(obj.score([rows[r.run_id] for r in runs], norms, spec.objective))}

    # -- outputs ---------------------------------------------------------------------------------
    def write(self, o: TuneOutcome) -> None:
        from optuna.trial import TrialState

        import pandas as pd

        trials = [t for t in o.study.get_trials(deepcopy=False) if t.state == TrialState.COMPLETE]
        labels = ["tracking", "effort"] if self.spec.objective == "pareto" else ["score"]
        df = pd.DataFrame([{"trial": t.number, **dict(zip(labels, t.values)), **t.params} for t in trials])
        write_text(self.folder / "trials.csv", df.to_csv(index=False))
        tp = o.throughput
        summary = {"scenario": self.sc0.name, "tune_file": self.spec.source, "controller": self.controller,
                   "objective": self.spec.objective, "labels": labels, "seed": self.spec.seed,
                   "batch": self.spec.batch, "study": self.study_name, "trials": len(trials),
                   "variants": [v.name for v in self.spec.variants],
                   "space": {p.name: p.space.describe() for p in self.params},
                   "untuned": {p.name: p.default for p in self.params},
                   "untuned_score": self.untuned, "best": o.best, "held_out": o.held_out, "importances": importances(o.study, self.spec),
                   "throughput": {"runs": tp.runs, "elapsed_s": tp.elapsed_s, "busy_s": tp.busy_s,
                                  "slots": tp.slots, "overhead": tp.overhead,
                                  "executor": getattr(self.executor, "label", "")}}
        write_text(self.folder / "tune.json", json.dumps(summary, indent=2, default=str) + "\n")
        write_text(self.folder / OVERLAY, overlay_text(o.best["overrides"], self, o))


def importances(study, spec: TuneSpec) -> dict[str, float]:
    """Parameter importances (Optuna's PED-ANOVA: deterministic, no scikit-learn) of the score, or
    of tracking (pareto); {} when there are too few trials."""
    import warnings

    optuna = _optuna()
    try:
        ev = optuna.importance.PedAnovaImportanceEvaluator()
        target = (lambda t: t.values[0]) if spec.objective == "pareto" else None
        with warnings.catch_warnings():         # "importances to achieve low target values": that is the aim
            warnings.simplefilter("ignore", UserWarning)
            found = optuna.importance.get_param_importances(study, evaluator=ev, target=target)
        return {k: float(v) for k, v in found.items()}
    except (ValueError, RuntimeError, ZeroDivisionError):
        return {}


def overlay_text(overrides: dict[str, Any], tuner: Tuner, o: TuneOutcome) -> str:
    """The tuned overlay: ``"key.path" = value`` lines, the ``--set`` format, with a header."""
    values = o.best["values"]
    held = o.held_out.get("tuned")
    lines = [f"# wbc tune: {tuner.spec.name} x {tuner.controller} ({tuner.spec.objective}), "
             f"{len([t for t in o.study.get_trials(deepcopy=False) if t.values])} trials, seed {tuner.spec.seed}",
             f"# tuning score {', '.join(f'{v:.4g}' for v in values)} (untuned "
             f"{', '.join(f'{v:.4g}' for v in tuner.untuned)})"
             + (f"; held-out {', '.join(f'{v:.4g}' for v in held)} (untuned "
                f"{', '.join(f'{v:.4g}' for v in o.held_out['untuned'])})" if held else ""),
             "# no trial beat the untuned settings: nothing to change" if not overrides else
             f"# best trial {o.best['number']}"]
    for k, v in overrides.items():
        lines.append(f"{json.dumps(k)} = {toml_value(v)}")
    return "\n".join(lines) + "\n"


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    return json.dumps(v)


# -- reading overlays back (``--tuned DIR``) ----------------------------------------------------
def read_overlay(path: Path, controller: str) -> dict[str, Any]:
    """The ``--set`` overrides of a tuned overlay; each key must lie in ``controllers.<controller>.``."""
    from wbc.errors import ConfigError
    from wbc.textfile import load_toml

    raw = load_toml(path, ConfigError, str(path))
    prefix = f"controllers.{controller}."
    for k, v in raw.items():
        if not k.startswith(prefix) or isinstance(v, (dict, list)):
            raise ConfigError(str(path), k, f"a dotted key of {prefix}* with a value (a tuned overlay)", v)
    return dict(raw)


def overlay_path(tuned: Path, scenario: str, controller: str) -> Path | None:
    """``DIR/<scenario>/<controller>/tuned.toml`` (what ``wbc tune`` writes under ``OUT/tune``) or
    ``DIR/<scenario>/<controller>.toml`` (curated, ``results/tuned/``), if either exists."""
    for p in (tuned / scenario / controller / OVERLAY, tuned / scenario / f"{controller}.toml"):
        if p.is_file():
            return p
    return None


def tuned_overrides(tuned: Path | None, scenario: str, controllers) -> dict[str, Any]:
    """The overlays of ``controllers`` on ``scenario`` found in ``tuned`` (none: {})."""
    if tuned is None:
        return {}
    if not Path(tuned).is_dir():
        raise WbcError(f"--tuned {tuned}: not a folder of tuned overlays")
    out: dict[str, Any] = {}
    for c in controllers:
        p = overlay_path(Path(tuned), Path(str(scenario)).stem, c)
        if p is not None:
            out.update(read_overlay(p, c))
    return out

