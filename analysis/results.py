"""A sweep folder as a pandas DataFrame: ``from analysis import load_results``.

pandas is an optional extra (``pip install -e .[pandas]``); nothing else in the
package needs it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from desim_uav.errors import DesimError


def load_results(folder: str | Path, per_slot: bool = False) -> Any:
    """The finished runs of sweep ``folder`` as a :class:`pandas.DataFrame`.

    ``per_slot=False``: one row per run with ``results.csv``'s columns (the run
    labels, each varied key, the summary metrics; docs/FORMATS.md).
    ``per_slot=True``: the long format, one row per run and slot: the labels
    and varied keys, ``slot`` (0 after the warm-up cut) and the per-slot series
    of :func:`desim_uav.metrics.series`.
    """
    try:
        import pandas as pd
    except ImportError:
        raise DesimError("load_results needs pandas; install it with `pip install pandas` "
                         "(or `pip install -e .[pandas]`)") from None
    from analysis.sweep.store import SweepStore

    root = Path(folder)
    store = SweepStore(root)
    if not (root / "manifest.json").exists():
        raise DesimError(f"{root}: not a sweep folder (no manifest.json); give the --out folder of a sweep")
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
