"""The results page and the README's answer: written from the stages' outputs, never typed.

The committed README's answer block must be exactly what ``answer_markdown`` writes from the committed facts file
(``docs/results.json``, the ``results_page`` stage's output): editing a number by hand in either fails here. The
facts themselves are planted (a versus_baseline study whose differences are known) and checked through the library
and the stage.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from tiny import run_stage_inprocess

from landmarks.evaluate.results_page import (
    BEGIN,
    END,
    DatasetResults,
    answer_markdown,
    markdown_section,
    page_facts,
    page_markdown,
    read_block,
    replace_block,
)

PROJECT = Path(__file__).resolve().parent.parent


def _row(name: str, mean: float, *, minus: tuple[float, float, float] | None = None, same: float = 0.25) -> dict:
    versus = {} if minus is None else {"none-aliked": {
        "better_in": int(minus[0] < 0), "difference_px": {"estimate": minus[0], "low": minus[1], "high": minus[2]},
        "wilcoxon": {"p_adjusted": 0.01}, "same_estimate": same}}
    return {"combination": name, "mean_error_px": mean, "median_error_px": mean, "failure_rate": 0.0,
            "sd_over_seeds": None, "versus": versus}


def _planted() -> DatasetResults:
    """Two panels: by day the best landmark combination is worse than ALIKED (interval above 0), by night better."""
    panels = [
        {"condition": "night-day", "n_pairs": 10, "n_places": 5, "rows": [
            _row("none-aliked", 8.0), _row("none-sift", 11.0),
            _row("m-steered", 10.0, minus=(2.0, 0.5, 3.5)), _row("m-template", 30.0, minus=(22.0, 20.0, 24.0))]},
        {"condition": "night-night", "n_pairs": 12, "n_places": 6, "rows": [
            _row("none-aliked", 5.0), _row("none-sift", 7.0),
            _row("m-steered", 4.0, minus=(-1.0, -1.5, -0.5), same=0.9)]}]
    versus = {"conditions": panels, "seeds": [0, 1], "failure_px": 70.0, "reference_width": 320.0,
              "missing": ["m-conv"]}
    report = "# Alignment report: planted\n\nVerdict: planted verdict.\n\n## Table 2: errors\n\n| a |\n|---|\n| 1 |\n"
    return DatasetResults(name="planted", stats={"seeds": [0, 1]}, studies={"versus_baseline": versus},
                          studies_md={"versus_baseline": "# Versus\n\n## night-day\n\ntable\n"}, report_md=report)


def test_the_planted_facts_and_their_answer():
    facts = page_facts([_planted()], strongest="none-aliked", sift="none-sift")
    day, night = facts["datasets"]["planted"]["conditions"].values()
    assert day["best_landmark"]["combination"] == "m-steered" and day["best_landmark"]["mean_px"] == 10.0
    assert night["best_landmark"]["minus_strongest"] == {"estimate": -1.0, "low": -1.5, "high": -0.5}
    assert day["baselines"] == {"none-aliked": {"mean_px": 8.0, "failure_rate": 0.0},
                                "none-sift": {"mean_px": 11.0, "failure_rate": 0.0}}
    answer = answer_markdown(facts)
    assert "better on 1 of 2 (dataset, pairs) panels, worse on 1, and no difference is shown on 0" in answer
    assert "| planted: night-day | 10 | 8.00 px / 0.0 % | 11.00 px / 0.0 % | `m-steered` 10.00 px / 0.0 %; on 25.0 % " \
           "of pairs the same estimate as `none-aliked` | +2.00 [+0.50, +3.50] |" in answer
    assert night["best_landmark"]["same_as_strongest"] == 0.9 and "on 90.0 % of pairs the same estimate" in answer
    assert "training seeds 0, 1" in answer and "1 combinations of the roster not aligned" in answer
    assert "planted verdict" in answer
    page = page_markdown(facts, [_planted()])
    assert page.startswith("# Results") and "### Table 2: errors" in page and "### planted: versus_baseline" in page


def test_sections_and_the_block():
    text = "# T\n\n## Table 1: a\n\nx\n\n### sub\n\ny\n\n## Table 2: b\n\nz\n"
    assert markdown_section(text, "Table 1") == "## Table 1: a\n\nx\n\n### sub\n\ny\n"
    assert markdown_section(text, "Table 3") is None and markdown_section(None, "Table 1") is None
    readme = f"head\n{BEGIN} (generated) -->\nold\n{END}\ntail\n"
    replaced = replace_block(readme, "new\n")
    assert replaced == f"head\n{BEGIN} (generated) -->\nnew\n{END}\ntail\n" and read_block(replaced) == "new\n"
    with pytest.raises(ValueError, match="markers"):
        replace_block("no markers here", "x")


def test_the_committed_readme_answer_is_the_committed_facts():
    """The README's block is regenerated from docs/results.json (the stage's committed output) and must be the
    committed text: a number typed or edited by hand in the README fails here, on a clean clone too."""
    facts = json.loads((PROJECT / "docs" / "results.json").read_text())
    assert read_block((PROJECT / "README.md").read_text()) == answer_markdown(facts), (
        "README.md's answer block differs from what `python -m stages.results_page` writes from docs/results.json: "
        "re-run the stage (never edit the block by hand)")
    assert answer_markdown(facts, link=False) in (PROJECT / "docs" / "results.md").read_text()


def test_the_stage_writes_the_page_facts_and_block_the_same_bytes_twice(tmp_path):
    results = tmp_path / "results"
    planted = _planted()
    folder = results / "synthetic"
    (folder / "studies").mkdir(parents=True)
    (folder / "scores.json").write_text(json.dumps({"none-aliked": {"mean_error_px": 8.0}}))
    (folder / "stats.json").write_text(json.dumps(planted.stats))
    (folder / "report.md").write_text(planted.report_md)
    (folder / "studies" / "versus_baseline.json").write_text(json.dumps(planted.studies["versus_baseline"]))
    readme = tmp_path / "README.md"
    readme.write_text(f"# R\n\n{BEGIN} -->\n{END}\n\nafter\n")
    out = [f"results_page.markdown={tmp_path / 'page.md'}", f"results_page.facts={tmp_path / 'facts.json'}",
           f"results_page.readme={readme}"]
    first = run_stage_inprocess("results_page", results, *out)
    assert "no ceiling" in first.stdout  # the studies not run yet are named
    written = [(tmp_path / n).read_bytes() for n in ("page.md", "facts.json", "README.md")]
    facts = json.loads(written[1])
    assert facts["datasets"]["synthetic"]["conditions"]["night-night"]["best_landmark"]["combination"] == "m-steered"
    assert read_block(readme.read_text()) == answer_markdown(facts) and readme.read_text().endswith("after\n")
    run_stage_inprocess("results_page", results, *out)
    assert [(tmp_path / n).read_bytes() for n in ("page.md", "facts.json", "README.md")] == written


def test_no_scores_and_no_markers_are_one_line(tmp_path):
    results = tmp_path / "results"
    readme = tmp_path / "README.md"
    readme.write_text("no markers\n")
    out = [f"results_page.markdown={tmp_path / 'page.md'}", f"results_page.facts={tmp_path / 'facts.json'}",
           f"results_page.readme={readme}"]
    run = run_stage_inprocess("results_page", results, *out, check=False)
    assert run.returncode == 2 and "no dataset of pipeline.datasets has scores yet" in run.error
    (results / "synthetic").mkdir(parents=True)
    (results / "synthetic" / "scores.json").write_text("{}")
    run = run_stage_inprocess("results_page", results, *out, check=False)
    assert run.returncode == 2 and "no dataset" in run.error
    (results / "synthetic" / "scores.json").write_text(json.dumps({"none-aliked": {}}))
    run = run_stage_inprocess("results_page", results, *out, check=False)
    assert run.returncode == 2 and "README.md: no answer block" in run.error


def test_a_broken_scores_file_is_one_line_naming_it(tmp_path):
    results = tmp_path / "results"
    (results / "synthetic").mkdir(parents=True)
    (results / "synthetic" / "scores.json").write_text('{"none-aliked": ')
    out = [f"results_page.markdown={tmp_path / 'page.md'}", f"results_page.facts={tmp_path / 'facts.json'}",
           f"results_page.readme={tmp_path / 'README.md'}"]
    run = run_stage_inprocess("results_page", results, *out, check=False)
    assert run.returncode == 2 and "scores.json: not valid JSON" in run.error and "re-run the stage" in run.error
    assert not (tmp_path / "page.md").exists()
