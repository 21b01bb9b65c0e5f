"""The numbers docs/REPRODUCTION.md quotes, read back from a run's ``*_summary.json`` files, and the README images.

``python -m paper_figures.report out/figures-quick`` prints them, one line per
claim, for refreshing the document after a new run; ``--images docs/img``
also copies the key PNGs there with a 256-colour palette (each well under
150 KB).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from desim_uav.atomic import atomic_path

IMAGES = ("fig4a", "fig4b", "fig8a", "fig8b", "fig8c", "fig9a", "fig9b", "fig9c", "table3")


def _load(out: Path, name: str) -> dict:
    path = out / f"{name}_summary.json"
    return json.loads(path.read_text()) if path.exists() else {}


def lines(out: Path) -> list[str]:
    res: list[str] = []
    f4a = _load(out, "fig4a")
    for d in ("D=7", "D=10"):
        for reading in ("vs S(t-1)", "vs S(t)"):
            if reading in f4a.get(d, {}):
                s = f4a[d][reading]
                res.append(f"fig4a {d} MSE {reading}: slot {s['first_scored_slot']} {100 * s['mse_first_scored_slot']:.1f} %, "
                           f"slot 12 {100 * s['mse_at_claim_slot']:.2f} %, "
                           f"mean over slots 12.. {100 * s['mean_mse_from_claim_slot']:.2f} % "
                           f"(below 0.5 % at {100 * s['share_of_slots_below_from_claim_slot']:.0f} % of those slots)")
    if "lstm" in f4a:
        s = f4a["lstm"]
        res.append(f"fig4a LSTM: {s['epochs']} epochs, best {s['best_epoch']}, best validation BCE {s['best_val_loss']:.3f}")
    f4b = _load(out, "fig4b")
    for k, v in f4b.get("policies", {}).items():
        res.append(f"fig4b {k}: share of slots in the lower half {v['lower_half_share_per_uav']}, "
                   f"services to lower devices {v['share_of_services_to_lower_devices']}, mean AoI {v['mean_aoi']:.1f}")
    f8 = _load(out, "fig8")
    for k, v in f8.get("policies", {}).items():
        d = v["ergodic_age"]["minus_rw"]
        delta = f", ΔA_e vs RW {d['mean']:+.2f} [{d['low']:+.2f}, {d['high']:+.2f}]" if d else ""
        res.append(f"fig8 {k}: A_e {v['ergodic_age']['mean']:.2f} ± {v['ergodic_age']['ci95']['half_width']:.2f}{delta}, "
                   f"R_c {v['accumulative_regret']['mean']:.0f}, P_e {1e9 * v['ergodic_power_w']['mean']:.4f} nW")
    for claim, holds in f8.get("claims", {}).items():
        res.append(f"fig8 claim {claim}: {holds}")
    f9 = _load(out, "fig9")
    for k, v in f9.get("points", {}).items():
        res.append(f"fig9 {k}: A_e {v['ergodic_age']['mean']:.2f} ± {v['ergodic_age']['ci95']['half_width']:.2f}, "
                   f"P_e {1e9 * v['ergodic_power_w']['mean']:.4f} nW, R_c {v['accumulative_regret']['mean']:.0f}")
    for key in ("best_aoi_setting", "lowest_power_setting", "lowest_regret_setting"):
        if key in f9:
            res.append(f"fig9 {key}: {f9[key]}")
    t3 = _load(out, "table3")
    for k, v in t3.get("rewards", {}).items():
        res.append(f"table3 {k}: " + ", ".join(f"ep {e}: {r:.0f}" for e, r in zip(t3["checkpoints"], v, strict=True)))
    t2 = _load(out, "table2")
    for p, v in t2.get("probes", {}).items():
        res.append(f"table2 {p}: accuracy {100 * v['accuracy']:.2f} %, MSE vs P(w|S(t-1)) "
                   f"{100 * v['mse_vs_previous_state']:.3f} %, vs P(w|S(t)) {100 * v['mse_vs_current_state']:.3f} %, confusion {v['confusion']}, "
                   f"train {v['train_seconds']:.2f} s, predict {v['predict_seconds']:.3f} s, peak RSS {v['peak_rss_mb']:.0f} MB "
                   f"({v['peak_rss_mb'] - v['peak_rss_after_imports_mb']:.0f} above imports)")
    for p, v in t2.get("dqn_test_seconds", {}).items():
        res.append(f"table2 {p}-DRL test episode: {v}")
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
    ap = argparse.ArgumentParser(prog="python -m paper_figures.report", description=(__doc__ or "").strip())
    ap.add_argument("out", help="a folder written by `desim-uav figures`")
    ap.add_argument("--images", default=None, help="copy the key PNGs (palette) to this folder, e.g. docs/img")
    args = ap.parse_args(argv)
    out = Path(args.out)
    for line in lines(out):
        print(line)
    if args.images:
        for p in copy_images(out, Path(args.images)):
            print(f"wrote {p} ({p.stat().st_size // 1024} KB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
