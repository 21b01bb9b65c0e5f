"""A sweep folder, or a ``compare`` folder, as a pandas DataFrame: ``from analysis import load_results``.

pandas is an optional extra (``pip install -e .[pandas]``); nothing else in the
package needs it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from desim_uav.errors import DesimError


def load_results(folder: str | Path, per_slot: bool = False, plain_names: bool = False) -> Any:
    """The finished runs of a sweep or ``compare`` ``folder`` as a :class:`pandas.DataFrame`.

    ``per_slot=False``: one row per run; a sweep's with ``results.csv``'s columns (the run labels, each varied
    key, the summary metrics; docs/FORMATS.md), a ``compare`` folder's with ``policy``, ``predictor``,
    ``scenario``, ``slots``, ``seed`` (the replication's) and the summary metrics, from ``compare.json``.
    ``per_slot=True`` (sweeps only): the long format, one row per run and slot: the labels
    and varied keys, ``slot`` (0 after the warm-up cut) and the per-slot series
    of :func:`desim_uav.metrics.series`.
    ``plain_names=True``: the varied keys' dots become underscores (``uav.count`` -> ``uav_count``), so
    ``df.query("uav_count == 2")`` needs no backticks.
    """
    try:
        import pandas as pd
    except ImportError:
        raise DesimError("load_results needs pandas; install it with `pip install pandas` "
                         "(or `pip install -e .[pandas]`)") from None
    table = _load(pd, Path(folder), per_slot)
    return table.rename(columns=lambda c: c.replace(".", "_")) if plain_names else table


def _load(pd, root: Path, per_slot: bool):
    from analysis.sweep.store import SweepStore

    if (root / "compare.json").is_file() and not (root / "manifest.json").exists():
        if per_slot:
            raise DesimError(f"{root}: a compare folder keeps no per-slot series; use per_slot=False, or run the "
                             "policies as a sweep (desim-uav sweep) to keep them")
        return _compare_table(pd, root / "compare.json")
    store = SweepStore(root)
    if not (root / "manifest.json").exists():
        raise DesimError(f"{root}: not a sweep or compare folder (no manifest.json or compare.json); give the "
                         "--out folder of a sweep or of compare")
    if not store.csv_path.exists():
        store.write_csv()
    table = pd.read_csv(store.csv_path, keep_default_na=False, na_values=[""])
    if not per_slot:
        return table
    from desim_uav.metrics import SUMMARY_METRICS

    labels = [c for c in table.columns if c not in SUMMARY_METRICS]  # what names a run, not what it measured
    frames = []
    for row in table.to_dict("records"):
        series = store.series(row["run_id"])
        n = len(next(iter(series.values())))
        frames.append(pd.DataFrame({**{k: row[k] for k in labels}, "slot": range(n), **series}))
    if not frames:
        return pd.DataFrame(columns=[*labels, "slot"])
    return pd.concat(frames, ignore_index=True)


def _compare_table(pd, path: Path):
    """One row per policy and replication of ``compare.json`` (docs/FORMATS.md)."""
    import json

    try:
        results = json.loads(path.read_text(encoding="utf-8"))
        rows = [{"policy": r["policy"], "predictor": r.get("predictor"), "scenario": r.get("scenario"),
                 "slots": r.get("slots"), **rep}
                for r in results
                for rep in (r.get("replications") or [{k: v for k, v in r.items() if not isinstance(v, (dict, list))}])]
    except (ValueError, KeyError, TypeError, AttributeError):
        raise DesimError(f"{path}: not the compare.json that `desim-uav compare` writes") from None
    return pd.DataFrame(rows)
