"""Ctrl+C at random moments, with both cores busy: ``python benchmarks/interrupt_stress.py [--tries 50]``.

For each of ``--jobs`` (default 1 and 2), ``--tries`` times: start a 24-run
sweep (``paper``; random and greedy@fa; 6 seeds; 5 and 8 devices) into a
fresh folder, send SIGINT to its whole process group after a uniformly random
``--after`` delay (as a terminal's Ctrl+C does), and time the exit. Each try
passes when

* the process exits within ``--bound`` seconds of the signal with code 130, or
  was killed by the signal itself while the interpreter was still starting
  (before any of the project's code ran, so nothing was written);
* every run it reports as finished is on disk, and no temporary file is left;
* rerunning the same command exits 0 and leaves a ``results.csv``
  byte-identical to that of the uninterrupted sweep.

A sweep that is over before its signal, or whose signal lands in the
interpreter's exit after the sweep's last line, is not counted as a try (another
is started); ``--slots`` sets how long the sweep lasts. Two CPU burners
(``--burners``) run beside it the whole time. The child
starts with SIGINT at its default (a background job of a non-interactive
shell would otherwise hand it on ignored). Prints one row per ``--jobs`` and,
with ``--json PATH``, writes every try; exits 1 if any try failed. Nothing
here is asserted in the test suite.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from desim_uav.atomic import is_temporary

SPEC = """\
scenario = "paper"
policies = ["random", "greedy@fa"]
seeds = [0, 1, 2, 3, 4, 5]
slots = {slots}
[vary]
"devices.count" = [5, 8]
"""
#: the interpreter with SIGINT and SIGTERM at their defaults, then the CLI
LAUNCH = [sys.executable, "-c",
          "import os, signal, sys\n"
          "for s in (signal.SIGINT, signal.SIGTERM):\n"
          "    signal.signal(s, signal.SIG_DFL)\n"
          "signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})\n"
          "os.execv(sys.executable, [sys.executable, '-m', 'desim_cli.main', *sys.argv[1:]])"]
KEPT = re.compile(r"interrupted: (\d+) runs finished and kept")
#: how long a try may take to stop before it is killed and counted as hung
HUNG_S = 60.0


def sweep_cmd(spec: Path, out: Path, jobs: int) -> list[str]:
    return [*LAUNCH, "sweep", str(spec), "--out", str(out), "--jobs", str(jobs), "--no-progress"]


def one_try(spec: Path, out: Path, jobs: int, delay: float, bound: float, reference: bytes) -> dict:
    err_path, out_path = out.with_suffix(".stderr"), out.with_suffix(".stdout")
    with err_path.open("w") as err, out_path.open("w") as stdout:
        proc = subprocess.Popen(sweep_cmd(spec, out, jobs), stdout=stdout, stderr=err, start_new_session=True)
        time.sleep(delay)
        if proc.poll() is not None:
            return {"late": True}
        t0 = time.monotonic()
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(timeout=HUNG_S)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        exit_s = time.monotonic() - t0
    try:  # whatever the group left running (nothing, when the driver stopped its workers)
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    text = err_path.read_text()
    rc = proc.returncode
    if rc == 0 and out_path.read_text().startswith("sweep: "):  # the sweep was over; the signal met its exit
        return {"late": True}
    runs = sorted((out / "runs").glob("*.npz")) if (out / "runs").exists() else []
    temporaries = [str(f.relative_to(out)) for f in out.rglob("*") if is_temporary(f.name)] if out.exists() else []
    m = KEPT.search(text)
    if rc == -signal.SIGINT:
        phase = "start-up"  # killed by the signal before Python's handler (or during the imports)
    elif m:
        phase = "running"
    else:
        phase = "opening"  # after start-up, before the first run was submitted
    why = []
    if rc not in (130, -signal.SIGINT):
        why.append(f"exit code {rc}")
    if exit_s > bound:
        why.append(f"exit {exit_s:.2f} s after the signal")
    if rc == -signal.SIGINT and runs:
        why.append("killed at start-up but runs were written")
    if m and int(m.group(1)) != len(runs):
        why.append(f"reported {m.group(1)} runs kept, {len(runs)} on disk")
    if temporaries:
        why.append(f"temporaries left: {temporaries}")
    rerun = subprocess.run(sweep_cmd(spec, out, jobs), capture_output=True, text=True)
    identical = rerun.returncode == 0 and (out / "results.csv").read_bytes() == reference
    if not identical:
        why.append(f"rerun exit {rerun.returncode}: {rerun.stderr.strip().splitlines()[-1:] or ''}"
                   if rerun.returncode else "rerun's results.csv differs from the uninterrupted sweep's")
    return {"jobs": jobs, "delay_s": round(delay, 3), "exit_s": round(exit_s, 3), "rc": rc, "phase": phase,
            "kept": len(runs), "identical_resume": identical, "ok": not why, "why": "; ".join(why)}


def summarise(rows: list[dict], jobs: int) -> str:
    mine = [r for r in rows if r["jobs"] == jobs]
    timed = [r["exit_s"] for r in mine if "exit_s" in r]
    phases = {p: sum(r.get("phase") == p for r in mine) for p in ("start-up", "opening", "running")}
    return (f"--jobs {jobs}: {sum(r['ok'] for r in mine)}/{len(mine)} tries clean; "
            f"exit after the signal median {statistics.median(timed):.2f} s, max {max(timed):.2f} s; "
            f"identical resumes {sum(r.get('identical_resume', False) for r in mine)}/{len(mine)}; "
            f"signal landed in start-up {phases['start-up']}, opening {phases['opening']}, "
            f"running {phases['running']}; runs kept per try {min(r.get('kept', 0) for r in mine)}"
            f"-{max(r.get('kept', 0) for r in mine)}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tries", type=int, default=50, help="tries per --jobs value (default 50)")
    ap.add_argument("--jobs", default="1,2", help="comma-separated --jobs values (default 1,2)")
    ap.add_argument("--after", default="0.3,4.0", help="the signal's delay range in seconds (default 0.3,4.0)")
    ap.add_argument("--bound", type=float, default=5.0, help="seconds allowed from the signal to the exit (default 5)")
    ap.add_argument("--slots", type=int, default=6000, help="slots per run (default 6000: with the burners the sweep outlasts most delays)")
    ap.add_argument("--burners", type=int, default=2, help="busy-loop processes beside it (default 2)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the delays (default 0)")
    ap.add_argument("--json", metavar="PATH", help="write every try as JSON")
    args = ap.parse_args(argv)
    import random

    rng = random.Random(args.seed)
    lo, hi = (float(x) for x in args.after.split(","))
    jobs_list = [int(j) for j in args.jobs.split(",")]
    burners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(args.burners)]
    rows: list[dict] = []
    try:
        with tempfile.TemporaryDirectory(prefix="interrupt-stress-") as tmp:
            root = Path(tmp)
            spec = root / "spec.toml"
            spec.write_text(SPEC.format(slots=args.slots))
            t0 = time.perf_counter()
            ref = subprocess.run(sweep_cmd(spec, root / "reference", 2), capture_output=True, text=True)
            if ref.returncode:
                print(ref.stderr, file=sys.stderr)
                return 1
            print(f"uninterrupted sweep (--jobs 2, burners beside it): {time.perf_counter() - t0:.1f} s", flush=True)
            reference = (root / "reference" / "results.csv").read_bytes()
            for jobs in jobs_list:
                landed = late = 0
                while landed < args.tries:
                    row = one_try(spec, root / f"j{jobs}-{landed + late}", jobs, rng.uniform(lo, hi), args.bound,
                                  reference)
                    if row.get("late"):  # the sweep was over before the signal: not a try; lower --slots less
                        late += 1
                        if late > args.tries:
                            print("the sweep keeps finishing before the signal: raise --slots", file=sys.stderr)
                            return 1
                        continue
                    landed += 1
                    rows.append(row)
                    if not row["ok"]:
                        print(f"  try {landed} (--jobs {jobs}, signal after {row['delay_s']} s): {row['why']}",
                              flush=True)
                print(summarise(rows, jobs) + (f" ({late} more ended before their signal)" if late else ""),
                      flush=True)
    finally:
        for b in burners:
            b.kill()
            b.wait()
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n")
    return 0 if all(r["ok"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
