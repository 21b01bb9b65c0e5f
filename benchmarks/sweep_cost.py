"""What a sweep run costs, per backend: ``python benchmarks/sweep_cost.py [--seeds 10] [--slots 5000]``.

Runs the same study (``paper``, random and greedy, ``--seeds`` seeds,
``--slots`` slots) into fresh folders with the in-process backend, a local
pool of 2 workers and a local Ray instance of 2 CPUs, and prints for each:
the wall time, wall seconds per run, the mean compute time per run measured
inside the worker, and the per-run overhead (wall x workers / runs - compute).
Ray's start and stop are timed apart. No number here is asserted anywhere.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from analysis.sweep import SweepStore, open_sweep


def measure(spec: str, out: Path, backend: str, jobs: int) -> dict:
    t0 = time.perf_counter()
    sw, _ = open_sweep(spec, str(out), backend=backend, jobs=jobs)
    t_open = time.perf_counter() - t0
    res = sw.run()
    wall = time.perf_counter() - t0
    recs = SweepStore(out).records()
    compute = sum(r["wall_s"] for r in recs) / len(recs)
    size = sum(f.stat().st_size for f in (out / "runs").glob("*.npz")) / len(recs)
    return {
        "backend": f"{backend} x{jobs}",
        "runs": res.done,
        "open_s": round(t_open, 2),
        "wall_s": round(wall, 2),
        "wall_per_run_s": round(wall / res.done, 4),
        "compute_per_run_s": round(compute, 4),
        "overhead_per_run_s": round(wall * jobs / res.done - compute, 4),
        "bytes_per_run_file": int(size),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--slots", type=int, default=5000)
    ap.add_argument("--no-ray", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "spec.toml"
        spec.write_text(
            f'scenario = "paper"\npolicies = ["random", "greedy"]\nseeds = {list(range(args.seeds))}\n'
            f"slots = {args.slots}\n"
        )
        rows = [measure(str(spec), Path(tmp) / "inproc", "local", 1),
                measure(str(spec), Path(tmp) / "pool", "local", 2)]
        if not args.no_ray:
            import ray

            t0 = time.perf_counter()
            ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
            t_init = time.perf_counter() - t0
            rows.append(measure(str(spec), Path(tmp) / "ray", "ray", 2))
            rows.append(measure(str(spec), Path(tmp) / "ray2", "ray", 2))  # warm workers
            t0 = time.perf_counter()
            ray.shutdown()
            rows.append({"ray_init_s": round(t_init, 2), "ray_shutdown_s": round(time.perf_counter() - t0, 2)})
    for r in rows:
        print(json.dumps(r))


if __name__ == "__main__":
    main()
