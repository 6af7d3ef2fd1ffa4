"""Claims: two sweeps on one folder never run the same run twice.

Before a sweep runs a run it claims the run's key: it creates ``<sweep folder>/.wbc-claims/<run_id>``
with ``O_EXCL``, an owner record (:mod:`wbc.results.owner`) heartbeated while the claim is held.
A run whose claim another live sweep holds is left to that sweep; a claim whose owner is gone
(the same liveness rule as the clean-up of temporary names: pid and start time on this machine
and PID namespace, else a heartbeat older than ``STALE_AGE``) is taken over. A claim is released
once its run is journaled (or the sweep stops).
"""

from __future__ import annotations

from pathlib import Path

from wbc.results import owner

FOLDER = ".wbc-claims"


class Claims:
    def __init__(self, sweep_folder: Path):
        self.folder = Path(sweep_folder) / FOLDER
        self.held: dict[str, Path] = {}

    def claim(self, run_id: str) -> bool:
        """Take the claim of ``run_id``; False if another live sweep holds it."""
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / run_id
        for _ in range(2):
            try:
                owner.create_record(path, run_id=run_id)
            except FileExistsError:
                if not owner.is_stale(path):
                    return False
                path.unlink(missing_ok=True)        # its sweep is gone: take it over
                continue
            owner.hold(path)
            self.held[run_id] = path
            return True
        return False

    def release(self, run_id: str) -> None:
        path = self.held.pop(run_id, None)
        if path is not None:
            owner.unhold(path)
            path.unlink(missing_ok=True)

    def release_all(self) -> None:
        for run_id in list(self.held):
            self.release(run_id)
