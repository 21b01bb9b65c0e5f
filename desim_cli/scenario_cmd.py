"""``desim-uav scenario show NAME`` / ``validate FILE`` / ``list``."""

from __future__ import annotations

import sys
from pathlib import Path

from desim_cli.output import print_json
from desim_uav.errors import DesimError, ScenarioError
from desim_uav.scenario import dump_toml, load_scenario, preset_names


def add_parser(sub) -> None:
    p = sub.add_parser(
        "scenario",
        help="show, validate or list scenarios",
        description="Print a resolved scenario as TOML, check a scenario file, or list the presets.",
    )
    ss = p.add_subparsers(dest="scenario_cmd", metavar="{show,validate,list}", required=True)
    show = ss.add_parser("show", help="print the resolved scenario as TOML (preset or file)")
    show.add_argument("name", help="a preset name or a path to a .toml file")
    show.add_argument("--no-docs", action="store_true", help="omit the comment after each key")
    show.set_defaults(func=cmd_show)
    val = ss.add_parser("validate", help="check a scenario file, listing every error")
    val.add_argument("file", help="path to a .toml scenario")
    val.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    val.set_defaults(func=cmd_validate)
    ls = ss.add_parser("list", help="list the presets")
    ls.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    ls.set_defaults(func=cmd_list)


def cmd_show(args) -> int:
    sc = load_scenario(args.name)
    sys.stdout.write(dump_toml(sc, with_docs=not args.no_docs))
    return 0


def cmd_validate(args) -> int:
    path = Path(args.file)
    if not path.exists():
        raise DesimError(f"scenario file {args.file!r} does not exist; check the path")
    try:
        sc = load_scenario(path)
    except ScenarioError as exc:
        if args.json:
            print_json({"file": args.file, "ok": False, "errors": exc.errors})
        for line in exc.errors:
            print(f"{args.file}: {line}", file=sys.stderr)
        print(f"{args.file}: {len(exc.errors)} error(s)", file=sys.stderr)
        return 2
    if args.json:
        print_json({"file": args.file, "ok": True, "errors": [], **_sizes(sc)})
    else:
        print(f"{args.file}: ok (scenario {sc.name!r}: D={sc.devices.count}, U={sc.uav.count}, K={sc.events.count})")
    return 0


def _sizes(sc) -> dict:
    return {"scenario": sc.name, "devices": sc.devices.count, "uavs": sc.uav.count, "events": sc.events.count}


def cmd_list(args) -> int:
    from desim_uav.scenario.presets import preset

    if args.json:
        print_json([_sizes(preset(name)) for name in preset_names()])
        return 0
    for name in preset_names():
        sc = preset(name)
        print(f"{name:12s} D={sc.devices.count:<4d} U={sc.uav.count:<2d} K={sc.events.count}")
    return 0
