"""The results store of one sweep: a folder the driver alone writes.

::

    DIR/manifest.json     the spec, its hash, the resolved base scenario, the run plan, versions
    DIR/runs/<id>.npz     one finished run: ``record`` (JSON: summary, labels, wall time)
                          and the per-slot series of :func:`desim_uav.metrics.series`
    DIR/runs/<id>.error.json   a run that raised: its traceback and attempt count
    DIR/agents/<id>/      the agent of a learned policy (``drl@P``): a ``desim-uav train`` run folder,
                          and ``agent.json`` once it is trained
    DIR/agents/<id>.error.json   a training that raised
    DIR/results.csv       one row per finished run, in plan order (no wall-clock fields)
    DIR/stale/<hash>/     runs and agents of an earlier spec that ``--force`` set aside

Every file is written to a temporary name and moved into place
(``os.replace``), so a killed driver leaves only whole files; a run is
*done* exactly when its ``.npz`` exists, an agent *trained* exactly when its
``agent.json`` does (an agent folder without it holds the last checkpoint a
training stretch returned, from which the next invocation goes on). The manifest is written first, so a
folder is a sweep from the moment it holds one; a folder that an interrupted
creation left without one (an empty ``runs/``, temporaries of the atomic
writer) is taken as empty, so rerunning the same command always resumes.
One driver writes a folder at a time.
"""

from __future__ import annotations

import csv
import io
import json
import math
import platform
import shutil
import time
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from analysis.sweep.agents import TO_DO, TRAINED, TRAINING, AgentStore, agent_entry, read_json
from analysis.sweep.spec import RunSpec, SweepSpec
from analysis.sweep.training import AgentSpec
from desim_uav import __version__
from desim_uav.atomic import atomic_path, atomic_write_text, is_temporary
from desim_uav.errors import DesimError
from desim_uav.metrics import SUMMARY_METRICS
from desim_uav.recorder import atomic_savez

#: versions that must match between the manifest, the driver and every worker
#: (Ray itself refuses a worker with another Python minor version)
PINNED = ("desim_uav", "numpy", "scipy", "simpy", "networkx", "torch")
LIBRARIES = ("numpy", "scipy", "simpy", "torch", "networkx", "matplotlib", "rich", "ray")
LABEL_COLUMNS = ("run_id", "policy", "predictor", "seed", "slots", "train_seed", "agent_id")


def _json(obj: Any) -> str:
    return json.dumps(_finite(obj), indent=1, sort_keys=True)


def _finite(obj: Any) -> Any:
    """JSON-safe: non-finite floats become null, numpy scalars plain Python."""
    if isinstance(obj, dict):
        return {str(k): _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if hasattr(obj, "item"):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def versions() -> dict[str, str | None]:
    """The package, Python and library versions (read from metadata: nothing is imported)."""
    out: dict[str, str | None] = {"desim_uav": __version__, "python": platform.python_version()}
    for lib in LIBRARIES:
        try:
            out[lib] = metadata.version(lib)
        except metadata.PackageNotFoundError:
            out[lib] = None
    return out


def cell(value: Any) -> str:
    """A csv cell: lists as compact JSON, floats as their shortest repr, None empty."""
    if value is None:
        return ""
    if isinstance(value, (list, tuple)):
        return json.dumps(value, separators=(",", ":"))
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


@dataclass
class Status:
    done: list[dict[str, Any]]  #: plan entries
    failed: list[tuple[dict[str, Any], dict[str, Any]]]  #: (plan entry, error record)
    pending: list[dict[str, Any]]
    agents: dict[str, list[dict[str, Any]]] | None = None  #: state -> the agents' entries (with a learned policy)

    @property
    def total(self) -> int:
        return len(self.done) + len(self.failed) + len(self.pending)


class SweepStore:
    """The folder of one sweep; see the module docstring for its layout."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.runs = self.root / "runs"
        self.manifest_path = self.root / "manifest.json"
        self.csv_path = self.root / "results.csv"
        self.agents = AgentStore(self.root / "agents")
        self._manifest: dict[str, Any] | None = None

    # -- manifest -----------------------------------------------------------------
    def manifest(self) -> dict[str, Any]:
        """The manifest (read once, then cached)."""
        if self._manifest is not None:
            return self._manifest
        if not self.manifest_path.exists():
            raise DesimError(f"{str(self.root)!r} is not a sweep folder (no manifest.json); give the --out of a sweep")
        try:
            self._manifest = json.loads(self.manifest_path.read_text(encoding="utf-8"))
            return self._manifest
        except (json.JSONDecodeError, UnicodeDecodeError):
            raise DesimError(f"{self.manifest_path}: not valid JSON; restore it or start a new --out folder") from None

    def open(self, spec: SweepSpec, plan: list[RunSpec], spec_path: str, force: bool = False) -> list[str]:
        """Create or reopen the store for ``spec``; returns notes for the user.

        A folder holding another spec's results is refused unless ``force``; then
        finished runs whose id is still in the new plan are kept (an id is a hash
        of the run's content, so they are the same runs) and the others are moved
        to ``stale/<old hash>/``. So is a folder started under other
        :data:`PINNED` versions (with ``force`` its runs are kept).
        """
        notes: list[str] = []
        if self.manifest_path.exists():
            old = self.manifest()
            if old.get("spec_hash") != spec.hash:
                if not force:
                    raise DesimError(
                        f"{str(self.root)!r} holds results of a different spec (hash {str(old.get('spec_hash'))[:12]}, "
                        f"this spec {spec.hash[:12]}); use a new --out folder, or --force to keep the runs both "
                        "specs share and set the others aside"
                    )
                notes.append(self._set_aside(old, {r.run_id for r in plan}, set(_agents(plan))))
            else:
                now = versions()
                diff = [f"{k} {old['versions'].get(k)} -> {now.get(k)}" for k in PINNED
                        if old.get("versions", {}).get(k) != now.get(k)]
                if diff and not force:
                    raise DesimError(
                        f"{str(self.root)!r} was started with other versions ({', '.join(diff)}); install "
                        "the manifest's versions, or --force to keep its runs and go on with these"
                    )
                if diff:
                    notes.append(f"versions changed (--force): {', '.join(diff)}; earlier runs kept")
        elif not self._is_unstarted():
            raise DesimError(f"{str(self.root)!r} is not empty and holds no sweep; give a new or empty --out folder")
        created = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        if self.manifest_path.exists():
            created = self.manifest().get("created", created)
        manifest = {
            "spec": spec.data,
            "spec_path": spec_path,
            "spec_hash": spec.hash,
            "scenario_toml": spec.scenario_toml,
            "vary_keys": list(spec.vary_keys),
            "versions": versions(),
            "created": created,
            "plan": [_plan_entry(r) for r in plan],
        }
        agents = _agents(plan)
        if agents:
            manifest["agents"] = [agent_entry(a) for a in agents.values()]
        try:
            atomic_write_text(self.manifest_path, _json(manifest) + "\n")
            self.runs.mkdir(exist_ok=True)
        except OSError as exc:
            raise DesimError(f"cannot write to {str(self.root)!r}: {exc.strerror}; choose a writable --out") from None
        self._manifest = json.loads(_json(manifest))
        self._remove_temporaries()
        return notes

    def _is_unstarted(self) -> bool:
        """No manifest, and nothing but what an interrupted creation leaves: an empty ``runs/``,
        temporaries of the atomic writer (in the folder or in ``runs/``)."""
        if not self.root.exists():
            return True
        if not self.root.is_dir():
            raise DesimError(f"{str(self.root)!r} is a file; give a new or empty folder as --out")
        for f in self.root.iterdir():
            if f == self.runs and f.is_dir():
                if not all(is_temporary(g.name) for g in f.iterdir()):
                    return False
            elif not is_temporary(f.name):
                return False
        return True

    def _remove_temporaries(self) -> None:
        """Temporaries of the atomic writer that a killed driver left (only a live writer holds
        one otherwise, and one driver writes a folder at a time)."""
        folders = [self.root, self.runs, *self.agents.folders()]
        for folder in folders:
            for f in folder.iterdir():
                if f.is_file() and is_temporary(f.name):
                    f.unlink(missing_ok=True)

    def _set_aside(self, old: dict[str, Any], keep: set[str], keep_agents: set[str] | None = None) -> str:
        dest = self.root / "stale" / str(old.get("spec_hash", "unknown"))[:12]
        moved = 0
        for f in sorted(self.runs.glob("*")) if self.runs.exists() else []:
            rid = f.name.split(".")[0]
            if rid and rid not in keep:
                (dest / "runs").mkdir(parents=True, exist_ok=True)
                shutil.move(str(f), dest / "runs" / f.name)
                moved += 1
        keep_agents = set(keep_agents or ())
        for f in sorted(self.agents.root.iterdir()) if self.agents.root.exists() else []:
            if f.name.split(".")[0] not in keep_agents:
                (dest / "agents").mkdir(parents=True, exist_ok=True)
                shutil.move(str(f), dest / "agents" / f.name)
                moved += 1
        with atomic_path(dest / "manifest.json") as tmp:
            shutil.copy2(self.manifest_path, tmp)
        kept = sum(1 for f in self.runs.glob("*.npz"))
        agents = f" and {sum(self.agents.is_trained(a) for a in keep_agents)} trained agents" if keep_agents else ""
        return (f"spec changed (--force): kept {kept} finished runs{agents} the new spec shares, "
                f"moved {moved} files to {dest}")

    # -- runs -----------------------------------------------------------------------
    def run_path(self, rid: str) -> Path:
        return self.runs / f"{rid}.npz"

    def error_path(self, rid: str) -> Path:
        return self.runs / f"{rid}.error.json"

    def is_done(self, rid: str) -> bool:
        return self.run_path(rid).exists()

    def write_result(self, run: RunSpec, result: dict[str, Any], attempts: int, backend: str) -> dict[str, Any]:
        """Write the run's file; returns its record (as :meth:`record` reads it back)."""
        record = {
            **_plan_entry(run),
            "summary": result["summary"],
            "wall_s": result["wall_s"],
            "host": result["host"],
            "attempts": attempts,
            "backend": backend,
        }
        arrays = {f"series_{k}": np.asarray(v) for k, v in result["series"].items()}
        arrays["record"] = np.array(_json(record))
        atomic_savez(self.run_path(run.run_id), arrays)
        self.error_path(run.run_id).unlink(missing_ok=True)
        return json.loads(arrays["record"].item())

    def write_error(self, run: RunSpec, result: dict[str, Any], attempts: int, backend: str) -> None:
        lines = [ln for ln in str(result["error"]).splitlines() if ln.strip()]
        record = {
            **_plan_entry(run),
            "message": result.get("message") or (lines[-1].strip() if lines else "unknown error"),
            "error": result["error"],
            "attempts": attempts,
            "host": result.get("host"),
            "backend": backend,
        }
        atomic_write_text(self.error_path(run.run_id), _json(record) + "\n")

    def error(self, rid: str) -> dict[str, Any] | None:
        return read_json(self.error_path(rid))

    def record(self, rid: str) -> dict[str, Any] | None:
        """A finished run's record (labels and summary), or None if it is not done or unreadable."""
        try:
            with np.load(self.run_path(rid), allow_pickle=False) as z:
                return json.loads(str(z["record"]))
        except (OSError, KeyError, ValueError):
            return None

    def series(self, rid: str) -> dict[str, np.ndarray]:
        with np.load(self.run_path(rid), allow_pickle=False) as z:
            return {k[len("series_"):]: z[k] for k in z.files if k.startswith("series_")}

    # -- reading it back ---------------------------------------------------------------
    def status(self) -> Status:
        st = Status([], [], [])
        man = self.manifest()
        if man.get("agents"):
            st.agents = {TRAINED: [], TRAINING: [], TO_DO: []}
            for entry in man["agents"]:
                st.agents[self.agents.state(entry["agent_id"])].append(entry)
        for entry in self.manifest()["plan"]:
            rid = entry["run_id"]
            if self.is_done(rid):
                st.done.append(entry)
            elif (err := self.error(rid)) is not None:
                st.failed.append((entry, err))
            else:
                st.pending.append(entry)
        return st

    def records(self) -> list[dict[str, Any]]:
        """The records of every finished run, in plan order, labelled by the current plan.

        A run kept across a ``--force`` spec change keeps its summary but takes the
        new plan's labels (e.g. a newly varied key whose value is the old default).
        """
        out = []
        for entry in self.manifest()["plan"]:
            rec = self.record(entry["run_id"]) if self.is_done(entry["run_id"]) else None
            if rec is not None:
                out.append({**rec, **entry})
        return out

    def write_csv(self, records: list[dict[str, Any]] | None = None) -> Path:
        """Rewrite results.csv from ``records`` (default: every finished run), in plan order."""
        man = self.manifest()
        keys = man["vary_keys"]
        if records is None:
            records = self.records()
        order = {e["run_id"]: i for i, e in enumerate(man["plan"])}
        records = sorted((r for r in records if r["run_id"] in order), key=lambda r: order[r["run_id"]])
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow([*LABEL_COLUMNS, *keys, *SUMMARY_METRICS])
        for r in records:
            s = r["summary"]
            labels = [r["run_id"], r["policy"], s.get("predictor"), r["seed"], r["slots"], r.get("train_seed"),
                      r.get("agent_id")]
            w.writerow([cell(v) for v in (*labels, *(r["vary"][k] for k in keys), *(s[m] for m in SUMMARY_METRICS))])
        atomic_write_text(self.csv_path, buf.getvalue())
        return self.csv_path


def _plan_entry(run: RunSpec) -> dict[str, Any]:
    return {
        "run_id": run.run_id,
        "policy": run.policy,
        "seed": run.seed,
        "slots": run.slots,
        "warmup": run.warmup,
        "vary": dict(run.vary),
        "train_seed": run.train_seed,
        "agent_id": run.agent_id,
    }


def _agents(plan: list[RunSpec]) -> dict[str, AgentSpec]:
    from analysis.sweep.spec import agents_of

    return agents_of(plan)

