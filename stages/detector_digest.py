"""Stage `detector_digest`: one small file whose bytes change exactly when a trained detector or its detections do.

The detector studies (detector_crossval, detector_labels) read the models and detections of every seed of
``pipeline.seeds``. A DVC dependency list cannot name a folder per item of a list variable, and the seeds folder
that holds them also holds the alignments, which change with any aligner. So this stage depends on the seeds
folder (it runs, in a second or two, whenever anything there changes) and writes
``<results>/<dataset>/<layout.detector_digest>``: for every method and seed, the sha256 of its models folder and of
its detections folder (null where there is none). The studies depend on this file instead of the seeds folder: a
new alignment leaves its bytes, and them cached.
"""

from __future__ import annotations

from omegaconf import DictConfig

from landmarks.artifacts.atomic import write_json_atomic
from landmarks.artifacts.folder_digest import folder_digest
from stages.cli import layout_of, selected_methods, stage_main


def run(cfg: DictConfig) -> None:
    layout = layout_of(cfg)
    doc = {}
    for seed in [int(s) for s in cfg.pipeline.seeds]:
        seeded = layout.for_seed(seed)
        doc[str(seed)] = {method: {"models": folder_digest(seeded.model_of(method)),
                                   "detections": folder_digest(seeded.detections_of(method))}
                          for method in selected_methods(cfg)}
    write_json_atomic(layout.detector_digest, doc)
    print(f"detector_digest: {sum(len(m) for m in doc.values())} detectors -> {layout.detector_digest}")


main = stage_main(run)

if __name__ == "__main__":
    main()
