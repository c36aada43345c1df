"""Mask quality of the four mask methods on the synthetic world, Temporal under both bands (issue 17).

    python -m benchmarks.mask_quality [--every 2] [--workers 2] [--methods ...] [key=value ...]
    (e.g. dataset.loader.seed=1 for another world, dataset.max_train_images=60)

Renders the synthetic dataset (conf/dataset/synthetic.yaml composed with the ``key=value`` overrides as a stage
composes it; ``--every K`` keeps every K-th place of that world), holds out its evaluation traversals as the split
does (``TemporalCut``: the last 8), and runs each method (composed from conf/method/<name>.yaml with the dataset's
``method_overrides``, as ``generate_masks`` composes it) on the training images at the working resolution
(rectify.width), drawing masks on at most dataset.max_train_images of them spread over places and traversals
(``spread_subset``, as ``generate_masks``; every training image still serves as context). Temporal runs twice: the default band of conf/method/temporal.yaml (the study's, longest period
3.5-12 h) and the 24 h band (``period_max`` 86400). Quality against the world's labels as ``generate_masks``
computes it (upper half of the image): precision = mask area on static structure, recall = static area covered,
dynamic = mask area on dynamic objects, periodic = mask area on the periodic objects (staff cars, the service
van, wheelie bins; ``is_periodic``, counted in dynamic too). Also masks per image and seconds per image.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from hydra.utils import instantiate
from joblib import Parallel, delayed
from omegaconf import OmegaConf

from benchmarks import add_overrides, parse_args
from landmarks.data.rectify import rectify_image, working_size
from landmarks.data.split import spread_subset
from landmarks.data.synthetic import is_dynamic, is_periodic, is_static
from landmarks.masks.base import restrict_targets
from landmarks.masks.quality import mask_quality, quality_ratios
from stages.cli import compose_config
from stages.generate_masks import method_config

METHODS = ("autodidact32", "autodidact64", "optflow", "temporal")


def method_impl(cfg, name: str) -> dict:
    """The method's ``impl`` as ``generate_masks`` composes it (the dataset's ``method_overrides`` merged in)."""
    return OmegaConf.to_container(method_config(cfg, name).impl, resolve=True)


def render_chunk(loader: dict, size, ids: list[str]):
    ds = instantiate(loader)
    return {i: (rectify_image(ds.read_image(i), size), ds.read_labels(i)) for i in ids}


def run_jobs(impl: dict, jobs, images: dict, records: dict):
    method = instantiate(impl)
    out, seconds = {}, 0.0
    for job in jobs:
        t0 = time.perf_counter()
        result = method.run(job, {i: images[i] for i in job.image_ids}, {i: records[i] for i in job.image_ids})
        seconds += time.perf_counter() - t0
        out.update(result.masks)
    return out, seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--every", type=int, default=2, help="use every K-th place of the world")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--methods", nargs="+", default=list(METHODS))
    add_overrides(parser)
    args = parse_args(parser)
    with compose_config(["dataset=synthetic", *args.overrides]) as cfg:
        loader = OmegaConf.to_container(cfg.dataset.loader, resolve=True)
        split = cfg.dataset.split
        rectify = cfg.rectify
        max_images = cfg.dataset.max_train_images
        impls = {name: method_impl(cfg, name) for name in args.methods}
    t0 = time.perf_counter()

    ds = instantiate(loader)
    places = set(range(0, loader["n_places"], max(1, args.every)))
    fold = instantiate(split)(ds)[0]
    train = [ds.record(i) for i in fold.train_ids if ds.record(i).place in places]
    records = {r.image_id: r for r in train}
    size = working_size(ds.width, ds.height, rectify.width, rectify.height)
    ids = [r.image_id for r in train]
    parts = Parallel(n_jobs=args.workers)(delayed(render_chunk)(loader, size, list(c))
                                          for c in np.array_split(ids, args.workers * 4) if len(c))
    rendered = {k: v for p in parts for k, v in p.items()}
    images = {k: v[0] for k, v in rendered.items()}
    labels = {k: v[1] for k, v in rendered.items()}
    render_s = time.perf_counter() - t0
    chosen = set(spread_subset(train, max_images))
    print(f"world seed {loader['seed']}, {len(places)} of {loader['n_places']} places x "
          f"{len({r.traversal for r in train})} training traversals ({len(train)} images at {size[0]}x{size[1]}, "
          f"masks on {len(chosen)}); rendered in {render_s:.0f} s")

    runs = []
    for name, impl in impls.items():
        if name == "temporal":
            runs.append((f"temporal, study band {impl['period_min'] / 3600:g}-{impl['period_max'] / 3600:g} h", impl))
            runs.append(("temporal, 24 h band (period_max 86400)", {**impl, "period_max": 86400.0}))
        else:
            runs.append((name, impl))
    head = (f"{'method':<40} {'precision':>9} {'recall':>6} {'dynamic':>7} {'periodic':>8} {'masks/img':>9} "
            f"{'s/img':>6}")
    print(head)
    print("-" * len(head))
    for label, impl in runs:
        jobs = restrict_targets(instantiate(impl).plan(train), chosen)
        chunks = [list(c) for c in np.array_split(np.arange(len(jobs)), args.workers * 2) if len(c)]
        parts = Parallel(n_jobs=args.workers)(
            delayed(run_jobs)(impl, [jobs[k] for k in c], {i: images[i] for k in c for i in jobs[k].image_ids},
                              records) for c in chunks)
        masks = {k: v for p, _ in parts for k, v in p.items()}
        seconds = sum(s for _, s in parts)
        total: dict[str, int] = {}
        periodic = 0
        for image_id, m in masks.items():
            lab = labels[image_id]
            region = np.zeros(lab.shape, bool)
            region[: lab.shape[0] // 2] = True  # the methods look at the upper half only (as generate_masks)
            for k, v in mask_quality(m, is_static(lab), is_dynamic(lab), region).items():
                total[k] = total.get(k, 0) + v
            if len(m):
                periodic += int((np.asarray(m, bool).any(axis=0) & is_periodic(lab)).sum())
        q = quality_ratios(total)
        per = periodic / total["mask_px"] if total.get("mask_px") else float("nan")
        n_masks = np.mean([len(m) for m in masks.values()]) if masks else 0.0
        print(f"{label:<40} {q['precision']:9.3f} {q['recall']:6.3f} {q['dynamic_fraction']:7.3f} {per:8.3f} "
              f"{n_masks:9.2f} {seconds / max(1, len(masks)):6.2f}", flush=True)
    print(f"total {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
