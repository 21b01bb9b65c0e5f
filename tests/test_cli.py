"""End-to-end CLI contracts, and every kind of bad input: exit 2, one line per problem, no traceback."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from desim_cli.main import main

EXE = [sys.executable, "-m", "desim_cli.main"]


def cli(*argv, cwd=None):
    return subprocess.run(EXE + list(argv), capture_output=True, text=True, cwd=cwd, timeout=300)


def write(tmp_path, name, text):
    f = tmp_path / name
    f.write_text(text)
    return str(f)


BAD = [
    # (argv builder, words expected on stderr)
    (lambda t: ["simulate", "-s", "nosuch", "-p", "greedy"], "unknown scenario 'nosuch'"),
    (lambda t: ["simulate", "-s", "paper", "-p", "nosuch"], "unknown policy 'nosuch'; choose one of"),
    (lambda t: ["compare", "-s", "paper", "--policies", "random,bogus"], "unknown policy 'bogus'"),
    (lambda t: ["scenario", "validate", str(t / "missing.toml")], "does not exist"),
    (lambda t: ["simulate", "-s", str(t / "missing.toml"), "-p", "tdma"], "does not exist"),
    (lambda t: ["simulate", "-s", "paper", "-p", "tdma", "--slots", "0"], "--slots/-n: expected a whole number >= 1, got '0'"),
    (lambda t: ["simulate", "-s", "paper", "-p", "tdma", "--slots", "abc"], "--slots/-n: expected a whole number >= 1, got 'abc'"),
    (lambda t: ["simulate", "-s", "paper", "-p", "tdma", "--seed", "-1"], "--seed: expected a whole number >= 0"),
    (lambda t: ["simulate", "-s", "paper", "-p", "tdma", "-r", "0"], "--replications"),
    (lambda t: ["simulate", "-p", "tdma"], "--scenario"),
    (lambda t: ["simulate", "-s", "paper", "-p", "tdma", "-n", "100", "--warmup", "100"], "--warmup 100 must be smaller"),
    (lambda t: ["frobnicate"], "invalid choice: 'frobnicate'"),
    (lambda t: ["simulate", "-s", write(t, "a.toml", 'base = "paper"\n' "[uav]\ncolour = 1\n"), "-p", "tdma"], "uav.colour: unknown key"),
    (lambda t: ["simulate", "-s", write(t, "b.toml", 'base = "paper"\n' "[uav]\nspeed_mps = nan\n"), "-p", "tdma"], "uav.speed_mps: must be finite"),
    (lambda t: ["simulate", "-s", write(t, "c.toml", 'base = "paper"\n' "[events]\neps_on = [0.1, 1.2, 0.3]\n"), "-p", "tdma"], "events.eps_on[1]: is a probability"),
    (lambda t: ["simulate", "-s", write(t, "d.toml", 'base = "paper"\n' "[events]\ncount = 1\neps_on = [0.0]\neps_off = [0.0]\n"), "-p", "tdma"], "both 0"),
    (lambda t: ["simulate", "-s", write(t, "e.toml", 'base = "paper"\n' "[devices]\ncount = 2\n[events]\nactivation = [[0.5, 0.5, 0.5]]\n"), "-p", "tdma"], "events.activation: has 1 rows but devices.count is 2"),
    (lambda t: ["simulate", "-s", write(t, "f.toml", 'base = "paper"\n' "[devices]\ncount = 1\npositions = [[900.0, 0.0]]\n"), "-p", "tdma"], "off the grid"),
    (lambda t: ["simulate", "-s", write(t, "g.toml", 'base = "paper"\n' "[uav]\ncount = 0\n"), "-p", "tdma"], "uav.count: must be >= 1"),
    (lambda t: ["simulate", "-s", write(t, "h.toml", 'base = "paper"\n' "[uav\ncount = 2\n"), "-p", "tdma"], "not valid TOML"),
    (lambda t: ["simulate", "-s", write(t, "i.toml", 'base = "nosuch"\n'), "-p", "tdma"], "base: unknown preset"),
    (lambda t: ["scenario", "validate", write(t, "j.toml", 'base = "paper"\n' "[grid]\ncells = 0\n")], "grid.cells: must be >= 2"),
    (lambda t: ["trace", "-s", "paper", "-p", "tdma", "-n", "10", "--out", "/proc/forbidden/x.npz"], "cannot create it"),
    (lambda t: ["scenario", "show", "nosuch"], "unknown scenario"),
    (lambda t: ["simulate", "-s", "paper", "-p", "greedy@nope"], "unknown predictor 'nope'"),
    (lambda t: ["evaluate", str(t)], "not a trained run folder"),
    (lambda t: ["train", "-s", "paper", "--steps", "0", "--out", str(t / "r")], "--steps: expected a whole number >= 1"),
    (lambda t: ["train", "-s", "paper", "--predictor", "oracle", "--out", str(t / "r")], "invalid choice: 'oracle'"),
    (lambda t: ["train", "-s", "paper", "--set", "lr=0.1", "--out", str(t / "r")], "lr: not a DQN setting"),
    (lambda t: ["train", "-s", "paper", "--set", "learning_rate=0.1", "--out", str(t / "r")],
     "learning_rate: now update.learning_rate; write --set update.learning_rate=VALUE"),
    (lambda t: ["train", "-s", "paper", "--set", "exploration.schedule=episode", "--set", "exploration.decay=2",
                "--out", str(t / "r")], "exploration.decay: must be <= 1 (a factor per episode), got 2"),
    (lambda t: ["train", "-s", "paper", "--set", "update.gamma", "--out", str(t / "r")],
     "--set 'update.gamma': expected PATH=VALUE"),
    (lambda t: ["tune", "-s", "paper", "--grid", "1,2", "--out", str(t / "r")], "--grid: expected"),
    (lambda t: ["tune", "-s", "paper", "--grid=-1x0", "--out", str(t / "r")], "--grid: weights must be finite and >= 0"),
    (lambda t: ["simulate", "-s", "paper", "-p", "greedy", "--predictor", "nope"], "invalid choice: 'nope'"),
    (lambda t: ["simulate", "-s", "paper", "-p", "greedy@fa", "--predictor", "bayes"], "names the predictor 'fa' but --predictor is 'bayes'"),
    (lambda t: ["compare", "-s", "paper", "--policies", "random,greedy@fa", "--predictor", "lstm", "--out", str(t / "c")],
     "names the predictor 'fa' but --predictor is 'lstm'"),
    # folders where files go, files where folders go, and files without a base preset
    (lambda t: ["simulate", "-s", str(t), "-p", "tdma"], "is a folder; give a .toml file or a preset"),
    (lambda t: ["scenario", "validate", str(t)], "is a folder; give a .toml file or a preset"),
    (lambda t: ["scenario", "validate", write(t, "empty.toml", "")], 'add base = "paper"'),
    (lambda t: ["simulate", "-s", write(t, "nobase.toml", "[uav]\ncount = 3\n"), "-p", "tdma"], 'add base = "paper"'),
    (lambda t: ["sweep", "run", SPEC, "--out", write(t, "file", "")], "is a file; give a folder"),
    (lambda t: ["train", "-s", "paper", "--out", write(t, "file", "")], "is a file; give a folder"),
    (lambda t: ["compare", "-s", "paper", "--policies", "tdma", "--out", write(t, "file", "")], "is a file; give a folder"),
    (lambda t: ["figures", "--profile", "smoke", "--out", write(t, "file", "")], "is a file; give a folder"),
    (lambda t: ["trace", "-s", "paper", "-p", "tdma", "-n", "10", "--out", str(t)], "is a folder; give a file path"),
    (lambda t: ["trace", "-s", "paper", "-p", "tdma", "-n", "10", "--out", str(t / "x")], "expected a path ending in .npz"),
    (lambda t: ["trace", "-s", "paper", "-p", "tdma", "-n", "10", "--out", str(t / "f" / "x.npz")] if write(t, "f", "")
     else [], "/f' is a file; choose another path"),
    (lambda t: ["animate", "-s", "paper", "-p", "tdma", "-n", "3", "--out", str(t)], "is a folder; give a file path"),
    (lambda t: ["compare", "-s", "paper", "--policies", "random,tdma,random"], "random given twice"),
]
SPEC = str(__import__("pathlib").Path(__file__).resolve().parents[1] / "scenarios" / "sweep_small.toml")


@pytest.mark.parametrize("build, words", BAD, ids=[w for _, w in BAD])
def test_bad_input_exits_2_with_one_line(tmp_path, build, words):
    argv = build(tmp_path)
    r = cli(*argv)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    if argv[:2] == ["scenario", "validate"] and lines and lines[-1].endswith(" error(s)"):
        # `scenario validate` lists its file's problems, then counts them: here one
        assert lines[-1] == f"{argv[2]}: 1 error(s)", r.stderr
        lines = lines[:-1]
    assert len(lines) == 1 and words in lines[0], r.stderr


def _parsers(parser, prog="desim-uav"):
    import argparse

    yield prog, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _parsers(sub, f"{prog} {name}")


def test_every_help_text_renders():
    """Each command's --help formats (a description is not %-formatted, a help string is: no literal '%%')."""
    from desim_cli.main import build_parser

    walked = list(_parsers(build_parser()))
    assert len(walked) > 15
    for prog, parser in walked:
        text = parser.format_help()
        assert "%%" not in text and "%(" not in text, prog


def test_sweep_spec_lists_every_error(tmp_path):
    """A bad policy, a bad slots, a misspelt vary key and two bad vary values: five lines, none dropped."""
    spec = write(tmp_path, "s.toml", 'scenario = "paper"\npolicies = ["random", "bogus"]\nseeds = [0]\nslots = 0\n'
                 '[vary]\n"devices.count" = [10, 0, 100000000000000000000]\n"uav.cont" = [1, 2]\n')
    r = cli("sweep", "run", spec, "--out", str(tmp_path / "out"))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    for words in ("policies[1]: unknown policy 'bogus'", "slots: must be >= 1, got 0",
                  "did you mean 'uav.count'?", "vary {devices.count = 0}", "vary {devices.count = 100000000000000000000}"):
        assert words in r.stderr, (words, r.stderr)
    assert not (tmp_path / "out").exists()


#: the flag conventions: every command prints JSON on request but `scenario show` (its output is TOML); every
#: command that can run for more than a moment draws a progress bar that --no-progress turns off (bench draws
#: none: a bar would be inside its timings); every command that feeds a policy or predicts takes --predictor
#: with the same choices
NO_JSON = {"desim-uav scenario show"}
QUICK = {"desim-uav scenario show", "desim-uav scenario validate", "desim-uav scenario list", "desim-uav policies",
         "desim-uav sweep status", "desim-uav sweep plot", "desim-uav bench"}
PREDICTING = {"simulate", "trace", "compare", "evaluate", "animate", "train", "tune", "predict"}


def test_every_command_follows_the_flag_conventions():
    import argparse

    from desim_cli.main import build_parser
    from desim_uav.prediction import predictor_names

    leaves = [(prog, p) for prog, p in _parsers(build_parser())
              if not any(isinstance(a, argparse._SubParsersAction) for a in p._actions)]
    assert len(leaves) >= 17
    for prog, parser in leaves:
        opts = {o: a for a in parser._actions for o in a.option_strings}
        assert ("--json" in opts) == (prog not in NO_JSON), prog
        assert ("--no-progress" in opts) == (prog not in QUICK), prog
        name = prog.split()[-1]
        assert ("--predictor" in opts) == (name in PREDICTING), prog
        if "--predictor" in opts:
            assert sorted(opts["--predictor"].choices) == sorted(predictor_names()), prog
        for option, action in opts.items():
            assert option in ("-h", "--help") or action.help, (prog, option)


def test_json_where_it_was_missing(tmp_path):
    for argv, key in ((["policies", "--json"], None), (["scenario", "list", "--json"], None),
                      (["scenario", "validate", str(__import__("pathlib").Path(SPEC).parent / "tiny.toml"), "--json"],
                       "ok"),
                      (["trace", "-s", "paper", "-p", "tdma", "-n", "20", "--out", str(tmp_path / "t.npz"), "--json",
                        "--no-progress"], "path")):
        r = cli(*argv)
        assert r.returncode == 0, r.stderr
        doc = json.loads(r.stdout)
        assert doc[key] if key else len(doc) >= 5, argv
    r = cli("scenario", "validate", write(tmp_path, "bad.toml", 'base = "paper"\n[uav]\ncount = 0\n'), "--json")
    assert r.returncode == 2 and json.loads(r.stdout) == {"file": str(tmp_path / "bad.toml"), "ok": False,
                                                          "errors": ["uav.count: must be >= 1, got 0"]}


def test_tensorboard_option(tmp_path):
    """Without the optional package: one line naming the install, nothing written; with it: event files."""
    import importlib.util

    run, board = tmp_path / "r", tmp_path / "tb"
    tiny = str(__import__("pathlib").Path(__file__).resolve().parents[1] / "scenarios" / "tiny.toml")
    r = cli("train", "-s", tiny, "--steps", "300", "--horizon", "30", "--tensorboard", str(board), "--out", str(run), "--no-progress")
    if importlib.util.find_spec("tensorboard") is None:
        assert r.returncode == 2 and "pip install tensorboard" in r.stderr and "Traceback" not in r.stderr
        assert not run.exists()
    else:
        assert r.returncode == 0, r.stderr
        assert any(p.name.startswith("events.out.tfevents") for p in board.iterdir())


def test_validate_lists_every_error(tmp_path):
    f = write(tmp_path, "many.toml", 'base = "paper"\n' "[uav]\ncount = 0\nspeed_mps = -1.0\n[devices]\ncount = 0\n[foo]\nx = 1\n")
    r = cli("scenario", "validate", f)
    assert r.returncode == 2
    assert "foo: unknown key" in r.stderr
    r = cli("scenario", "validate", write(tmp_path, "many2.toml", 'base = "paper"\n' "[uav]\ncount = 0\nspeed_mps = -1.0\n[devices]\ncount = 0\n"))
    for field in ("uav.count", "uav.speed_mps", "devices.count"):
        assert field in r.stderr


def test_scenario_show_roundtrips_and_validate_ok(tmp_path, capsys):
    assert main(["scenario", "show", "physical"]) == 0
    text = capsys.readouterr().out
    f = write(tmp_path, "phys.toml", text)
    assert main(["scenario", "validate", f]) == 0
    assert "ok" in capsys.readouterr().out


def test_simulate_json_contract(capsys):
    assert main(["simulate", "-s", "paper", "-p", "greedy", "-n", "600", "--seed", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("ergodic_age", "ergodic_power_w", "accumulative_regret", "slots", "seed", "policy"):
        assert key in out
    assert out["slots"] == 600 and out["seed"] == 3 and out["policy"] == "greedy"
    assert not any("time" in k or "wall" in k for k in out)


def test_simulate_replications_have_cis(capsys):
    assert main(["simulate", "-s", "paper", "-p", "tdma", "-n", "400", "-r", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["replications"]) == 3
    assert [r["seed"] for r in out["replications"]] == [0, 1, 2]
    ages = [r["ergodic_age"] for r in out["replications"]]
    assert out["ergodic_age"] == pytest.approx(np.mean(ages))
    # the 95 % Student-t interval of the three replications, by hand
    from scipy import stats

    hw = stats.t.ppf(0.975, 2) * np.std(ages, ddof=1) / np.sqrt(3)
    ci = out["ci95"]["ergodic_age"]
    assert hw > 0 and (ci["low"], ci["high"]) == pytest.approx((np.mean(ages) - hw, np.mean(ages) + hw), rel=1e-9)


def test_trace_file_format(tmp_path):
    out = tmp_path / "t.npz"
    r = cli("trace", "-s", "paper", "-p", "random", "-n", "50", "--seed", "1", "--out", str(out))
    assert r.returncode == 0, r.stderr
    z = np.load(out)
    T, D, K, U = 50, 10, 3, 2
    shapes = {
        "S": (T, K), "W": (T, D), "A": (T, D), "served": (T, U), "uav_xy": (T, U, 2),
        "battery": (T, U), "tx_power_w": (T, D), "device_xy": (D, 2), "eps_on": (K,),
        "eps_off": (K,), "activation": (D, K),
    }
    for key, shape in shapes.items():
        assert z[key].shape == shape, key
    assert set(np.unique(z["S"])) <= {0, 1} and set(np.unique(z["W"])) <= {0, 1}
    assert np.all(np.abs(z["uav_xy"]) <= 500)
    # a device transmits only when scheduled and active
    tx = z["tx_power_w"] > 0
    assert np.all(z["W"][tx] == 1)


def test_compare_writes_table_plot_and_data(tmp_path):
    r = cli("compare", "-s", "paper", "--policies", "random,tdma,greedy@fa,genie", "-r", "2", "-n", "300", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    for name in ("compare.png", "compare.pdf", "compare.csv", "compare.json"):
        assert (tmp_path / name).stat().st_size > 0
    assert "genie" in r.stdout and "greedy@fa" in r.stdout and "±" in r.stdout
    rows = (tmp_path / "compare.csv").read_text().splitlines()
    assert rows[0].startswith("policy,ergodic_age") and len(rows) == 5


def test_no_progress_bar_on_non_terminals(tmp_path):
    r = cli("simulate", "-s", "paper", "-p", "tdma", "-n", "3000", "--json")
    assert r.returncode == 0 and r.stderr == ""
    json.loads(r.stdout)


def test_help_explains_itself():
    r = cli("--help")
    assert r.returncode == 0 and "examples:" in r.stdout
    for sub in ("simulate", "compare", "trace", "scenario", "bench"):
        h = cli(sub, "--help")
        assert h.returncode == 0 and "usage:" in h.stdout


def test_train_evaluate_tune_end_to_end(tmp_path):
    from pathlib import Path

    tiny = str(Path(__file__).resolve().parents[1] / "scenarios" / "tiny.toml")
    run = tmp_path / "run"
    r = cli("train", "-s", tiny, "--predictor", "genie", "--steps", "600", "--horizon", "30", "--out", str(run), "--no-progress")
    assert r.returncode == 0, r.stderr
    for name in ("checkpoint.pt", "log.csv", "scenario.toml", "config.json"):
        assert (run / name).exists()
    r = cli("evaluate", str(run), "--replications", "2", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["predictor"] == "genie" and len(out["replications"]) == 2 and "ergodic_age" in out
    # evaluate's defaults are compare's: the same numbers for the same run folder
    r = cli("evaluate", str(run), "-n", "80", "--replications", "2", "--json", "--no-progress")
    c = cli("compare", "-s", str(run / "scenario.toml"), "--policies", str(run), "-n", "80", "--replications", "2",
            "--json", "--no-progress", "--out", str(tmp_path / "cmp"))
    assert r.returncode == 0 and c.returncode == 0, r.stderr + c.stderr
    assert json.loads(r.stdout)["ergodic_age"] == json.loads(c.stdout)[0]["ergodic_age"]
    r = cli("evaluate", str(run), "--replications", "1", "--weights", "best")  # tuned: held-out selection, best.pt
    assert r.returncode == 0, r.stderr
    last = tmp_path / "last"
    r = cli("train", "-s", tiny, "--predictor", "genie", "--steps", "300", "--horizon", "30", "--out", str(last),
            "--no-progress", "--set", "eval=none")
    assert r.returncode == 0, r.stderr
    r = cli("evaluate", str(last), "--replications", "1", "--weights", "best")  # trained without held-out selection
    assert r.returncode == 2 and "--set eval.every=N" in r.stderr and "Traceback" not in r.stderr
    r = cli("tune", "-s", tiny, "--predictor", "genie", "--grid", "0x0,500", "--steps", "300", "-e", "3",
            "--eval-slots", "60", "--out", str(tmp_path / "tune"), "--json", "--no-progress")
    assert r.returncode == 0, r.stderr
    t = json.loads(r.stdout)
    assert t["grid"] == [[0.0, 0.0], [0.0, 500.0]] and len(t["pulls"]) == 3
    assert t["agree"] == (t["grid_scores"][t["grid"].index(t["outer_choice"])] == max(t["grid_scores"]))


def test_each_short_flag_has_one_meaning_across_commands():
    """-n is always --slots, -r always --replications, ...: walked over every (sub)command's parser."""
    import argparse

    from desim_cli.main import build_parser

    meaning: dict[str, set[str]] = {}

    def walk(parser: argparse.ArgumentParser) -> None:
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for sub in action.choices.values():
                    walk(sub)
                continue
            shorts = [o for o in action.option_strings if len(o) == 2]
            longs = [o for o in action.option_strings if o.startswith("--")]
            for s in shorts:
                meaning.setdefault(s, set()).update(longs)

    walk(build_parser())
    assert {k: v for k, v in meaning.items() if len(v) > 1} == {}
    assert meaning["-n"] == {"--slots"} and meaning["-r"] == {"--replications"} and meaning["-s"] == {"--scenario"}
