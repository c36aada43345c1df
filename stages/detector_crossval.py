"""Stage `detector_crossval`: each fold's detector against its method's masks on the images it never trained on.

``python -m stages.detector_crossval dataset=<d>`` covers every method of the roster (or the one picked with
``+method=``) and every seed of ``pipeline.seeds`` whose models exist (a missing one is a printed note; none at all
is one line). Writes ``<results>/<dataset>/studies/detector_crossval.{json,md}`` (``layout.studies``; the name is
``studies.detector_crossval.name``): per method, seed and condition label, the pooled COCO mAP over the held-out
images (at most ``studies.detector_crossval.max_images_per_fold`` per fold), beside the training's own validation
mAP. The work is ``landmarks.evaluate.studies.detector_crossval``; the detector is built as the infer stage builds it.
"""

from __future__ import annotations

import dataclasses
import functools
import json

import torch
from omegaconf import DictConfig
from tqdm import tqdm

from landmarks.artifacts.atomic import write_json_atomic, write_text_atomic
from landmarks.artifacts.commands import dataset_args
from landmarks.artifacts.errors import require
from landmarks.artifacts.rectified import Rectified, read_provenance
from landmarks.detect.detector import load_detector
from landmarks.detect.train_folds import load_masks, training_samples
from landmarks.evaluate.studies.detector_crossval import CrossvalSettings, crossval_row, markdown
from stages.cli import StageError, layout_of, selected_methods, stage_main, task_overrides
from stages.detector_glue import detector_spec


def progress_bar(desc: str):
    """``progress(n)`` for the library: a tqdm bar of ``n`` images, closed after the last."""
    def start(n: int):
        bar = tqdm(total=n, desc=desc, unit="image", leave=False)

        def step() -> None:
            bar.update()
            if bar.n >= n:
                bar.close()
        return step
    return start


def fold_model(spec, models, stem, train: str, fold: int):
    """The trained detector of ``fold`` (``<models>/<stem(fold)>.pt``), built as the infer stage builds it."""
    return load_detector(spec, models / f"{stem(fold)}.pt", train)


def run(cfg: DictConfig) -> None:
    study = cfg.studies.detector_crossval
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified, dataset_args(task_overrides(), cfg.dataset.name))
    torch.set_num_threads(int(study.threads))
    settings = CrossvalSettings(float(study.min_score), float(study.mask_threshold), str(study.precision),
                                None if study.max_images_per_fold is None else int(study.max_images_per_fold))
    spec, methods, seeds = detector_spec(cfg), selected_methods(cfg), [int(s) for s in cfg.pipeline.seeds]
    folds = [f.index for f in rect.folds]
    results: dict[str, dict[str, dict]] = {}
    notes: list[str] = []
    for method in methods:
        fold_masks = None  # seed-free: read once per method, when a seed has models
        for seed in seeds:
            models = layout.for_seed(seed).model_of(method)
            train = rect.command("stages.train", f"+method={method}", f"seed={seed}")
            if not models.is_dir():
                notes.append(f"{method} seed {seed}: no models")
                print(f"note: {method} seed {seed}: no models ({models}); left out (`{train}` trains them)")
                continue
            rect.check_made_from(models, read_provenance(models), train)
            trained = json.loads(require(models / layout.names["metrics"], train, dvc=False).read_text())
            if fold_masks is None:
                fold_masks = [load_masks(layout.masks_of(method) / f"{layout.fold(k)}.json", rect) for k in folds]
            seeded = dataclasses.replace(spec, seed=seed)
            row = crossval_row(
                fold_masks, folds, rect.record_by_id, rect.conditions or {}, trained, settings,
                samples=lambda masks: training_samples(rect, masks),
                model_of=functools.partial(fold_model, seeded, models, layout.fold, train),
                progress=progress_bar(f"{method} seed {seed}"))
            results.setdefault(method, {})[str(seed)] = row
            held, own = (row["all"] or {}).get("segm_map"), row["own_validation"]["metrics"]["segm_map"]
            print(f"{method} seed {seed}: {row['n_images']} held-out images"
                  + (f", mask mAP {held:.3f}" if held is not None else "")
                  + f"; own validation {row['own_validation']['n_images']} images"
                  + (f", mask mAP {own:.3f}" if own is not None else ""))
    if not results:
        raise StageError(f"no trained detectors of {', '.join(methods)} for seeds {seeds} under "
                         f"{layout.root / layout.names['seeds']}; run `python -m stages.train` first "
                         f"(e.g. `{rect.command('stages.train', f'+method={methods[0]}', f'seed={seeds[0]}')}`)")
    rect.check_unchanged()  # a rectify meanwhile: publish nothing
    name = str(study.name)
    doc = {"dataset": cfg.dataset.name, "n_folds": len(folds), "settings": dataclasses.asdict(settings),
           "methods": results, "left_out": notes}
    write_json_atomic(layout.studies / f"{name}.json", doc)
    write_text_atomic(layout.studies / f"{name}.md", markdown(cfg.dataset.name, results, len(folds), notes))
    print(f"{name} -> {layout.studies / name}.{{json,md}}")


main = stage_main(run)

if __name__ == "__main__":
    main()
