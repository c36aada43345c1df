"""CPU speed of the detector at the evaluation resolution (320 x 160, half of 640 x 320), per backbone.

    python -m benchmarks.bench_detector [--threads 2] [--reps 5] [--precisions float32 bfloat16] [key=value ...]

Prints, for each backbone with ``build_model``'s defaults and each precision (``landmarks.detect.precision``:
bfloat16 mixed precision is native on CPUs with AMX or AVX512-BF16, emulated and slow elsewhere), with the
weights in channels-last layout unless ``--no-channels-last`` (as ``conf/train.yaml`` trains):

- inference seconds per image, two ways: ``predict`` with every detection the model returns (up to
  box_detections_per_img; a randomly initialised model fills them all, so this is the worst case, dominated by
  the mask head), and ``detect`` with no detection above the score threshold (backbone, RPN and box head
  only: the best case; masks binarised at the composed infer.mask_threshold, ``key=value`` overrides as a stage
  takes them);
- training seconds per batch of two images with four landmarks each (forward, backward, SGD step).

The backbones are built as with pretrained weights (frozen batch norm, 3 of 5 stages training), which is how
they are trained; the weight values (random here, in the pretrained layout) do not change the speed. Numbers
are medians over --reps runs after one warm-up run; other processes on the machine slow them down.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
import torch
import torchvision

from benchmarks import add_overrides, parse_args
from landmarks.detect.infer import detect, predict
from landmarks.detect.model import BACKBONES, build_model
from landmarks.detect.precision import PRECISIONS, mixed_precision, native_bfloat16
from landmarks.detect.train import make_target
from stages.cli import compose_config

H, W = 160, 320


def median_seconds(fn, reps: int) -> float:
    fn()  # warm-up: first calls allocate and pick kernels
    times = []
    for _ in range(reps):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def pretrained_layout(backbone: str) -> dict[str, torch.Tensor]:
    """A classifier state dict with the ImageNet file's keys (random values) for the backbone."""
    if backbone == "mobilenet_v2_fpn":
        return torchvision.models.mobilenet_v2().state_dict()
    return torchvision.models.resnet50().state_dict()


def synthetic_sample(rng: np.random.Generator, n: int = 4) -> tuple[np.ndarray, np.ndarray]:
    image = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    masks = np.zeros((n, H, W), bool)
    for m in masks:
        h, w = rng.integers(15, 60), rng.integers(15, 80)
        y0, x0 = rng.integers(0, H - h), rng.integers(0, W - w)
        m[y0 : y0 + h, x0 : x0 + w] = True
    return image, masks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--reps", type=int, default=5)
    parser.add_argument("--backbones", nargs="+", default=list(BACKBONES), choices=BACKBONES)
    parser.add_argument("--precisions", nargs="+", default=["float32", "bfloat16"], choices=PRECISIONS)
    parser.add_argument("--no-channels-last", dest="channels_last", action="store_false")
    add_overrides(parser)
    args = parse_args(parser)
    with compose_config(args.overrides) as cfg:
        mask_threshold = float(cfg.infer.mask_threshold)  # detect's mask binarisation, as the pipeline's
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(0)
    print(f"torch {torch.__version__}, {args.threads} threads, input {W} x {H}, channels-last {args.channels_last}, "
          f"native bfloat16 {native_bfloat16(torch.device('cpu'))}, load average {os.getloadavg()[0]:.2f}")
    print(f"{'backbone':18s} {'precision':9s} {'infer s/img (N dets)':>21s} {'infer s/img (0 dets)':>21s} "
          f"{'train s/batch of 2':>19s}")
    for backbone, precision in [(b, p) for b in args.backbones for p in args.precisions]:
        torch.manual_seed(0)
        model = build_model(backbone, weights=pretrained_layout(backbone))
        if args.channels_last:
            model.to(memory_format=torch.channels_last)
        image = synthetic_sample(rng)[0]
        n_dets = len(predict(model, [image], precision=precision)[0])
        worst = median_seconds(lambda: predict(model, [image], precision=precision), args.reps)
        best = median_seconds(lambda: detect(model, [image], min_score=1.01, max_area_fraction=1.0,
                                             mask_threshold=mask_threshold, precision=precision), args.reps)

        samples = [synthetic_sample(rng) for _ in range(2)]
        images = [torch.from_numpy(i).permute(2, 0, 1).float() / 255 for i, _ in samples]
        targets = [make_target(i, m) for i, m in samples]
        optimizer = torch.optim.SGD([p for p in model.parameters() if p.requires_grad], lr=1e-4, momentum=0.9)
        model.train()

        def step() -> None:
            with mixed_precision(model, precision):
                loss = sum(model(images, targets).values())
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()

        train = median_seconds(step, args.reps)
        print(f"{backbone:18s} {precision:9s} {worst:14.3f} ({n_dets:3d}) {best:21.3f} {train:19.3f}", flush=True)


if __name__ == "__main__":
    main()
