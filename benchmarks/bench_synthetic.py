"""Benchmark: render the synthetic dataset (by default conf's: 60 places x 27 traversals at 640 x 320 = 1620 images).

    python -m benchmarks.bench_synthetic [--workers 2] [--default-malloc] [key=value ...]
    (e.g. dataset.loader.n_traversals=24 dataset.loader.n_places=30)

The world is conf/dataset/synthetic.yaml's loader, composed with the ``key=value`` overrides as a stage composes it.
Each joblib worker builds the (deterministic) dataset itself and renders its share of the ids, so nothing but ids
and checksums crosses process boundaries. Prints images/s and total seconds (worker start-up included), the CPU
seconds the workers spent rendering (what the wall time would be on idle cores: CPU / workers), and the
single-process time per image on a sample for reference.

The renderer allocates a few MB of temporaries per image; glibc's default of handing freed memory back to the
kernel at once makes each image fault it in again (up to ~8 ms of system time per image). Unless
``--default-malloc`` is given, the workers are started with a higher trim threshold, which removes that cost.
"""

from __future__ import annotations

import argparse
import os
import time
import zlib

import cv2
import numpy as np
from hydra.utils import instantiate
from joblib import Parallel, delayed
from omegaconf import OmegaConf

from benchmarks import add_overrides, parse_args
from stages.cli import compose_config


def render_ids(loader: dict, ids: list[str]) -> tuple[int, float]:
    """Render ``ids`` of the dataset ``loader`` builds; returns (checksum of pixels and labels, CPU seconds)."""
    cv2.setNumThreads(1)  # one thread per worker: the workers already use the cores
    start = os.times()
    ds = instantiate(loader)
    crc = 0
    for image_id in ids:
        crc = zlib.crc32(ds.read_image(image_id).tobytes(), crc)
        crc = zlib.crc32(ds.read_labels(image_id).tobytes(), crc)  # cached: no second render
    end = os.times()
    return crc, (end.user - start.user) + (end.system - start.system)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--sample", type=int, default=48, help="images for the single-process figure")
    parser.add_argument("--default-malloc", action="store_true", help="keep glibc's default trim threshold")
    add_overrides(parser)
    args = parse_args(parser)
    with compose_config(["dataset=synthetic", *args.overrides]) as cfg:
        loader = OmegaConf.to_container(cfg.dataset.loader, resolve=True)
    if not args.default_malloc:  # read by glibc when each worker process starts
        os.environ.setdefault("MALLOC_TRIM_THRESHOLD_", str(256 << 20))
        os.environ.setdefault("MALLOC_MMAP_THRESHOLD_", str(64 << 20))

    t0 = time.perf_counter()
    ds = instantiate(loader)
    build_s = time.perf_counter() - t0
    ids = [r.image_id for r in ds.records]

    cv2.setNumThreads(1)
    sample = ids[:: max(1, len(ids) // args.sample)][: args.sample]
    t0 = time.perf_counter()
    for image_id in sample:
        ds.read_image(image_id)
    single_ms = (time.perf_counter() - t0) / len(sample) * 1000

    t0 = time.perf_counter()
    chunks = [list(c) for c in np.array_split(ids, args.workers)]
    if args.workers > 1:
        results = Parallel(n_jobs=args.workers)(delayed(render_ids)(loader, c) for c in chunks)
    else:
        results = [render_ids(loader, ids)]
    total_s = time.perf_counter() - t0
    cpu_s = sum(cpu for _, cpu in results)

    print(f"dataset: {len(ids)} images at {ds.width} x {ds.height} (built in {build_s:.2f} s)")
    print(f"single process: {single_ms:.1f} ms/image over {len(sample)} images")
    print(f"{args.workers} worker(s): {total_s:.1f} s total, {len(ids) / total_s:.1f} images/s")
    print(f"worker CPU: {cpu_s:.1f} s ({cpu_s / len(ids) * 1000:.1f} ms/image; "
          f"{cpu_s / args.workers:.1f} s of wall time on {args.workers} idle cores)")


if __name__ == "__main__":
    main()
