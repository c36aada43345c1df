"""The frame-rate profile of the strongest baseline, XFeat (issue 31): where a pair's time goes and what precision,
memory layout and threads change, measured as ``benchmarks/sift_speed.py`` measures SIFT.

    PYTHONPATH=src:. python benchmarks/xfeat_profile.py [--data ../shared/data] [--timed-pairs 50] [--runs 3]

For each variant (float32 / bfloat16 weights and image, contiguous / channels-last, 1 / 2 torch threads), over the
first ``--timed-pairs`` pairs of each real set, the smallest mean of ``--runs`` runs, ms per pair with the map side at
teach time split into the network (``XFeatModel`` on the preprocessed query), keypoint selection (the rest of
kornia's ``detectAndCompute``: heatmap, NMS, top-k, descriptor sampling), and matching with the vote (conf's
``xfeat`` rules); then ms per call (both extractions). Accuracy: mean error (px at 320 wide) of each precision on the
tune and the held-out places, which must stay within 0.2 px of float32's.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from local_features import build  # noqa: E402
from sift_speed import real_groups  # noqa: E402

from landmarks.align.features.base import Features  # noqa: E402
from landmarks.align.features.network import image_tensor  # noqa: E402


class Variant:
    """XFeat's network in one precision and layout, run on ``threads`` threads, timed by part."""

    def __init__(self, aligner, dtype: torch.dtype, channels_last: bool, threads: int):
        self.aligner, self.dtype, self.channels_last, self.threads = aligner, dtype, channels_last, threads
        self.xfeat = build("xfeat").backend.build().eval().to(dtype)
        if channels_last:
            self.xfeat = self.xfeat.to(memory_format=torch.channels_last)
        self.net_s = self.select_s = self.match_s = 0.0

    def tensor(self, img: np.ndarray) -> torch.Tensor:
        x = image_tensor(img).to(self.dtype)
        return x.contiguous(memory_format=torch.channels_last) if self.channels_last else x

    def features(self, img: np.ndarray, timed: bool = False) -> Features:
        x = self.tensor(img)
        with torch.inference_mode():
            t0 = time.perf_counter()
            out = self.xfeat.detectAndCompute(x)[0]
            t1 = time.perf_counter()
            if timed:  # the network alone on the same preprocessed input: the rest is keypoint selection
                pre = self.xfeat._preprocess_tensor(x)[0]
                t2 = time.perf_counter()
                self.xfeat.net(pre)
                net = time.perf_counter() - t2
                self.net_s += net
                self.select_s += (t1 - t0) - net
        return Features(out["keypoints"].float().numpy(), out["descriptors"].float().numpy())

    def repeat(self, taught: Features, img: np.ndarray, timed: bool = False):
        query = self.features(img, timed)
        t0 = time.perf_counter()
        width = img.shape[1]
        result = self.aligner.vote(self.aligner.match(taught, query, width), width)
        self.match_s += time.perf_counter() - t0
        return result


def best_ms(step, items, runs: int) -> float:
    best = float("inf")
    for _ in range(runs):
        t0 = time.perf_counter()
        for item in items:
            step(*item)
        best = min(best, (time.perf_counter() - t0) / len(items))
    return 1e3 * best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT / ".." / "shared" / "data")
    parser.add_argument("--timed-pairs", type=int, default=50)
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    if not args.data.is_dir():
        print(f"skipped: no data folder at {args.data} (see ../shared/data/README.md)")
        return
    cv2.setNumThreads(1)
    groups = real_groups(args.data)
    aligner = build("xfeat")
    print(f"torch {torch.__version__}; ms per pair over the first {args.timed_pairs} pairs of each set, the smallest of "
          f"{args.runs} runs (parts: one extra run's means); errors in px at 320 wide")
    print("| precision | layout | threads | set | teach ms (network + selection + matching) | call ms |"
          " mean error tune / held |")
    print("|---|---|---|---|---|---|---|")
    for dtype in (torch.float32, torch.bfloat16):
        for channels_last in (False, True):
            for threads in (1, 2):
                torch.set_num_threads(threads)
                v = Variant(aligner, dtype, channels_last, threads)
                for group in groups:
                    taught = {m: v.features(group.images[m]) for m in {m for m, _, _ in group.pairs}}
                    frames = [(m, q) for m, q, _ in group.pairs[:args.timed_pairs]]
                    teach = best_ms(lambda m, q: v.repeat(taught[m], group.images[q]), frames, args.runs)
                    call = best_ms(lambda m, q: v.repeat(v.features(group.images[m]), group.images[q]), frames,
                                   args.runs)
                    v.net_s = v.select_s = v.match_s = 0.0
                    for m, q in frames:
                        v.repeat(taught[m], group.images[q], timed=True)
                    parts = [1e3 * s / len(frames) for s in (v.net_s, v.select_s, v.match_s)]
                    accuracy = ""
                    if threads == 1 and not channels_last:  # errors do not depend on threads or layout's timing
                        err = np.array([abs(v.repeat(taught[m], group.images[q]).shift_px - g)
                                        for m, q, g in group.pairs])
                        accuracy = " / ".join(f"{err[group.subsets[s]].mean():.2f}" for s in ("tune", "held"))
                    print(f"| {str(dtype).split('.')[-1]} | {'channels-last' if channels_last else 'contiguous'} | "
                          f"{threads} | {group.name} | {teach:.1f} ({parts[0]:.1f} + {parts[1]:.1f} + "
                          f"{parts[2]:.1f}) | {call:.1f} | {accuracy} |", flush=True)


if __name__ == "__main__":
    main()
