"""Simulator vs naive SimPy model: paper/greedy and a D x U matrix, as a Markdown table.

    python benchmarks/run_matrix.py [--quick] [--json OUT.json]

Rows: the ``paper`` preset with ``greedy``, then ``paper`` overridden to
D in {10, 100, 1000} x U in {2, 8} (``devices.count``, ``uav.count``), also
with ``greedy``. The last column is the simulator's cost per slot divided by
D * U: flat or falling means the cost grows no faster than D * U. The
last two: the time inside the policy's ``predict`` in each model, and the
ratio with it taken out of both (the two simulators alone).
"""

from __future__ import annotations

import argparse
import json
import sys

from analysis.bench import bench
from desim_uav.scenario import load_scenario


def rows(quick: bool) -> list[dict]:
    scale = 0.25 if quick else 1.0
    out = [bench("paper", "greedy", slots=int(40000 * scale), repeats=3)]
    base = load_scenario("paper")
    for d in (10, 100, 1000):
        for u in (2, 8):
            sc = base.override({"devices.count": d, "uav.count": u})
            slots = {10: 40000, 100: 10000, 1000: 2000}[d]
            naive = {10: 10000, 100: 2000, 1000: 200}[d]
            r = bench(sc, "greedy", slots=int(slots * scale), repeats=3, naive_slots=max(50, int(naive * scale)))
            r["scenario"] = f"paper D={d} U={u}"
            out.append(r)
    return out


def table(results: list[dict]) -> str:
    lines = [
        "| scenario | policy | D | U | slots/s | naive slots/s | ratio | us/slot | us/slot/(D*U) "
        "| policy us/slot (ours / naive) | ratio without the policy |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in results:
        lines.append(
            f"| {r['scenario']} | {r['policy']} | {r['D']} | {r['U']} | {r['slots_per_s']:,.0f} | "
            f"{r['naive_slots_per_s']:,.0f} | {r['ratio']:.1f}x | {r['us_per_slot']:.1f} | "
            f"{r['us_per_slot_per_du']:.3f} | {r['policy_us_per_slot']:.1f} / {r['naive_policy_us_per_slot']:.1f} | "
            f"{r['ratio_without_policy']:.1f}x |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a quarter of the slots")
    ap.add_argument("--json", help="also write the raw results to this file")
    args = ap.parse_args(argv)
    results = rows(args.quick)
    print(table(results))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
