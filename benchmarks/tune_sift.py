"""Tune the SIFT baseline on the real data sets: error and speed of each variant, and the sign convention check.

    python -m benchmarks.tune_sift [--variants default,study-ratio] [--datasets planetarium,stromovka] [--limit N]
                                   [--data ../shared/data] [key=value ...]

Each data set is the pipeline's: conf/dataset/<name>.yaml composed with the overrides as a stage composes it
(``stages.cli.compose_config``), its loader's images and pairs split into folds as the rectify stage splits them (the
pairs a fold evaluates; with PlaceFolds every pair), each image resized to the working width (rectify.width,
INTER_AREA) and brought down the pyramid (rectify.pyramid_levels) to the evaluation width, the ground truth scaled
alike (``landmarks.data.rectify_dataset.plan_rectify``). ``--data DIR`` reads each set from DIR/<name> instead of
its conf's ``dataset.loader.root``. On ../shared/data (its README): 1024 x 384 images, evaluated at 320 x 120;
- planetarium: 5 places x 12 visits; every pair of visits i < j of a place (330 pairs): map = visit i,
  query = visit j, gt = angles[place][j] - angles[place][i];
- stromovka: map season_00/N, query season_01/N, gt = dx of line N of season_01/displacements.txt minus
  season_00's (zero) (101 pairs).

Prints per variant and data set: mean / median absolute error (px at the evaluation width, 320), failure rate
(error > score.failure_px, 70 px at 320 wide), undecided count and seconds per pair (aligner call: extraction +
matching + voting). Then checks the sign of the ground truth: the default variant's estimates must agree with +gt,
not -gt.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from benchmarks import add_overrides, parse_args
from landmarks.align.sift import SiftAligner
from landmarks.data.rectify import pyramid_down, rectify_image
from landmarks.data.rectify_dataset import calibration_from, plan_rectify, rectify_labels, rectify_params
from stages.cli import component, compose_config, resolve_path
from stages.rectify import load_dataset

REAL_SETS = ("planetarium", "stromovka")


@dataclass
class EvalSet:
    """A data set's evaluated pairs at the evaluation width, as the pipeline pairs and rectifies them."""

    name: str
    images: dict[str, np.ndarray]  # image id -> RGB at the evaluation width
    pairs: list[tuple[str, str, float]]  # (map id, query id, gt px at the evaluation width), in pair-id order
    places: np.ndarray  # each pair's query place (0-based, path order)
    fail_px: float  # score.failure_px at the evaluation width
    subsets: dict[str, np.ndarray] = field(default_factory=dict)  # subset name -> bool mask over pairs
    labels: dict[str, np.ndarray] | None = None  # image id -> label image at the working size (synthetic world)


def failure_px(cfg: DictConfig, eval_width: int) -> float:
    """The failure threshold (score.failure_px, stated at score.reference_width) at ``eval_width``."""
    return float(cfg.score.failure_px) * eval_width / float(cfg.score.reference_width)


def sift_settings(cfg: DictConfig, aligner: str = "sift") -> dict:
    """``SiftAligner`` keyword arguments of the composed conf/aligner/<aligner>.yaml (sift: the baseline, sift_study:
    the study's), resolved as the stages resolve them."""
    impl = OmegaConf.to_container(component(cfg, "aligner", aligner).impl, resolve=True)
    impl.pop("_target_")
    return impl


def evaluation_set(cfg: DictConfig, limit: int = 0, spread: bool = False) -> EvalSet:
    """The composed dataset's evaluated pairs and their images at the evaluation width: its loader, split and
    rectification as the rectify stage has them (without writing anything). ``limit``: only the first ``limit``
    pairs (0: all), or with ``spread`` that many spread evenly over them. Where the dataset has label images (the
    synthetic world), ``labels`` holds each image's at the working size, as the rectified artifact stores them."""
    params = rectify_params(OmegaConf.to_container(cfg.rectify, resolve=True))
    raw = cfg.dataset.get("calibration")
    calibration = calibration_from(OmegaConf.to_container(raw, resolve=True) if isinstance(raw, DictConfig) else raw)
    dataset = load_dataset(cfg)
    plan = plan_rectify(dataset, instantiate(cfg.dataset.split), params, calibration)
    evaluated = sorted(pid for fold in plan.folds for pid in fold.eval_pair_ids)
    if limit and spread:
        evaluated = [evaluated[i] for i in np.unique(np.linspace(0, len(evaluated) - 1, limit).round().astype(int))]
    elif limit:
        evaluated = evaluated[:limit]
    table = plan.pairs.set_index("pair_id").loc[evaluated]
    images: dict[str, np.ndarray] = {}
    labels: dict[str, np.ndarray] | None = {} if dataset.read_labels is not None else None
    for image_id in (i for r in table.itertuples() for i in (r.map_id, r.query_id)):
        if image_id not in images:
            working = rectify_image(dataset.read_image(image_id), plan.size, plan.calibration)
            images[image_id] = pyramid_down(working, params.pyramid_levels)
            if labels is not None:
                labels[image_id] = rectify_labels(dataset.read_labels(image_id), plan.size)
    pairs = [(r.map_id, r.query_id, float(r.gt_px)) for r in table.itertuples()]
    places = np.array([dataset.record(q).place for _, q, _ in pairs], int)
    return EvalSet(dataset.name, images, pairs, places, failure_px(cfg, plan.eval_width), labels=labels)


def dataset_overrides(name: str, data: Path | None, overrides: list[str]) -> list[str]:
    """The overrides that compose data set ``name``: ``dataset=<name>``, its root in ``data`` when given, the rest."""
    root = [f"dataset.loader.root={(data / name).resolve()}"] if data is not None else []
    return [f"dataset={name}", *root, *overrides]


def missing_root(cfg: DictConfig) -> str | None:
    """One line where the composed dataset's folder is not there (the script is then skipped, not failed)."""
    root = cfg.dataset.loader.get("root")
    if root is None or resolve_path(root).is_dir():
        return None
    return f"skipped: no {cfg.dataset.name} data at {resolve_path(root)} (see ../shared/data/README.md)"


def real_sets(data: Path | None = None, overrides: list[str] = (), names=REAL_SETS,
              limit: int = 0) -> list[EvalSet] | None:
    """The real data sets' evaluated pairs (``evaluation_set``), each composed with ``overrides``; None, having said
    so in one line, where a set's folder is missing."""
    sets = []
    for name in names:
        with compose_config(dataset_overrides(name, data, list(overrides))) as cfg:
            line = missing_root(cfg)
            if line:
                print(line)
                return None
            sets.append(evaluation_set(cfg, limit))
    return sets


# name -> constructor keyword arguments of SiftAligner. PLAIN is OpenCV's SIFT at contrast threshold 0 (the study's
# extraction); each line changes one thing against a neighbour, so the table reads as an ablation: matching rule,
# vertical limit after vs. during matching, voting window, then extraction (RootSIFT, octave layers, CLAHE,
# upsampling) and the same ablations around the chosen default (conf/aligner/sift.yaml; a variant overrides it).
PLAIN = dict(n_octave_layers=3, root_sift=False)
VARIANTS: dict[str, dict] = {
    "study-ratio": dict(PLAIN, matcher="ratio", vertical="filter", window_px=5),
    "study-crosscheck": dict(PLAIN, matcher="mutual", vertical="filter", window_px=5),
    "nn-filter-w5": dict(PLAIN, matcher="nn", vertical="filter", window_px=5),
    "nn-guided-w5": dict(PLAIN, matcher="nn", vertical="guided", window_px=5),
    "nn-guided-w12": dict(PLAIN, matcher="nn", vertical="guided", window_px=12),
    "mutual-guided-w12": dict(PLAIN, matcher="mutual", vertical="guided", window_px=12),
    "mutual-guided-w12-root": dict(PLAIN, matcher="mutual", vertical="guided", window_px=12, root_sift=True),
    "mutual-guided-w12-layers5": dict(PLAIN, matcher="mutual", vertical="guided", window_px=12, n_octave_layers=5),
    "default": dict(),  # = mutual-guided-w12 + RootSIFT + 5 octave layers
    "default-nn": dict(matcher="nn"),
    "default-ratio": dict(matcher="ratio"),
    "default-filter": dict(vertical="filter"),
    "default-w5": dict(window_px=5),
    "default-w20": dict(window_px=20),
    "default-dy15": dict(max_dy_px=15),
    "default-clahe2": dict(clahe_clip=2.0),
    "default-up2": dict(upsample=2.0),
}


def evaluate(aligner, images: dict[str, np.ndarray], pairs: list[tuple[str, str, float]]) -> dict:
    """Estimates, errors, undecided count and mean seconds per pair of ``aligner`` on ``pairs``."""
    est, gt, ok, seconds = [], [], [], 0.0
    for map_id, query_id, g in pairs:
        t0 = time.perf_counter()
        result = aligner(images[map_id], images[query_id], None, None)
        seconds += time.perf_counter() - t0
        est.append(result.shift_px)
        gt.append(g)
        ok.append(result.ok)
    est, gt = np.array(est), np.array(gt)
    return {"est": est, "gt": gt, "err": np.abs(est - gt), "undecided": int(len(ok) - sum(ok)),
            "s_per_pair": seconds / len(pairs)}


def sign_check(name: str, r: dict) -> bool:
    """Print how well the estimates agree with +gt and with -gt; True when +gt (the README's sign) wins."""
    est, gt = r["est"], r["gt"]
    err_plus, err_minus = np.abs(est - gt), np.abs(est + gt)
    big = np.abs(gt) > 10  # pairs whose sign is unambiguous at the annotation noise
    agree = float(np.mean(np.sign(est[big]) == np.sign(gt[big]))) if big.any() else float("nan")
    corr = float(np.corrcoef(est, gt)[0, 1])
    holds = np.median(err_plus) < np.median(err_minus) and corr > 0
    print(f"  {name:12s} corr(est, gt) {corr:+.3f}; sign agreement on |gt| > 10 px: {100 * agree:.1f} %; "
          f"median error with +gt {np.median(err_plus):.2f} px, with -gt {np.median(err_minus):.2f} px -> "
          + ("README sign holds" if holds else "!!! SIGN MISMATCH: the data's sign is the opposite of the README !!!"))
    return holds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=None,
                        help="a folder holding the data sets (DIR/<name>; default: each conf's dataset.loader.root)")
    parser.add_argument("--variants", default=",".join(VARIANTS), help="comma-separated names: " + ", ".join(VARIANTS))
    parser.add_argument("--datasets", default=",".join(REAL_SETS))
    parser.add_argument("--limit", type=int, default=0, help="use only the first N pairs of each data set (0: all)")
    add_overrides(parser)
    args = parse_args(parser)

    unknown = [v for v in args.variants.split(",") if v not in VARIANTS]
    if unknown:
        raise SystemExit(f"unknown variants {unknown}; known: {list(VARIANTS)}")
    cv2.setNumThreads(1)  # timings per pair on one core, comparable between variants and machines

    data, base = {}, {}
    for name in args.datasets.split(","):
        with compose_config(dataset_overrides(name, args.data, args.overrides)) as cfg:
            line = missing_root(cfg)
            if line:
                print(line)
                return
            data[name] = evaluation_set(cfg, args.limit)
            base[name] = sift_settings(cfg)  # conf/aligner/sift.yaml: every variant overrides it
        print(f"{name}: {len(data[name].pairs)} pairs, images {next(iter(data[name].images.values())).shape}")

    print(f"\n{'variant':26s} {'dataset':12s} {'mean':>7s} {'median':>7s} {'fail%':>6s} {'undec':>5s} {'s/pair':>7s}")
    results = {}
    for variant in args.variants.split(","):
        for name, evalset in data.items():
            aligner = SiftAligner(**{**base[name], **VARIANTS[variant]})
            r = evaluate(aligner, evalset.images, evalset.pairs)
            results[variant, name] = r
            print(f"{variant:26s} {name:12s} {r['err'].mean():7.2f} {np.median(r['err']):7.2f} "
                  f"{100 * np.mean(r['err'] > evalset.fail_px):6.1f} {r['undecided']:5d} {r['s_per_pair']:7.3f}",
                  flush=True)

    variants = args.variants.split(",")
    check = "default" if "default" in variants else variants[0]
    print(f"\nsign check (variant {check}): estimates against +gt and -gt")
    holds = [sign_check(name, results[check, name]) for name in data]
    if not all(holds):
        sys.exit(1)


if __name__ == "__main__":
    main()
