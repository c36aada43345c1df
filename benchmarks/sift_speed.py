"""The SIFT baseline's speed levers: where the time goes, and what each lever does to time and accuracy.

    python -m benchmarks.sift_speed [--data ../shared/data] [--synthetic results/synthetic/rectified]
                                    [--levers default,band,...] [--threads 2] [--profile-only] [key=value ...]

1. Profile (stromovka's first 40 images): per number of octave layers, at contrast threshold 0, with and without a
   budget, the keypoints per image and the milliseconds of detection (``detect``), descriptors (``descr``:
   ``compute`` on the detected keypoints, which rebuilds the Gaussian pyramid, a few ms), matching (the dense
   matrix and the banded matcher) and voting, and the share of keypoints from OpenCV's 2x upsampled first octave.
2. Levers: each row changes one thing against the old default (5 octave layers, no budget, the dense distance
   matrix) or against its neighbour, so the table reads as an ablation. Each map image's features are extracted
   once (as a robot stores its map features at teach time); ``teach`` = ms per pair of a repeat loop (query
   extraction, matching, voting), ``call`` = ms per pair of a loop of whole calls (both extractions, matching,
   voting), on ``--threads`` threads; ``flight``/``fcall``: the same loops with ``--workers`` frames in flight, one
   OpenCV and BLAS thread each (``landmarks.realtime.repeat_in_flight``), wall-clock ms per pair (throughput), and
   ``lat``: a frame's mean ms from its start to its shift in the ``flight`` loop (latency). Each timing is the
   smallest mean of ``--runs`` runs over the first ``--timed-pairs`` pairs of each real set; ``keypts``: per query
   image. Accuracy: mean / median absolute error (px at 320 wide) and failure rate (error > 70 px), per
   evaluation group:
   - planetarium places 1-3 and stromovka places 0-50: the pairs the default was tuned on (``tune``);
   - planetarium places 4-5, stromovka places 51-100: held out from the tuning (``held``);
   - the synthetic world (never tuned on), its queries against the 04:00 night map: daylight queries (12:00,
     14:00; cross-condition) and night queries (02:00, 04:00 of the next night; same condition). It reads the
     rectify stage's artifact (``python -m stages.rectify`` first; default: the synthetic dataset's in the results
     layout); the group is skipped without it.
   The real sets' pairs and images are the pipeline's (``benchmarks.tune_sift.real_sets``: each dataset's loader,
   split and rectification); every lever starts from the composed conf/aligner/sift.yaml (or sift_study.yaml), and
   the failure threshold is score.failure_px, all composed with the ``key=value`` overrides as a stage composes them.
Timings are wall-clock, under the OpenCV version the table's header prints; the serial loops run ``--threads``
OpenCV and BLAS threads (the robot's 2 cores; the banded matcher itself runs BLAS on one thread,
``landmarks.align.matching``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path


def _set_threads(argv: list[str]) -> None:
    """BLAS reads its thread count at import: set it from --threads before numpy is imported."""
    n = "2"
    for i, a in enumerate(argv):
        if a == "--threads" and i + 1 < len(argv):
            n = argv[i + 1]
        elif a.startswith("--threads="):
            n = a.split("=", 1)[1]
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = n


if __name__ == "__main__":  # run as a script (python -m benchmarks.sift_speed), not when imported
    _set_threads(sys.argv)

import cv2  # noqa: E402
import numpy as np  # noqa: E402
from omegaconf import DictConfig  # noqa: E402

from benchmarks import add_overrides, parse_args  # noqa: E402
from benchmarks.tune_sift import EvalSet, failure_px, real_sets, sift_settings  # noqa: E402
from landmarks.align.base import Alignment, TeachRepeat  # noqa: E402
from landmarks.align.matching import euclidean_distances, match_positions  # noqa: E402
from landmarks.align.regions import gray  # noqa: E402
from landmarks.align.sift import SiftAligner, SiftFeatures  # noqa: E402
from landmarks.artifacts.rectified import Rectified  # noqa: E402
from landmarks.data.synthetic.lighting import lighting_at  # noqa: E402
from landmarks.realtime import repeat_in_flight  # noqa: E402
from stages.cli import compose_config, layout_of  # noqa: E402

OLD = dict(n_octave_layers=5, keypoints_per_kpx=0.0)  # the default before this benchmark
# name -> (SiftAligner keyword arguments, matching: "dense" | "band" | "flann" | "float16")
LEVERS: dict[str, tuple[dict, str]] = {
    "old-default": (OLD, "dense"),
    "band": (OLD, "band"),
    "band-layers4": (dict(OLD, n_octave_layers=4), "band"),
    "band-layers3": (dict(OLD, n_octave_layers=3), "band"),
    "band-layers2": (dict(OLD, n_octave_layers=2), "band"),
    "band-kpx26": (dict(OLD, keypoints_per_kpx=26), "band"),
    "band-kpx20": (dict(OLD, keypoints_per_kpx=20), "band"),
    "band-kpx13": (dict(OLD, keypoints_per_kpx=13), "band"),
    "band-kpx8": (dict(OLD, keypoints_per_kpx=8), "band"),
    "band-layers3-kpx20": (dict(OLD, n_octave_layers=3, keypoints_per_kpx=20), "band"),
    "band-layers3-kpx13": (dict(OLD, n_octave_layers=3, keypoints_per_kpx=13), "band"),
    "band-layers3-kpx8": (dict(OLD, n_octave_layers=3, keypoints_per_kpx=8), "band"),
    # A budget on the query side only: the map keeps every keypoint (stored at teach time, free per pair).
    "band-query-kpx26": (dict(OLD, query=dict(keypoints_per_kpx=26)), "band"),
    "band-query-kpx13": (dict(OLD, query=dict(keypoints_per_kpx=13)), "band"),
    "new-default": ({}, "band"),  # conf/aligner/sift.yaml
    "new-default-float16": ({}, "float16"),
    "new-default-flann": ({}, "flann"),
    "study": ({"study": True}, "band"),
}


# A group of pairs: its images, pairs (map id, query id, gt px at the evaluation width), failure threshold and the
# subsets the table reports (``EvalSet``: the real sets as the pipeline pairs and rectifies them).
Group = EvalSet
# The last place (0-based, path order) SIFT's default was tuned on: planetarium places 1-3, stromovka 0-50.
TUNE_PLACES = {"planetarium": 2, "stromovka": 50}


def real_groups(data: Path | None = None, overrides: list[str] = ()) -> list[Group] | None:
    """The real sets (``real_sets``; None where one is missing), each split into the places SIFT's default was
    tuned on (``tune``) and the held-out ones (``held``), by the query's place."""
    groups = real_sets(data, overrides)
    for g in groups or []:
        last = TUNE_PLACES[g.name]
        g.subsets = {"tune": g.places <= last, "held": g.places > last}
    return groups


def synthetic_group(rectified: Path, cfg: DictConfig, traversals: tuple[int, ...] = (4, 5, 11, 12)) -> Group | None:
    """The rectify stage's synthetic pairs of the chosen query traversals, labelled by the query's daylight; the
    failure threshold is the composed ``cfg``'s at the artifact's evaluation width."""
    if not (rectified / "pairs.csv").is_file():
        print(f"synthetic: skipped (no rectified artifact at {rectified}; run python -m stages.rectify)")
        return None
    rect = Rectified.open(rectified)
    seed = int(rect.meta["source_meta"]["seed"])
    records = rect.record_by_id
    images, pairs, day, places = {}, [], [], []
    for p in rect.pairs:
        if records[p.query_id].traversal not in traversals:
            continue
        for image_id in (p.map_id, p.query_id):
            if image_id not in images:
                images[image_id] = rect.eval_image(image_id)
        pairs.append((p.map_id, p.query_id, float(p.gt_px)))
        places.append(records[p.query_id].place)
        day.append(lighting_at(records[p.query_id].time, seed).sun_dir[2] > 0)
    day = np.array(day)
    return Group("synthetic", images, pairs, np.array(places), failure_px(cfg, int(rect.meta["eval_width"])),
                 {"day-vs-night": day, "night-vs-night": ~day})


@dataclass(frozen=True)
class Lever(TeachRepeat):
    """One lever as an aligner: map features extracted by ``aligner`` at teach time, query features by
    ``query_aligner``, matched as ``matching`` says, voted by ``aligner``."""

    aligner: SiftAligner
    query_aligner: SiftAligner
    matching: str
    uses_detections = False

    def teach(self, map_img: np.ndarray, map_det=None) -> SiftFeatures:
        return extract(self.aligner, map_img, self.matching)

    def repeat(self, taught: SiftFeatures, query_img: np.ndarray, query_det=None) -> Alignment:
        return match_vote(self.aligner, taught, extract(self.query_aligner, query_img, self.matching),
                          query_img.shape[1], self.matching)


@dataclass(frozen=True)
class WholeCalls:
    """A lever that keeps only the map image at teach time: every frame pays both extractions (a whole call)."""

    lever: Lever
    uses_detections = False

    def repeat(self, map_img: np.ndarray, query_img: np.ndarray, query_det=None) -> Alignment:
        return self.lever(map_img, query_img)


def make_lever(kwargs: dict, matching: str, bases: dict[str, dict]) -> Lever:
    """The lever's aligners: the same one on both sides unless ``query`` overrides the query's extraction.
    ``bases``: the composed SiftAligner settings of ``sift`` and ``sift_study`` (``sift_settings``)."""
    kwargs = dict(kwargs)
    query = kwargs.pop("query", None)
    # Every lever starts from conf/aligner/sift.yaml (the tuned baseline) or sift_study.yaml (the study's).
    base = bases["sift_study" if kwargs.pop("study", False) else "sift"]
    aligner = SiftAligner(**{**base, **kwargs})
    return Lever(aligner, SiftAligner(**{**base, **kwargs, **query}) if query else aligner, matching)


def flann_dx(aligner: SiftAligner, m: SiftFeatures, q: SiftFeatures, width: int) -> np.ndarray:
    """Approximate nearest neighbours (FLANN kd-trees, mutual check), the vertical limit applied afterwards: FLANN
    cannot restrict the candidates to a band."""
    if len(m) < 2 or len(q) < 2:
        return np.zeros(0)
    flann = cv2.FlannBasedMatcher(dict(algorithm=1, trees=4), dict(checks=32))
    fwd = flann.match(q.desc, m.desc)
    back = flann.match(m.desc, q.desc)
    back_of = {b.queryIdx: b.trainIdx for b in back}
    qi = np.array([f.queryIdx for f in fwd if back_of.get(f.trainIdx) == f.queryIdx], np.int64)
    mi = np.array([f.trainIdx for f in fwd if back_of.get(f.trainIdx) == f.queryIdx], np.int64)
    max_dy = aligner.max_dy_px * width / aligner.reference_width
    ok = np.abs(q.xy[qi, 1] - m.xy[mi, 1]) <= max_dy
    return q.xy[qi[ok], 0].astype(np.float64) - m.xy[mi[ok], 0]


def dense_dx(aligner: SiftAligner, m: SiftFeatures, q: SiftFeatures, width: int) -> np.ndarray:
    """The matcher before the banded one: the full (Q, M) distance matrix, then the band set to inf."""
    if len(m) == 0 or len(q) == 0:
        return np.zeros(0)
    max_dy = aligner.max_dy_px * width / aligner.reference_width
    dist = euclidean_distances(q.desc, m.desc)
    return match_positions(m.xy, q.xy, dist, aligner.matcher, aligner.ratio, max_dy, aligner.vertical == "guided")


def extract(aligner: SiftAligner, image: np.ndarray, matching: str) -> SiftFeatures:
    f = aligner.features(image)
    if matching == "float16":  # descriptors stored as float16 (half the memory), matched in float32
        f = SiftFeatures(f.xy, f.desc.astype(np.float16))
    return f


def match_vote(aligner: SiftAligner, m: SiftFeatures, q: SiftFeatures, width: int, matching: str) -> Alignment:
    if matching == "float16":
        m, q = SiftFeatures(m.xy, m.desc.astype(np.float32)), SiftFeatures(q.xy, q.desc.astype(np.float32))
    if matching == "dense":
        dx = dense_dx(aligner, m, q, width)
    elif matching == "flann":
        dx = flann_dx(aligner, m, q, width)
    else:
        dx = aligner.match(m, q, width)
    return aligner.vote(dx, width)


def serial_s(aligner, taught: dict, frames: list[tuple[str, np.ndarray]]) -> float:
    """Seconds per frame of ``aligner.repeat`` on each (map key, frame) in turn."""
    t0 = time.perf_counter()
    for key, frame in frames:
        aligner.repeat(taught[key], frame)
    return (time.perf_counter() - t0) / max(1, len(frames))


def run_lever(lever: Lever, group: Group, timed: int, runs: int, workers: int) -> dict:
    """Errors over every pair of ``group``; ms over its first ``timed`` pairs, the smallest mean of ``runs`` runs
    (the machine's noise only adds). ``teach``: a repeat loop, query extraction, matching and voting in turn with
    the map features from teach time; ``call``: a loop of whole calls (both extractions, matching, voting). Loops,
    not separate sums of extraction and matching: that is how a robot runs them, and threads left spinning by one
    step (BLAS) slow the next (OpenCV) only then. ``flight_*``: the same loops with ``workers`` frames in flight,
    one thread each; ``latency``: a frame's seconds in the ``flight_teach`` loop."""
    map_ids = {m for m, _, _ in group.pairs}
    taught = {m: lever.teach(group.images[m]) for m in map_ids}
    keypoints, err = [], []
    for map_id, query_id, g in group.pairs:
        q = extract(lever.query_aligner, group.images[query_id], lever.matching)
        keypoints.append(len(q))
        err.append(abs(match_vote(lever.aligner, taught[map_id], q, group.images[query_id].shape[1],
                                  lever.matching).shift_px - g))
    frames = [(m, group.images[q]) for m, q, _ in group.pairs[:timed]]
    maps = {m: group.images[m] for m in map_ids}
    times: dict[str, list[float]] = {k: [] for k in ("teach", "call", "flight_teach", "flight_call", "latency")}
    for _ in range(runs if frames else 0):
        times["teach"].append(serial_s(lever, taught, frames))
        times["call"].append(serial_s(WholeCalls(lever), maps, frames))
        run = repeat_in_flight(lever, taught, frames, workers)
        times["flight_teach"].append(run.wall_s / len(frames))
        times["latency"].append(run.latency_s)
        times["flight_call"].append(repeat_in_flight(WholeCalls(lever), maps, frames, workers).wall_s / len(frames))
    return {"err": np.array(err), "keypoints": float(np.mean(keypoints)),
            **{f"{k}_ms": 1e3 * min(v, default=float("nan")) for k, v in times.items()}}


def profile(images: list[np.ndarray], base: dict) -> None:
    """Detection, descriptors, matching and voting per number of octave layers, contrast threshold 0."""
    print(f"\nprofile: {len(images)} stromovka images at {images[0].shape[1]}x{images[0].shape[0]}, contrast 0")
    print(f"{'layers':>6s} {'kpx':>4s} {'keypts':>7s} {'detect':>7s} {'descr':>7s} {'dense':>7s} {'band':>7s} "
          f"{'vote':>6s}   (ms)")
    grays = [gray(img) for img in images]
    for layers in (2, 3, 4, 5):
        for kpx in (0, 13):
            budget = int(np.ceil(kpx * grays[0].size / 1000))
            sift = cv2.SIFT_create(nfeatures=budget, nOctaveLayers=layers, contrastThreshold=0.0)
            t0 = time.perf_counter()
            kps = [sift.detect(g) for g in grays]
            detect = (time.perf_counter() - t0) / len(grays)
            t0 = time.perf_counter()
            desc = [sift.compute(g, k)[1] for g, k in zip(grays, kps)]
            descr = (time.perf_counter() - t0) / len(grays)
            aligner = SiftAligner(**{**base, "n_octave_layers": layers, "root_sift": False})
            feats = [SiftFeatures(np.array([k.pt for k in kp], np.float32), d.astype(np.float32))
                     for kp, d in zip(kps, desc)]
            pairs = list(zip(feats[0::2], feats[1::2]))
            t0 = time.perf_counter()
            for m, q in pairs:
                dense_dx(aligner, m, q, 320)
            dense = (time.perf_counter() - t0) / len(pairs)
            t0 = time.perf_counter()
            dxs = [aligner.match(m, q, 320) for m, q in pairs]
            band = (time.perf_counter() - t0) / len(pairs)
            t0 = time.perf_counter()
            for dx in dxs:
                aligner.vote(dx, 320)
            vote = (time.perf_counter() - t0) / len(pairs)
            octave = np.array([k.octave & 255 for kp in kps for k in kp])
            share = np.mean(octave == 255)  # OpenCV's first octave (-1, stored as 255) is the 2x upsampled image
            print(f"{layers:6d} {kpx:4d} {np.mean([len(k) for k in kps]):7.0f} {1e3 * detect:7.1f} "
                  f"{1e3 * descr:7.1f} {1e3 * dense:7.1f} {1e3 * band:7.1f} {1e3 * vote:6.2f}"
                  f"   ({100 * share:.0f}% of keypoints from the upsampled octave)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=None,
                        help="a folder holding planetarium/ and stromovka/ (default: each conf's dataset.loader.root)")
    parser.add_argument("--synthetic", type=Path, default=None,
                        help="a rectified synthetic artifact (default: the synthetic dataset's, in the results layout)")
    parser.add_argument("--levers", default=",".join(LEVERS), help="comma-separated: " + ", ".join(LEVERS))
    parser.add_argument("--threads", type=int, default=2, help="OpenCV and BLAS threads")
    parser.add_argument("--profile-only", action="store_true")
    parser.add_argument("--json", type=Path, default=None, help="also write the table here")
    parser.add_argument("--timed-pairs", type=int, default=50, help="pairs per real set in the timing loops")
    parser.add_argument("--runs", type=int, default=3, help="timing runs (the smallest mean counts)")
    parser.add_argument("--workers", type=int, default=2, help="frames in flight in the flight loops")
    add_overrides(parser)
    args = parse_args(parser)
    cv2.setNumThreads(args.threads)
    unknown = [v for v in args.levers.split(",") if v not in LEVERS]
    if unknown:
        raise SystemExit(f"unknown levers {unknown}; known: {list(LEVERS)}")
    with compose_config(["dataset=synthetic", *args.overrides]) as cfg:
        bases = {name: sift_settings(cfg, name) for name in ("sift", "sift_study")}
        rectified = args.synthetic or layout_of(cfg).rectified

    groups = real_groups(args.data, args.overrides)
    if groups is None:
        return
    profile(list(groups[1].images.values())[:40], bases["sift"])
    if args.profile_only:
        return
    synthetic = synthetic_group(rectified, cfg)
    if synthetic is not None:
        groups.append(synthetic)
    for g in groups:
        print(f"{g.name}: {len(g.pairs)} pairs, " + ", ".join(f"{k} {int(v.sum())}" for k, v in g.subsets.items()))

    columns = [(g.name, s) for g in groups for s in g.subsets]
    print(f"\nOpenCV {cv2.__version__}, {args.threads} threads serial, {args.workers} frames in flight on 1 thread "
          f"each; ms per pair over the first {args.timed_pairs} pairs of each real set")
    print(f"{'lever':22s} {'keypts':>6s} {'teach':>6s} {'call':>6s} {'flight':>6s} {'fcall':>6s} {'lat':>6s}  "
          + "  ".join(f"{g[:5]}-{s:<14s}" for g, s in columns))
    print(f"{'':22s} {'':6s} " + " ".join(f"{'ms':>6s}" for _ in range(5)) + "  "
          + "  ".join(f"{'mean/med/fail%':20s}" for _ in columns))
    table = {}
    for name in args.levers.split(","):
        lever = make_lever(*LEVERS[name], bases)
        results = {g.name: run_lever(lever, g, args.timed_pairs if g.name != "synthetic" else 0, args.runs,
                                     args.workers) for g in groups}
        # Timings over the real sets' pairs (the robot's images, 320 x 120); accuracy per group.
        real = [results[g.name] for g in groups if g.name != "synthetic"]
        keys = ("keypoints", "teach_ms", "call_ms", "flight_teach_ms", "flight_call_ms", "latency_ms")
        timing = {k: float(np.mean([r[k] for r in real])) for k in keys}
        cells, row = [], dict(timing)
        for g, s in columns:
            group = next(x for x in groups if x.name == g)
            err = results[g]["err"][group.subsets[s]]
            mean, med, fail = float(err.mean()), float(np.median(err)), float(100 * np.mean(err > group.fail_px))
            cells.append(f"{mean:6.2f}/{med:5.2f}/{fail:5.1f}   ")
            row[f"{g}/{s}"] = {"mean_px": mean, "median_px": med, "failure_pct": fail}
        table[name] = row
        print(f"{name:22s} {timing['keypoints']:6.0f} " + " ".join(f"{timing[k]:6.1f}" for k in keys[1:]) + "  "
              + "".join(cells), flush=True)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(table, indent=1))


if __name__ == "__main__":
    main()
