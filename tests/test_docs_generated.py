"""The documents' generated blocks equal what paper_figures.report renders from the committed run (docs/results)."""

from __future__ import annotations

from pathlib import Path

import pytest

from paper_figures import report
from paper_figures.claims import check_failures, judge_all
from paper_figures.doc_tables import RENDERERS, blocks

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"


@pytest.fixture(scope="module")
def rendered() -> dict[str, str]:
    return blocks(report.load(RESULTS))


@pytest.mark.parametrize("doc", report.DOCS)
def test_every_block_of_the_document_is_what_report_writes(doc, rendered):
    text = (ROOT / doc).read_text()
    found = report.extract(text)
    assert found, f"{doc} has no generated blocks"
    for name, body in found.items():
        assert body == report.body(rendered[name]), (
            f"{doc}: the block {name!r} is stale; run `python -m paper_figures.report docs/results --write`")
    assert report.splice(text, rendered) == text


def test_every_block_is_shown_somewhere():
    shown = set()
    for doc in report.DOCS:
        shown |= set(report.extract((ROOT / doc).read_text()))
    assert shown == set(RENDERERS)


def test_the_committed_run_is_the_quick_profile_and_small():
    files = sorted(RESULTS.iterdir())
    assert {p.name for p in files} == {f"{n}_summary.json" for n in report.SUMMARIES} | {"timings.json"}
    assert sum(p.stat().st_size for p in files) < 200_000
    s = report.load(RESULTS)
    assert {v["profile"] for k, v in s.items() if k != "timings"} == {"quick"}
    assert {e["profile"] for e in s["timings"].values()} == {"quick"}


def test_the_committed_run_passes_its_check():
    assert check_failures(judge_all(report.load(RESULTS))) == []


def test_splice_replaces_only_between_markers():
    text = "a\n<!-- report:x begin -->\nold\n<!-- report:x end -->\nb\n"
    assert report.splice(text, {"x": "new\n\n"}) == "a\n<!-- report:x begin -->\nnew\n<!-- report:x end -->\nb\n"
    assert report.extract(text) == {"x": "old\n"}
    with pytest.raises(Exception, match="no generated block for marker"):
        report.splice(text, {})
