"""Stage `rectify`: load a dataset, split it, undistort and resize every image to the working resolution.

Writes ``<results>/<dataset>/rectified/``: images/<id>.png (working resolution), labels/<id>.png (ground-truth
object labels, synthetic world only), records.csv, pairs.csv (gt_px at the evaluation width), folds.json, meta.json.
Where the dataset's images have condition labels (the loader's own, or ``dataset.conditions``: a rule of the time,
see landmarks.data.conditions), records.csv gets a ``condition`` column and pairs.csv ``map_condition``,
``query_condition``, ``condition`` ("<map>-<query>", e.g. night-day) and ``cross`` (the two differ).
"""

from __future__ import annotations

import sys

from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from landmarks.artifacts.atomic import atomic_dir
from landmarks.artifacts.rectified import write_rectified
from landmarks.data.records import Dataset
from landmarks.data.rectify_dataset import calibration_from, plan_rectify, rectify_params
from stages.cli import StageError, layout_of, resolve_path, stage_main


def load_dataset(cfg: DictConfig) -> Dataset:
    loader = OmegaConf.to_container(cfg.dataset.loader, resolve=True)
    if "root" in loader:
        loader["root"] = str(resolve_path(loader["root"]))
    return instantiate(loader)


def run(cfg: DictConfig) -> None:
    params = rectify_params(OmegaConf.to_container(cfg.rectify, resolve=True))
    raw = cfg.dataset.get("calibration")
    calibration = calibration_from(OmegaConf.to_container(raw, resolve=True) if isinstance(raw, DictConfig) else raw)
    layout = layout_of(cfg)
    dataset = load_dataset(cfg)
    for warning in dataset.meta.get("warnings", []):
        print(f"warning: {warning}", file=sys.stderr)
    try:
        split = instantiate(cfg.dataset.split)
    except InstantiationException as exc:  # a bad split value: name the key
        raise StageError(f"dataset.split: {exc.__cause__ or exc}") from None
    rule = cfg.dataset.get("conditions")
    plan = plan_rectify(dataset, split, params, calibration, instantiate(rule) if rule else None)
    with atomic_dir(layout.rectified) as out:
        identity, image_warnings = write_rectified(out, plan, source=cfg.dataset.loader.get("root"), n_jobs=cfg.n_jobs)
    for warning in image_warnings:
        print(f"warning: {warning}", file=sys.stderr)
    size = plan.size
    print(f"rectified {len(dataset.records)} images of {dataset.name} to {size[0]}x{size[1]} -> {layout.rectified} "
          f"(identity {identity})")


main = stage_main(run)

if __name__ == "__main__":
    main()
