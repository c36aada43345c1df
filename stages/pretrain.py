"""Stage `pretrain`: the pooled start of a dataset's detectors (issue 19), leave this dataset out.

``python -m stages.pretrain dataset=<target> +method=<m> seed=<s>``. With ``train.start: imagenet`` (the default)
it writes only a marker (``metrics.json``: no pooled model) into the pooled folder
``<results>/pooled/<target>/seeds/<seed>/models/<method>`` and ends. With ``train.start: pooled`` it trains one
detector on the masks of every ``train.pooled_sources`` dataset but the target (``landmarks.detect.pooled``) and
writes ``pooled.pt`` and ``metrics.json`` there; when the folder already holds the model of the same inputs (the
digest of the sources' mask files and the training settings) it does nothing. The train stage then starts the
target's folds from it.
"""

from __future__ import annotations

from omegaconf import DictConfig, OmegaConf

from landmarks.artifacts.commands import dataset_args, no_detector_line
from landmarks.artifacts.errors import require
from landmarks.artifacts.rectified import Rectified
from landmarks.data.records import DataError
from landmarks.detect.start_marker import write_marker
from stages.cli import StageError, layout_of, resolve_path, selected_methods, stage_main, task_overrides
from stages.detector_glue import detector_spec


def sources_of(cfg: DictConfig, method: str) -> list:
    """The target's sources, each with its rectified images; a missing one: one line naming it and its command."""
    from landmarks.detect.pooled import PooledSource, pooled_sources

    out = []
    for name in pooled_sources(cfg.dataset.name, list(cfg.train.pooled_sources)):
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
    target = layout_of(cfg)
    metrics_name = target.names["metrics"]
    for method in selected_methods(cfg):
        folder = target.pooled_model_of(method)
        if cfg.train.start == "imagenet":
            write_marker(folder, metrics_name)
            print(f"{method}: train.start=imagenet, no pooled model ({folder})")
            continue
        if cfg.train.start != "pooled":
            raise StageError(f"train.start={cfg.train.start!r}: not one of imagenet, pooled")
        pretrain_pooled(cfg, method, folder, metrics_name)


def pretrain_pooled(cfg: DictConfig, method: str, folder, metrics_name: str) -> None:
    """``train.start: pooled``: train (or keep, when its inputs' digest is recorded) one pooled detector. Its
    imports (torch) are here: the default path above, run on every `dvc repro`, writes a marker only."""
    import torch

    from landmarks.detect.pooled import pooled_digest, recorded_digest, train_pooled
    from landmarks.detect.train_folds import TrainingFailed, TrainingSettings
    from landmarks.detect.weights import WeightsError

    torch.set_num_threads(int(cfg.train.threads))
    settings = TrainingSettings.of(OmegaConf.to_container(cfg.train, resolve=True),
                                   OmegaConf.to_container(cfg.model, resolve=True), cfg.seed,
                                   resolve_path(cfg.train.checkpoints))
    sources = sources_of(cfg, method)
    if not sources:
        raise StageError(f"train.pooled_sources={list(cfg.train.pooled_sources)}: no source but the target "
                         f"{cfg.dataset.name}")
    try:
        digest = pooled_digest(sources, method, settings)
    except DataError as exc:
        raise StageError(str(exc)) from None
    if recorded_digest(folder, metrics_name) == digest:
        print(f"{method}: pooled model of {cfg.dataset.name} up to date ({folder}, digest {digest})")
        return
    try:
        metrics = train_pooled(cfg.dataset.name, sources, method, detector_spec(cfg), settings, folder,
                               metrics_name)
    except (WeightsError, TrainingFailed) as exc:
        raise StageError(str(exc)) from None
    f = metrics["final"]
    print(f"{method}: pooled model of {cfg.dataset.name} from {metrics['n_images']} images, "
          f"{metrics['n_train']} train / {metrics['n_val']} val, epoch {metrics['model_epoch']}, "
          f"segm mAP {f.get('segm_map', float('nan')):.3f} ({folder})")


main = stage_main(run)

if __name__ == "__main__":
    main()
