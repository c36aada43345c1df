"""The frame-rate profile of the learned baselines (issue 31): where a pair's time goes and what precision, memory
layout and threads change, measured as ``benchmarks/sift_speed.py`` measures SIFT.

    python -m benchmarks.feature_profile [--backends aliked,xfeat] [--data ../shared/data] \
        [--timed-pairs 50] [--runs 3] [key=value ...]

For each backend (its conf aligner's settings) and variant (float32 / bfloat16 weights and image, contiguous /
channels-last, 1 / 2 torch threads), over the first ``--timed-pairs`` pairs of each real set, the smallest mean of
``--runs`` runs, ms per pair with the map side at teach time split into the network (XFeat: ``XFeatModel`` on the
preprocessed query; ALIKED: its backbone and score head, ``extract_dense_map``), keypoint selection and description
(the rest: NMS, top-k, descriptor sampling, ALIKED's deformable descriptor head), and matching with the vote (the
aligner's rules); then ms per call (both extractions). ALIKED is not run in bfloat16: kornia's ALIKED documents its
half-precision ``grid_sample`` on CPU as wrong or crashing (kornia #5810). Accuracy: mean error (px at 320 wide) of
each precision on the tune and the held-out places, which must stay within 0.2 px of float32's.
"""

from __future__ import annotations

import argparse
import itertools
import time
from pathlib import Path

import cv2
import numpy as np
import torch

from benchmarks import add_overrides, parse_args
from benchmarks.local_features import build, loop_ms
from benchmarks.sift_speed import real_groups
from landmarks.align.features.base import Features
from landmarks.align.features.network import image_tensor


class Variant:
    """A backend's network in one precision and layout, timed by part."""

    def __init__(self, name: str, aligner, dtype: torch.dtype, channels_last: bool):
        self.name, self.aligner, self.dtype, self.channels_last = name, aligner, dtype, channels_last
        layout = torch.channels_last if channels_last else torch.contiguous_format  # whatever conf's backend says
        self.net = aligner.backend.build().eval().to(dtype).to(memory_format=layout)
        self.net_s = self.select_s = self.match_s = 0.0

    def tensor(self, img: np.ndarray) -> torch.Tensor:
        x = image_tensor(img).to(self.dtype)
        return x.contiguous(memory_format=torch.channels_last) if self.channels_last else x

    def features(self, img: np.ndarray, timed: bool = False) -> Features:
        x = self.tensor(img)
        with torch.inference_mode():
            t0 = time.perf_counter()
            xy, desc = self.extract(x)
            t1 = time.perf_counter()
            if timed:  # the network alone on the same input: the rest is keypoint selection and description
                t2 = time.perf_counter()
                self.network(x)
                net = time.perf_counter() - t2
                self.net_s += net
                self.select_s += (t1 - t0) - net
        return Features(xy.float().numpy(), desc.float().numpy())

    def extract(self, x: torch.Tensor):
        if self.name == "xfeat":
            out = self.net.detectAndCompute(x)[0]
            return out["keypoints"], out["descriptors"]
        out = self.net(x)[0]
        return out.keypoints, out.descriptors

    def network(self, x: torch.Tensor) -> None:
        if self.name == "xfeat":
            self.net.net(self.net._preprocess_tensor(x)[0])
        else:
            self.net.extract_dense_map(x)

    def repeat(self, taught: Features, img: np.ndarray, timed: bool = False):
        query = self.features(img, timed)
        t0 = time.perf_counter()
        width = img.shape[1]
        result = self.aligner.vote(self.aligner.match(taught, query, width), width)
        self.match_s += time.perf_counter() - t0
        return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backends", default="aliked,xfeat", help="conf aligners over XFeat or ALIKED")
    parser.add_argument("--data", type=Path, default=None,
                        help="a folder holding planetarium/ and stromovka/ (default: each conf's dataset.loader.root)")
    parser.add_argument("--timed-pairs", type=int, default=50)
    parser.add_argument("--runs", type=int, default=3)
    add_overrides(parser)
    args = parse_args(parser)
    cv2.setNumThreads(1)
    groups = real_groups(args.data, args.overrides)
    if groups is None:
        return
    print(f"torch {torch.__version__}; ms per pair over the first {args.timed_pairs} pairs of each set, the smallest "
          f"of {args.runs} runs (parts: one extra run's means); errors in px at 320 wide")
    print("| backend | precision | layout | threads | set | teach ms (network + selection + matching) | call ms |"
          " mean error tune / held |")
    print("|---|---|---|---|---|---|---|---|")
    for name in args.backends.split(","):
        aligner = build(name, args.overrides)
        for dtype, channels_last, threads in itertools.product((torch.float32, torch.bfloat16), (False, True), (1, 2)):
            if name != "xfeat" and dtype != torch.float32:
                continue
            torch.set_num_threads(threads)
            v = Variant(name, aligner, dtype, channels_last)
            for group in groups:
                taught = {m: v.features(group.images[m]) for m in {m for m, _, _ in group.pairs}}
                frames = [(m, q) for m, q, _ in group.pairs[:args.timed_pairs]]
                teach = loop_ms(lambda m, q: v.repeat(taught[m], group.images[q]), frames, args.runs)
                call = loop_ms(lambda m, q: v.repeat(v.features(group.images[m]), group.images[q]), frames,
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
                layout = "channels-last" if channels_last else "contiguous"
                print(f"| {name} | {str(dtype).split('.')[-1]} | {layout} | {threads} | {group.name} | "
                      f"{teach:.1f} ({parts[0]:.1f} + {parts[1]:.1f} + {parts[2]:.1f}) | {call:.1f} | {accuracy} |",
                      flush=True)


if __name__ == "__main__":
    main()
