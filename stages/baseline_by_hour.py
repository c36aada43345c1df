"""Stage `baseline_by_hour`: the baseline aligners against the map traversal, per query traversal (its hour and light
condition) and per same / cross condition (``landmarks.evaluate.studies.baseline_by_hour``).

Reads the rectified artifact (every traversal's images at the evaluation width, ``Rectified.eval_image``, as the
align stage reads them; every pair of ``pairs.csv`` with its ground truth, not only the evaluation pairs) and aligns
each pair with every aligner of ``studies.baseline_by_hour.aligners`` (each composed from its conf/aligner/ file as
the align stage composes it), ``n_jobs`` joblib workers over the places. Writes ``<layout.studies>/<name>.json`` and
``<name>.md``. The synthetic world by default; another world is rectified into results of its own first
(``dataset.loader.seed=1 pipeline.results=...`` for both stages).
"""

from __future__ import annotations

from omegaconf import DictConfig

from landmarks.artifacts import Combination
from landmarks.artifacts.atomic import write_json_atomic, write_text_atomic
from landmarks.artifacts.commands import dataset_args
from landmarks.artifacts.rectified import Rectified
from landmarks.evaluate.errors import scale_px
from landmarks.evaluate.studies.baseline_by_hour import align_by_place, by_hour, by_hour_markdown, places_every
from stages.cli import build_component, component, layout_of, stage_main, task_overrides


def run(cfg: DictConfig) -> None:
    study = cfg.studies.baseline_by_hour
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified, dataset_args(task_overrides(), cfg.dataset.name))
    method = cfg.pipeline.baseline.method
    aligners = {Combination(method, a).name: build_component(component(cfg, "aligner", a).impl)
                for a in study.aligners}
    place_of = {r.image_id: r.place for r in rect.records}
    pairs = places_every(rect.pairs, place_of, int(study.every))
    rect.file_digests  # noqa: B018 -- read once here, so that every worker's copy carries it
    errors = align_by_place(rect, pairs, place_of, aligners, n_jobs=int(cfg.n_jobs), desc=study.name)
    width = float(rect.meta["eval_width"])
    result = by_hour(errors, pairs, rect.records, rect.conditions,
                     threshold_px=scale_px(float(study.failure_px), width, float(study.reference_width)),
                     failure_px=float(study.failure_px), reference_width=float(study.reference_width), width=width,
                     dataset=rect.meta["dataset"])
    rect.check_unchanged()
    md = by_hour_markdown(result)
    out = layout.studies / study.name
    write_json_atomic(out.with_suffix(".json"), result.to_dict())
    write_text_atomic(out.with_suffix(".md"), md)
    for g in result.groups:
        print(f"{g.label:>16}: " + "; ".join(f"{n} {s.mean_error_px:.1f} / {s.median_error_px:.1f} px, "
                                             f"{100 * s.failure_rate:.1f} % failures" for n, s in g.summaries.items()))
    print(f"baseline_by_hour -> {out}.json, .md: {result.n_pairs} pairs of {result.n_places} places, "
          f"{', '.join(aligners)}")


main = stage_main(run)

if __name__ == "__main__":
    main()
