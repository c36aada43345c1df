"""Stage `detector_labels`: the synthetic world's detectors and masks against the world's own static instances.

``python -m stages.detector_labels [dataset=synthetic]`` covers every method of the roster (or the one picked with
``+method=``): its masks once, and its detections (the infer stage's) for every seed of ``pipeline.seeds`` that has
them (a missing one is a printed note; none at all is one line, as is a dataset without label images). Writes
``<results>/<dataset>/studies/detector_labels.{json,md}`` (``layout.studies``; the name is
``studies.detector_labels.name``): COCO mAP, instance recall, shares of area on static and dynamic structure, per
method, seed and light condition. The work is ``landmarks.evaluate.studies.detector_labels``.
"""

from __future__ import annotations

import dataclasses

from omegaconf import DictConfig
from tqdm import tqdm

from landmarks.artifacts.atomic import write_json_atomic, write_text_atomic
from landmarks.artifacts.commands import dataset_args
from landmarks.artifacts.detections import load_detections
from landmarks.artifacts.rectified import Rectified
from landmarks.detect.train_folds import load_masks
from landmarks.evaluate.studies.detector_labels import (
    LabelSettings,
    evaluation_detections,
    label_scores,
    markdown,
    mask_detections,
)
from landmarks.masks.quality import MIN_INSTANCE_FRACTION
from stages.cli import StageError, layout_of, selected_methods, stage_main, task_overrides


def scored(rect: Rectified, detections: dict, settings: LabelSettings, desc: str) -> dict:
    """``label_scores`` of ``detections`` with a tqdm bar over their images (one label image read per image)."""
    with tqdm(total=len(detections), desc=desc, unit="image", leave=False) as bar:
        def labels_of(image_id: str):
            bar.update()
            return rect.labels(image_id)
        return label_scores(detections, labels_of, rect.conditions or {}, rect.eval_shape, settings)


def run(cfg: DictConfig) -> None:
    study = cfg.studies.detector_labels
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified, dataset_args(task_overrides(), cfg.dataset.name))
    if not rect.has_labels():
        raise StageError(f"{layout.rectified}: no label images (only the synthetic world has them): "
                         f"{cfg.dataset.name}'s detectors cannot be scored against a world's labels")
    settings = LabelSettings(float(study.max_area_fraction),
                             None if study.max_mask_images is None else int(study.max_mask_images))
    methods, seeds = selected_methods(cfg), [int(s) for s in cfg.pipeline.seeds]
    results: dict[str, dict] = {}
    notes: list[str] = []
    eval_ids = {f.index: rect.fold_eval_image_ids(f) for f in rect.folds}
    for method in methods:
        found = {}
        for seed in seeds:
            folder = layout.for_seed(seed).detections_of(method)
            if not folder.is_dir():
                notes.append(f"{method} seed {seed}: no detections")
                print(f"note: {method} seed {seed}: no detections ({folder}); left out "
                      f"(`{rect.command('stages.infer', f'+method={method}', f'seed={seed}')}` makes them)")
                continue
            detections = evaluation_detections(load_detections(folder, rect), eval_ids)
            found[str(seed)] = scored(rect, detections, settings, f"{method} seed {seed}")
            print(f"{method} seed {seed}: {line(found[str(seed)]['all'])}")
        if not found:
            continue
        fold_masks = [load_masks(layout.masks_of(method) / f"{layout.fold(f.index)}.json", rect) for f in rect.folds]
        masks = scored(rect, mask_detections(fold_masks, rect.record_by_id, rect.eval_shape, settings.max_mask_images),
                       settings, f"{method} masks")
        print(f"{method} masks: {line(masks['all'])}")
        results[method] = {"masks": masks, "detector": found}
    if not results:
        raise StageError(f"no detections of {', '.join(methods)} for seeds {seeds} under "
                         f"{layout.root / layout.names['seeds']}; run `python -m stages.infer` first (e.g. "
                         f"`{rect.command('stages.infer', f'+method={methods[0]}', f'seed={seeds[0]}')}`)")
    rect.check_unchanged()  # a rectify meanwhile: publish nothing
    name = str(study.name)
    doc = {"dataset": cfg.dataset.name, "settings": {**dataclasses.asdict(settings),
                                                      "min_area_fraction": MIN_INSTANCE_FRACTION},
           "methods": results, "left_out": notes}
    write_json_atomic(layout.studies / f"{name}.json", doc)
    write_text_atomic(layout.studies / f"{name}.md", markdown(cfg.dataset.name, results, notes))
    print(f"{name} -> {layout.studies / name}.{{json,md}}")


def line(s: dict) -> str:
    """One printed line of a row's scores over all its images."""
    def fmt(v) -> str:
        return "-" if v is None else f"{v:.3f}"
    return (f"{s['n_images']} images, mask mAP {fmt(s.get('segm_map'))}, instance recall {fmt(s.get('recall'))}, "
            f"area on static {fmt(s.get('on_static'))}")


main = stage_main(run)

if __name__ == "__main__":
    main()
