"""A run's summaries into the documents: verdicts on the paper's claims, the generated tables, the images.

``python -m paper_figures.report OUT`` reads the ``*_summary.json`` files and
``timings.json`` a ``desim-uav figures`` run wrote into OUT:

* no option: prints the numbers, one per line;
* ``--check``: prints the verdict on each claim of :mod:`paper_figures.claims`
  (claim, paper, ours, verdict with the reason) and exits 1 when a claim
  docs/REPRODUCTION.md says holds fails (``desim-uav figures --check OUT``);
* ``--save docs/results``: copies the summaries there (the committed run);
* ``--write``: rewrites the text between each ``<!-- report:NAME begin -->``
  and ``<!-- report:NAME end -->`` of docs/REPRODUCTION.md and README.md with
  :func:`paper_figures.doc_tables.blocks` (``python -m paper_figures.report
  docs/results --write`` after a new run; tests/test_docs_generated.py holds
  the documents to it);
* ``--images docs/img``: copies the key PNGs there with a 256-colour palette
  (each well under 150 KB).
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import sys
from pathlib import Path

from desim_uav.atomic import atomic_path, atomic_write_text
from desim_uav.errors import DesimError
from paper_figures import timings

IMAGES = ("fig4a", "fig4b", "fig8a", "fig8b", "fig8c", "fig9a", "fig9b", "fig9c", "table3")
SUMMARIES = ("fig4a", "fig4b", "fig8", "fig9", "table2", "table3")
#: the documents with generated blocks, relative to the repository root
DOCS = ("docs/REPRODUCTION.md", "README.md")
ROOT = Path(__file__).resolve().parents[1]
MARKER = re.compile(r"<!-- report:(?P<name>[\w-]+) begin -->\n(?P<body>.*?)<!-- report:(?P=name) end -->", re.S)


def load(out: Path) -> dict:
    """``{"fig8": <fig8_summary.json>, ..., "timings": <timings.json>}``: what the run wrote (absent ones left out)."""
    out = Path(out)
    res = {n: json.loads((out / f"{n}_summary.json").read_text()) for n in SUMMARIES
           if (out / f"{n}_summary.json").exists()}
    t = timings.load(out)
    if t:
        res["timings"] = t
    return res


def need(out: Path, summaries: dict) -> None:
    if not any(k in summaries for k in SUMMARIES):
        raise DesimError(f"{out}: no *_summary.json there; run `desim-uav figures --out {out}` first")


# --- the generated blocks --------------------------------------------------------------------------------

def extract(text: str) -> dict[str, str]:
    """Each marker's current text (without the markers)."""
    return {m["name"]: m["body"] for m in MARKER.finditer(text)}


def splice(text: str, blocks: dict[str, str]) -> str:
    """``text`` with every marker's body replaced by its block; a marker without a block is an error."""
    unknown = sorted(set(extract(text)) - set(blocks))
    if unknown:
        raise DesimError(f"no generated block for marker(s) {', '.join(unknown)}")
    return MARKER.sub(lambda m: f"<!-- report:{m['name']} begin -->\n{body(blocks[m['name']])}"
                      f"<!-- report:{m['name']} end -->", text)


def body(block: str) -> str:
    """A block as it stands between its markers: its lines and a final newline."""
    return block.strip("\n") + "\n"


def write_docs(summaries: dict, root: Path = ROOT) -> list[Path]:
    """Rewrite the generated blocks of :data:`DOCS` under ``root`` in place (atomically); the files changed."""
    from paper_figures.doc_tables import blocks

    rendered = blocks(summaries)
    changed = []
    for rel in DOCS:
        path = Path(root) / rel
        old = path.read_text()
        new = splice(old, rendered)
        if new != old:
            atomic_write_text(path, new)
            changed.append(path)
    return changed


def save(out: Path, dst: Path) -> list[Path]:
    """Copy the run's summaries and timings.json to ``dst`` (e.g. docs/results), replacing what is there."""
    dst.mkdir(parents=True, exist_ok=True)
    written = []
    for name in [f"{n}_summary.json" for n in SUMMARIES] + [timings.FILE]:
        src = Path(out) / name
        if src.exists():
            with atomic_path(dst / name) as tmp:
                shutil.copyfile(src, tmp)
            written.append(dst / name)
    return written


# --- the verdicts --------------------------------------------------------------------------------------------

def check(summaries: dict) -> tuple[str, int]:
    """The verdict table and the exit status: 1 when a claim docs/REPRODUCTION.md says holds fails."""
    from paper_figures.claims import check_failures, judge_all
    from paper_figures.doc_tables import claims

    bad = check_failures(judge_all(summaries))
    text = claims(summaries)
    if bad:
        text += "\n\nFAILED: " + "; ".join(f"{r.claim.key} ({r.claim.text})" for r in bad)
    return text, (1 if bad else 0)


# --- the numbers, one per line, and the images -----------------------------------------------------------------

def lines(out: Path) -> list[str]:
    res: list[str] = []
    s = load(out)
    f4a = s.get("fig4a", {})
    for d in ("D=7", "D=10"):
        for reading in ("vs S(t-1)", "vs S(t)"):
            if reading in f4a.get(d, {}):
                v = f4a[d][reading]
                res.append(f"fig4a {d} MSE {reading}: slot {v['first_scored_slot']} {100 * v['mse_first_scored_slot']:.1f} %, "
                           f"slot 12 {100 * v['mse_at_claim_slot']:.2f} %, "
                           f"mean over slots 12.. {100 * v['mean_mse_from_claim_slot']:.2f} % "
                           f"(below 0.5 % at {100 * v['share_of_slots_below_from_claim_slot']:.0f} % of those slots)")
    if "lstm" in f4a:
        v = f4a["lstm"]
        res.append(f"fig4a LSTM: {v['epochs']} epochs, best {v['best_epoch']}, best validation BCE {v['best_val_loss']:.3f}")
    for k, v in s.get("fig4b", {}).get("policies", {}).items():
        res.append(f"fig4b {k}: share of slots in the lower half {v['lower_half_share_per_uav']}, "
                   f"services to lower devices {v['share_of_services_to_lower_devices']}, mean AoI {v['mean_aoi']:.1f}")
    for k, v in s.get("fig8", {}).get("policies", {}).items():
        d = v["ergodic_age"]["minus_rw"]
        delta = f", ΔA_e vs RW {d['mean']:+.2f} [{d['low']:+.2f}, {d['high']:+.2f}]" if d else ""
        res.append(f"fig8 {k}: A_e {v['ergodic_age']['mean']:.2f} ± {v['ergodic_age']['ci95']['half_width']:.2f}{delta}, "
                   f"R_c {v['accumulative_regret']['mean']:.0f}, P_e {1e9 * v['ergodic_power_w']['mean']:.4f} nW")
    f9 = s.get("fig9", {})
    for k, v in f9.get("points", {}).items():
        res.append(f"fig9 {k}: A_e {v['ergodic_age']['mean']:.2f} ± {v['ergodic_age']['ci95']['half_width']:.2f}, "
                   f"P_e {1e9 * v['ergodic_power_w']['mean']:.4f} nW, R_c {v['accumulative_regret']['mean']:.0f}")
    for key in ("best_aoi_setting", "lowest_power_setting", "lowest_regret_setting"):
        if key in f9:
            res.append(f"fig9 {key}: {f9[key]}")
    t3 = s.get("table3", {})
    for k, v in t3.get("rewards", {}).items():
        res.append(f"table3 {k}: " + ", ".join(f"ep {e}: {r:.0f}" for e, r in zip(t3["checkpoints"], v, strict=True)))
    t2 = s.get("table2", {})
    for p, v in t2.get("probes", {}).items():
        res.append(f"table2 {p}: accuracy {100 * v['accuracy']:.2f} %, MSE vs P(w|S(t-1)) "
                   f"{100 * v['mse_vs_previous_state']:.3f} %, vs P(w|S(t)) {100 * v['mse_vs_current_state']:.3f} %, confusion {v['confusion']}, "
                   f"train {v['train_seconds']:.2f} s, predict {v['predict_seconds']:.3f} s, peak RSS {v['peak_rss_mb']:.0f} MB "
                   f"({v['peak_rss_mb'] - v['peak_rss_after_imports_mb']:.0f} above imports)")
    for p, v in t2.get("dqn_test_seconds", {}).items():
        res.append(f"table2 {p}-DRL test episode: {v}")
    if "timings" in s:
        wall, _, sittings = timings.wall_time(s["timings"])
        res.append(f"wall time: {wall:.0f} s ({sittings} sitting{'s' if sittings > 1 else ''})")
    return res


def copy_images(out: Path, dst: Path) -> list[Path]:
    from PIL import Image

    dst.mkdir(parents=True, exist_ok=True)
    written = []
    for name in IMAGES:
        src = out / f"{name}.png"
        if not src.exists():
            continue
        target = dst / f"{name}.png"
        with atomic_path(target) as tmp, Image.open(src) as img:
            img.convert("RGB").quantize(256).save(tmp, format="PNG", optimize=True)
        written.append(target)
    return written


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m paper_figures.report", description=(__doc__ or "").strip(),
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", help="a folder written by `desim-uav figures`, or docs/results")
    ap.add_argument("--check", action="store_true", help="print the verdict on each claim; exit 1 if one expected to hold fails")
    ap.add_argument("--save", default=None, metavar="DIR", help="copy the summaries and timings.json to DIR (docs/results)")
    ap.add_argument("--write", action="store_true", help="rewrite the generated blocks of docs/REPRODUCTION.md and README.md")
    ap.add_argument("--images", default=None, help="copy the key PNGs (palette) to this folder, e.g. docs/img")
    args = ap.parse_args(argv)
    out = Path(args.out)
    try:
        summaries = load(out)
        need(out, summaries)
        if args.save:
            for p in save(out, Path(args.save)):
                print(f"saved {p} ({p.stat().st_size // 1024} KB)")
        if args.write:
            changed = write_docs(summaries)
            print("rewrote " + ", ".join(map(str, changed)) if changed else "the documents are up to date")
        if args.images:
            for p in copy_images(out, Path(args.images)):
                print(f"wrote {p} ({p.stat().st_size // 1024} KB)")
        if args.check:
            text, rc = check(summaries)
            print(text)
            return rc
    except DesimError as exc:
        for line in exc.lines():
            print(f"report: error: {line}", file=sys.stderr)
        return 2
    if not (args.save or args.write or args.images):
        for line in lines(out):
            print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
