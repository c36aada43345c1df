"""Stage `results_page`: the results page and the README's answer, from what the other stages wrote
(``landmarks.evaluate.results_page``).

Reads, for each dataset of ``pipeline.datasets``, ``scores.json``, ``stats.json``, ``report.md``, ``timing.md`` and
the studies' ``studies/<name>.{json,md}`` (a dataset or study not run yet is a note, not an error). Writes
``results_page.facts`` (the numbers the answer states), ``results_page.markdown`` (the page) and the answer block
of ``results_page.readme``, between its markers. No figure on the page or in the answer is typed by hand.
"""

from __future__ import annotations

import json
from pathlib import Path

from omegaconf import DictConfig

from landmarks.artifacts import Layout
from landmarks.artifacts.atomic import write_json_atomic, write_text_atomic
from landmarks.evaluate.results_page import (
    DatasetResults,
    answer_markdown,
    page_facts,
    page_markdown,
    replace_block,
)
from stages.cli import StageError, layout_of, resolve_path, stage_main


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise StageError(f"{path}: not valid JSON ({exc.msg}, line {exc.lineno}): re-run the stage that writes it")


def _read_text(path: Path) -> str | None:
    return path.read_text() if path.is_file() else None


def dataset_results(name: str, layout: Layout, studies: list[str]) -> DatasetResults:
    """What the stages wrote for dataset ``name``; ``studies`` are the studies' file stems (their conf ``name``)."""
    folder = layout.studies
    return DatasetResults(
        name=name,
        scores=_read_json(layout.scores) if layout.scores.is_file() else {},
        stats=_read_json(layout.stats) if layout.stats.is_file() else {},
        studies={s: _read_json(folder / f"{s}.json") for s in studies if (folder / f"{s}.json").is_file()},
        studies_md={s: (folder / f"{s}.md").read_text() for s in studies if (folder / f"{s}.md").is_file()},
        report_md=_read_text(layout.report), timing_md=_read_text(layout.timing_report))


def run(cfg: DictConfig) -> None:
    studies = [str(node.name) for node in cfg.studies.values()]
    found = []
    for name in cfg.pipeline.datasets:
        results = dataset_results(name, layout_of(cfg, name), studies)
        if not results.scores:
            print(f"note: {name} has no scores yet ({layout_of(cfg, name).scores}); left out")
            continue
        missing = [s for s in studies if s not in results.studies]
        if missing:
            print(f"note: {name}: no {', '.join(missing)} study output yet")
        found.append(results)
    if not found:
        raise StageError("no dataset of pipeline.datasets has scores yet: run `dvc repro` (or the score stage) first")
    baseline = f"{cfg.pipeline.baseline.method}-{cfg.pipeline.baseline.aligner}"
    facts = page_facts(found, strongest=baseline, sift=f"{cfg.pipeline.baseline.method}-sift")
    page = cfg.results_page
    write_json_atomic(resolve_path(page.facts), facts)
    write_text_atomic(resolve_path(page.markdown), page_markdown(facts, found))
    readme = resolve_path(page.readme)
    try:
        write_text_atomic(readme, replace_block(readme.read_text(), answer_markdown(facts)))
    except ValueError as exc:
        raise StageError(f"{readme}: {exc}") from None
    print(f"results page -> {page.markdown}, {page.facts}; the answer -> {page.readme}")


main = stage_main(run)

if __name__ == "__main__":
    main()
