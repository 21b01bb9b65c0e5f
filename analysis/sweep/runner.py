"""The driver of a sweep: skip finished work, hand the rest to the scheduler, record every outcome.

Resume is by content: a run whose ``runs/<id>.npz`` exists is done and never
runs again, an agent whose ``agents/<id>/agent.json`` exists is trained and
never trains again. A run that raises is recorded in ``runs/<id>.error.json``
and the others go on; within one invocation it is tried at most
``1 + retries`` times, and a later invocation tries it again (its attempt
count adds up in the error record). The order of trainings and runs is the
scheduler's (:mod:`analysis.sweep.scheduler`).

On Ctrl+C the driver stops submitting, cancels what is in flight and raises
:class:`SweepInterrupted`; every finished run and every returned training
stretch is already on disk, so a killed driver loses at most the work in flight.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from analysis.sweep.scheduler import Progress, Scheduler
from analysis.sweep.spec import RunSpec, agents_of
from analysis.sweep.store import SweepStore

#: results.csv is rewritten at most this often while the sweep runs (and always at the end)
CSV_EVERY_S = 2.0


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl+C: the message says what was kept and how to resume."""


@dataclass
class Outcome:
    done: int  #: finished in this invocation
    failed: int  #: gave up on in this invocation
    skipped: int  #: already finished before
    total: int
    wall_s: float
    trained: int = 0  #: agents whose training finished in this invocation
    agents: int = 0  #: agents the plan has
    train_steps: int = 0  #: training steps taken in this invocation (a resumed agent's from its checkpoint)


class Sweep:
    """One invocation over ``plan``: ``todo`` are the runs not finished yet, ``to_train`` the agents they
    need that are not trained yet."""

    def __init__(self, plan: list[RunSpec], store: SweepStore, backend, retries: int = 1) -> None:
        self.plan = plan
        self.store = store
        self.backend = backend
        self.retries = retries
        self.todo = [r for r in plan if not store.is_done(r.run_id)]
        self.agents = agents_of(plan)
        self.to_train = [a for a in agents_of(self.todo).values() if not store.agents.is_trained(a.agent_id)]

    @property
    def train_steps(self) -> int:
        """The training steps of :attr:`to_train` (a progress bar's total)."""
        return sum(a.steps for a in self.to_train)

    def run(self, progress: Progress | None = None) -> Outcome:
        """Execute ``todo`` (training what it needs first)."""
        t0 = time.perf_counter()
        store = self.store
        records = store.records()
        last_csv = [time.monotonic()]
        scheduler = Scheduler(store.agents, self.backend, store.manifest()["versions"], self.retries)

        def done(run: RunSpec, res: dict, tries: int) -> None:
            records.append(store.write_result(run, res, self._attempts(run) + tries + 1, self.backend.name))

        def failed(run: RunSpec, res: dict, tries: int) -> None:
            store.write_error(run, res, self._attempts(run) + tries + 1, self.backend.name)

        def tick() -> None:
            if time.monotonic() - last_csv[0] > CSV_EVERY_S:
                store.write_csv(records)
                last_csv[0] = time.monotonic()

        try:
            tally = scheduler.run(self.to_train, self.todo, run_task=lambda r, files: r.task(files), done=done,
                                  failed=failed, progress=progress, tick=tick)
        except KeyboardInterrupt:
            raise SweepInterrupted(self._interrupted()) from None
        store.write_csv(records)
        return Outcome(tally.done, tally.failed, len(self.plan) - len(self.todo), len(self.plan),
                       time.perf_counter() - t0, tally.trained, len(self.agents), tally.train_steps)

    def _interrupted(self) -> str:
        # from the files, not the in-memory list and counts: the interrupt may land between a run's
        # file being written and its record being appended, or its count
        store = self.store
        store.write_csv()
        kept = sum(store.is_done(r.run_id) for r in self.todo)
        agents = ""
        if self.to_train:
            states = [store.agents.state(a.agent_id) for a in self.to_train]
            agents = (f"; {sum(s == 'trained' for s in states)} of {len(self.to_train)} agents trained, "
                      f"{sum(s == 'training' for s in states)} part-trained (they go on from their last checkpoint)")
        return (f"interrupted: {kept} runs finished and kept, {len(self.todo) - kept} not run{agents}; "
                "rerun the same command to resume")

    def _attempts(self, run: RunSpec) -> int:
        """Attempts made by earlier invocations (from the error record, if any)."""
        err = self.store.error(run.run_id)
        return int(err.get("attempts", 0)) if err else 0


def open_sweep(
    spec_path: str,
    out: str,
    *,
    backend: str = "local",
    jobs: int = 1,
    address: str | None = None,
    force: bool = False,
    retries: int = 1,
) -> tuple[Sweep, list[str]]:
    """Validate the spec, open (or create) the store, start the backend; returns the sweep and notes.

    The backend starts last, so a bad spec or a refused store costs nothing.
    """
    from analysis.sweep.backends import make_backend
    from analysis.sweep.spec import expand, load_spec

    if address and backend != "ray":
        from desim_uav.errors import DesimError

        raise DesimError("--address needs --backend ray")
    spec = load_spec(spec_path)
    plan = expand(spec)
    store = SweepStore(out)
    notes = store.open(spec, plan, str(spec_path), force=force)
    return Sweep(plan, store, make_backend(backend, jobs, address), retries), notes
