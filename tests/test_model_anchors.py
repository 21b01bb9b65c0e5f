"""Every reference into docs/MODEL.md names an anchor that exists, and no reference uses a row number.

MODEL.md's rows carry named anchors (``<a id="regret-weight"></a>``); code, docs and scenario files point
at them as ``docs/MODEL.md#regret-weight`` (later anchors of one reference as ``, #name``), and MODEL.md itself
links them as ``[name](#name)``.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "docs" / "MODEL.md"
SOURCES = ("desim_uav", "policies", "analysis", "paper_figures", "desim_cli", "benchmarks", "tests", "docs",
           "scenarios")
#: a reference: docs/MODEL.md#a, #b, #c
REFERENCE = re.compile(r"MODEL\.md((?:#[\w-]+)(?:,\s*#[\w-]+)*)")
#: the old style, by row number: "MODEL.md row 11", "MODEL L15", "docs/MODEL.md, row P2", "MODEL rows 10, 3b"
BY_NUMBER = re.compile(r"MODEL(?:\.md)?,?\s+(?:rows?\s+)?(?:[LPUF]\d+|\d+[a-f]?)\b")


def anchors(text: str) -> set[str]:
    return set(re.findall(r'<a id="([\w-]+)"></a>', text))


def files() -> list[Path]:
    out = [ROOT / "README.md", ROOT / "setup.cfg", ROOT / "Makefile"]
    for folder in SOURCES:
        out += [p for p in (ROOT / folder).rglob("*") if p.suffix in (".py", ".md", ".toml") and p.is_file()]
    return [p for p in out if p != Path(__file__).resolve()]  # this file's examples are meant to fail


def references(text: str) -> list[str]:
    return [name for m in REFERENCE.finditer(text) for name in re.findall(r"#([\w-]+)", m.group(1))]


def test_every_reference_into_model_md_resolves():
    known = anchors(MODEL.read_text(encoding="utf-8"))
    assert len(known) > 50, "MODEL.md lost its row anchors"
    dangling, by_number, seen = [], [], 0
    for path in files():
        text = path.read_text(encoding="utf-8")
        for name in references(text):
            seen += 1
            if name not in known:
                dangling.append(f"{path.relative_to(ROOT)}: #{name}")
        by_number += [f"{path.relative_to(ROOT)}: {m.group(0)!r}" for m in BY_NUMBER.finditer(text)]
    assert seen > 50, "the references were not found: has their form changed?"
    assert not dangling, "references to anchors MODEL.md lacks:\n" + "\n".join(dangling)
    assert not by_number, "references by row number (use docs/MODEL.md#anchor):\n" + "\n".join(by_number)


def test_model_md_links_to_its_own_anchors():
    text = MODEL.read_text(encoding="utf-8")
    known = anchors(text)
    ids = re.findall(r'<a id="([\w-]+)"></a>', text)
    assert len(ids) == len(set(ids)), "an anchor is defined twice"
    links = re.findall(r"\]\(#([\w-]+)\)", text)
    assert links, "MODEL.md links none of its rows"
    assert not [name for name in links if name not in known]


def test_the_checks_catch_a_dangling_and_a_numbered_reference():
    known = anchors('| <a id="regret-weight"></a>regret-weight | ... |')
    assert references("see docs/MODEL.md#regret-weight, #nope") == ["regret-weight", "nope"]
    assert [n for n in references("docs/MODEL.md#regret-weight, #nope") if n not in known] == ["nope"]
    for old in ("docs/MODEL.md row 11", "MODEL L15", "docs/MODEL.md, row P2", "MODEL rows 10, 3b"):
        assert BY_NUMBER.search(old), old
    assert not BY_NUMBER.search("docs/MODEL.md#paper-traffic")
