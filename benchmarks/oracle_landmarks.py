"""A detector trained on the synthetic world's own static instances, its detections handed to the landmark aligners:
how far the world's labels as training targets take them (the expensive half of the ceiling study).

    python -m benchmarks.oracle_landmarks [--aligners steered sift_masked fused] [--like autodidact64] \
        [pipeline.results=/path/to/results ...]

The instances themselves as detections (no detector) are the ``ceiling`` stage's (``python -m stages.ceiling``,
``landmarks.evaluate.studies.ceiling``: ``studies/ceiling.{json,md}``). Here they are training targets instead: on
the training images a mask method used (``--like``'s masks, so the same images), the static instances
(``landmarks.detect.world_labels.static_instances``, with the stage's ``studies.ceiling`` area limits) are written as
the masks of method ``worldtrained``, a detector is trained on them and run on the evaluation images by the train and
infer stages' library calls (the configured ``train``, ``model``, ``infer`` and seed), and the aligners use its
detections through the ceiling study's loop (``align_with``), written as the align stage's tables
``<results>/synthetic/seeds/<seed>/alignment/worldtrained-<aligner>.csv`` (no stage reads them: ``worldtrained`` is
not a mask method) and compared, per condition, with the study's references (``ceiling_figures``).
"""

from __future__ import annotations

import argparse

from omegaconf import OmegaConf
from tqdm import tqdm

from benchmarks import add_overrides, parse_args
from landmarks.align.pairs import alignment_line
from landmarks.artifacts.alignments import load_runs, write_alignment
from landmarks.artifacts.atomic import atomic_dir, write_json_atomic
from landmarks.artifacts.detections import load_detections
from landmarks.artifacts.layout import Combination
from landmarks.artifacts.rectified import IMAGES_DIR, PROVENANCE_JSON, Rectified
from landmarks.data.synthetic import is_static
from landmarks.detect.infer_folds import InferenceSettings, detect_method
from landmarks.detect.train_folds import TrainingSettings, load_masks, train_method
from landmarks.detect.world_labels import static_instances
from landmarks.evaluate.settings import ScoreSettings
from landmarks.evaluate.studies.ceiling import align_with, ceiling_figures, with_alignments
from landmarks.masks.coco import to_coco
from stages.cli import aligner_settings_hash, build_component, component, compose_config, layout_of, resolve_path
from stages.detector_glue import detector_spec

METHOD = "worldtrained"


def trained_detections(cfg, layout, rect: Rectified, like: str, min_area: float, max_area: float) -> dict:
    """Train a detector on the static instances of ``like``'s training images, detect with it; its detections."""
    import torch

    with atomic_dir(layout.masks_of(METHOD)) as out:
        for fold in rect.folds:
            stem = layout.fold(fold.index)
            ids = sorted(load_masks(layout.masks_of(like) / f"{stem}.json", rect))
            w, h = rect.meta["working_size"]
            masks = {i: static_instances(rect.labels(i), is_static, (h, w), min_area, max_area)
                     for i in tqdm(ids, desc=f"world masks fold {fold.index}", leave=False)}
            doc = to_coco(masks, {i: f"{IMAGES_DIR}/{i}.png" for i in ids},
                          info={"method": METHOD, "fold": fold.index, "rectified": rect.identity})
            write_json_atomic(out / f"{stem}.json", doc)
        write_json_atomic(out / PROVENANCE_JSON, {"rectified": rect.identity})
    torch.set_num_threads(int(cfg.train.threads))
    settings = TrainingSettings.of(OmegaConf.to_container(cfg.train, resolve=True),
                                   OmegaConf.to_container(cfg.model, resolve=True), cfg.seed,
                                   resolve_path(cfg.train.checkpoints))
    for fold, r in train_method(layout, rect, METHOD, detector_spec(cfg), settings).items():
        print(f"{METHOD} {fold}: {r['n_train']} train / {r['n_val']} val images, validation mAP box "
              f"{r['final'].get('bbox_map', float('nan')):.3f} / mask {r['final'].get('segm_map', float('nan')):.3f}",
              flush=True)
    i = cfg.infer
    torch.set_num_threads(int(i.threads))
    inference = InferenceSettings(float(i.min_score), float(i.max_area_fraction), float(i.mask_threshold),
                                  str(i.precision))
    print(detect_method(layout, rect, METHOD, detector_spec(cfg), inference).line(METHOD), flush=True)
    return load_detections(layout.detections_of(METHOD), rect)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--aligners", nargs="+", help="default: studies.ceiling.aligners")
    parser.add_argument("--like", default="autodidact64", help="the method whose training images to use")
    add_overrides(parser)
    args = parse_args(parser)
    with compose_config(["dataset=synthetic", *args.overrides]) as cfg:
        study = cfg.studies.ceiling
        names = args.aligners or [str(a) for a in study.aligners]
        aligners = {a: build_component(component(cfg, "aligner", a).impl) for a in names}
        layout = layout_of(cfg)
        rect = Rectified.open(layout.rectified)
        if not rect.has_labels():
            raise SystemExit(f"{layout.rectified}: no label images (only the synthetic world has them)")
        base = str(cfg.pipeline.baseline.method)
        refs = [Combination(base, str(a)) for a in dict.fromkeys(study.references)]
        runs = load_runs(layout, rect, refs, [cfg.seed], {r.name: aligner_settings_hash(cfg, r.aligner) for r in refs})
        detections = trained_detections(cfg, layout, rect, args.like, float(study.min_area_fraction),
                                        float(study.max_area_fraction))
        frames = align_with(rect, aligners, detections, METHOD)
    for a in names:
        out, _ = write_alignment(layout, Combination(METHOD, a), frames[f"{METHOD}-{a}"])
        print(alignment_line(f"{METHOD}-{a}", frames[f"{METHOD}-{a}"], out), flush=True)
    score = ScoreSettings.from_dict(OmegaConf.to_container(cfg.score, resolve=True))
    figures = ceiling_figures(with_alignments(runs, frames, [p.pair_id for p in rect.eval_pairs]), list(frames),
                              [r.name for r in refs], threshold_px=score.threshold_at(float(rect.meta["eval_width"])),
                              **score.bootstrap)
    for name in frames:
        for cond, f in figures.combinations[name].items():
            minus = "; ".join(f"minus {ref} {iv.estimate:+.2f} [{iv.low:+.2f}, {iv.high:+.2f}]"
                              for ref, iv in f.minus.items())
            print(f"{name} {cond} ({f.n_pairs} pairs): {f.mean_error_px:.2f} px mean, {f.median_error_px:.2f} median, "
                  f"{100 * f.failure_rate:.1f} % failures; {minus}")


if __name__ == "__main__":
    main()
