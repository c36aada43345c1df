"""Stage `pretrain`: the pooled start of each dataset's detectors (issue 19), leave that dataset out.

``python -m stages.pretrain [dataset=<target>] [+method=<m>] [seed=<s>]``: for every target dataset, mask method and
seed, named on the command line or else every one of ``pipeline.datasets``, ``pipeline.methods`` and
``pipeline.seeds`` (DVC runs it once for the whole sweep: one process, not one per triple). With ``train.start:
imagenet`` (the default) it writes only a marker (``metrics.json``: no pooled model) into each pooled folder
``<results>/pooled/<target>/seeds/<seed>/models/<method>``. With ``train.start: pooled`` it trains one detector on
the masks of every ``train.pooled_sources`` dataset but the target (``landmarks.detect.pooled``) and writes
``pooled.pt`` and ``metrics.json`` there; when the folder already holds the model of the same inputs (the digest of
the sources' mask files and the training settings) it does nothing. The train stage then starts the target's folds
from it.
"""

from __future__ import annotations

import dataclasses

from omegaconf import DictConfig, OmegaConf

from landmarks.artifacts.commands import dataset_args, no_detector_line
from landmarks.artifacts.errors import require
from landmarks.artifacts.rectified import Rectified
from landmarks.data.records import DataError
from landmarks.detect.start_marker import write_marker
from stages.cli import StageError, layout_of, resolve_path, selected_methods, stage_main, task_overrides
from stages.detector_glue import detector_spec


def targets(cfg: DictConfig) -> list[tuple[str, int]]:
    """The (target dataset, seed) pairs of this run: the command line's ``dataset=`` and ``seed=`` where given, else
    every one of ``pipeline.datasets`` (when the run's dataset is one of them) and of ``pipeline.seeds``."""
    named = {o.lstrip("+~").split("=", 1)[0] for o in task_overrides()}
    own = cfg.dataset.name
    datasets = [own] if "dataset" in named or own not in cfg.pipeline.datasets else list(cfg.pipeline.datasets)
    seeds = [int(cfg.seed)] if "seed" in named else [int(s) for s in cfg.pipeline.seeds]
    return [(dataset, seed) for dataset in datasets for seed in seeds]


def sources_of(cfg: DictConfig, target: str) -> list:
    """The target's sources, each with its rectified images; a missing one: one line naming it and its command."""
    from landmarks.detect.pooled import PooledSource, pooled_sources

    out = []
    for name in pooled_sources(target, list(cfg.train.pooled_sources)):
        layout = layout_of(cfg, dataset=name)
        args = dataset_args(task_overrides(), name, own=False)  # a dataset of pipeline.datasets: a conf/dataset option
        try:
            require(layout.rectified, f"python -m stages.rectify {args}", dvc=False)
            source = PooledSource(name, layout, Rectified.open(layout.rectified, args))
        except DataError as exc:
            raise StageError(f"pooled source {name}: {exc}") from None
        out.append(source)
    return out


def run(cfg: DictConfig) -> None:
    if cfg.get("method") is not None and cfg.method.impl is None:
        raise StageError(no_detector_line(cfg.method.name, cfg.pipeline.methods))
    if cfg.train.start not in ("imagenet", "pooled"):
        raise StageError(f"train.start={cfg.train.start!r}: not one of imagenet, pooled")
    for dataset, seed in targets(cfg):
        target = layout_of(cfg, dataset=dataset, seed=seed)
        metrics_name = target.names["metrics"]
        for method in selected_methods(cfg):
            folder = target.pooled_model_of(method)
            if cfg.train.start == "imagenet":
                write_marker(folder, metrics_name)
                print(f"{dataset} {method} seed {seed}: train.start=imagenet, no pooled model ({folder})")
            else:
                pretrain_pooled(cfg, dataset, seed, method, folder, metrics_name)


def pretrain_pooled(cfg: DictConfig, target: str, seed: int, method: str, folder, metrics_name: str) -> None:
    """``train.start: pooled``: train (or keep, when its inputs' digest is recorded) one pooled detector. Its
    imports (torch) are here: the default path above, run on every `dvc repro`, writes a marker only."""
    import torch

    from landmarks.detect.pooled import pooled_digest, recorded_digest, train_pooled
    from landmarks.detect.train_folds import TrainingFailed, TrainingSettings
    from landmarks.detect.weights import WeightsError

    torch.set_num_threads(int(cfg.train.threads))
    settings = TrainingSettings.of(OmegaConf.to_container(cfg.train, resolve=True),
                                   OmegaConf.to_container(cfg.model, resolve=True), seed,
                                   resolve_path(cfg.train.checkpoints))
    sources = sources_of(cfg, target)
    if not sources:
        raise StageError(f"train.pooled_sources={list(cfg.train.pooled_sources)}: no source but the target "
                         f"{target}")
    try:
        digest = pooled_digest(sources, method, settings)
    except DataError as exc:
        raise StageError(str(exc)) from None
    if recorded_digest(folder, metrics_name) == digest:
        print(f"{method}: pooled model of {target} seed {seed} up to date ({folder}, digest {digest})")
        return
    try:
        spec = dataclasses.replace(detector_spec(cfg), seed=seed)
        metrics = train_pooled(target, sources, method, spec, settings, folder, metrics_name)
    except (WeightsError, TrainingFailed) as exc:
        raise StageError(str(exc)) from None
    f = metrics["final"]
    print(f"{method}: pooled model of {target} seed {seed} from {metrics['n_images']} images, "
          f"{metrics['n_train']} train / {metrics['n_val']} val, epoch {metrics['model_epoch']}, "
          f"segm mAP {f.get('segm_map', float('nan')):.3f} ({folder})")


main = stage_main(run)

if __name__ == "__main__":
    main()
