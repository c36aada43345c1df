"""SIFT against the night map, hour by hour: how hard the synthetic world's appearance change is (issue 17).

    PYTHONPATH=src:. python benchmarks/sift_by_hour.py [--seed 0] [--places 60] [--every 1] [--workers 2]
        [--aligners sift sift_study] [--csv out.csv]

Renders the default synthetic dataset (conf/dataset/synthetic.yaml's loader, ``--seed`` / ``--places`` overriding),
brings each image to the evaluation resolution as the pipeline does (working width from conf/rectify.yaml, then
its pyramid levels: 320 wide), and aligns every traversal's image of each place with the map traversal's image of
that place with two aligners instantiated from their conf files: the project's default SIFT (conf/aligner/sift.yaml)
and the study's setting (conf/aligner/sift_study.yaml). Prints, per query traversal (its local hour and light
condition: day / twilight / night by sun elevation), the mean and median absolute error (px at 320 wide) and the
failure rate (error > 70 px; an undecided aligner's fallback shift 0 is scored like any estimate), then the same
over same-condition and cross-condition pairs. ``--places`` changes the world (a closed route of that many metres);
``--every K`` keeps the world and aligns only every K-th of its places (quick tuning runs on the default world).
Rendering and alignment run in ``--workers`` joblib processes,
each on its share of the places.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
from hydra.utils import instantiate
from joblib import Parallel, delayed
from omegaconf import OmegaConf

from landmarks.data.conditions import condition_of_elevation
from landmarks.data.rectify import eval_scale, pyramid_down, rectify_image, working_size

ROOT = Path(__file__).resolve().parents[1]
FAIL_PX = float(OmegaConf.load(ROOT / "conf/score.yaml").failure_px)  # at the reference width (320), as the study


def load_conf(names=("sift", "sift_study")) -> tuple[dict, dict, dict]:
    """(dataset loader kwargs, rectify conf, {aligner name: impl conf}) from conf/."""
    rectify = OmegaConf.load(ROOT / "conf/rectify.yaml")
    loader = OmegaConf.to_container(OmegaConf.load(ROOT / "conf/dataset/synthetic.yaml").loader, resolve=True)
    aligners = {}
    for name in names:
        c = OmegaConf.merge({"rectify": rectify}, OmegaConf.load(ROOT / f"conf/aligner/{name}.yaml"))
        aligners[name] = OmegaConf.to_container(c.impl, resolve=True)
    return loader, OmegaConf.to_container(rectify), aligners


def run_places(loader: dict, rectify: dict, aligner_conf: dict, places: list[int]) -> list[dict]:
    cv2.setNumThreads(1)
    ds = instantiate(loader)
    aligners = {n: instantiate(c) for n, c in aligner_conf.items()}
    size = working_size(ds.width, ds.height, rectify["width"], rectify["height"])
    scale = eval_scale(ds.width, size[0], rectify["pyramid_levels"])

    def prepared(image_id):
        return pyramid_down(rectify_image(ds.read_image(image_id), size), rectify["pyramid_levels"])

    rows = []
    places = set(places)
    pairs = [p for p in ds.pairs if ds.record(p.map_id).place in places]
    taught = {}
    for p in pairs:
        m, q = ds.record(p.map_id), ds.record(p.query_id)
        if m.image_id not in taught:
            img = prepared(m.image_id)
            taught[m.image_id] = {n: a.teach(img) for n, a in aligners.items()}
        qimg = prepared(q.image_id)
        gt = p.gt_px * scale
        row = dict(place=q.place, traversal=q.traversal, gt=gt)
        for n, a in aligners.items():
            row[n] = abs(a.repeat(taught[m.image_id][n], qimg).shift_px - gt)
        rows.append(row)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=None, help="world seed (default: the conf's)")
    parser.add_argument("--places", type=int, default=None, help="number of places (default: the conf's)")
    parser.add_argument("--every", type=int, default=1, help="align every K-th place of the world only")
    parser.add_argument("--aligners", nargs="+", default=["sift", "sift_study"], help="conf/aligner names")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--csv", type=Path, default=None, help="write the per-pair errors here")
    args = parser.parse_args()
    os.environ.setdefault("MALLOC_TRIM_THRESHOLD_", str(256 << 20))
    loader, rectify, aligner_conf = load_conf(args.aligners)
    if args.seed is not None:
        loader["seed"] = args.seed
    if args.places is not None:
        loader["n_places"] = args.places

    t0 = time.perf_counter()
    places = list(range(0, loader["n_places"], max(1, args.every)))
    chunks = [c.tolist() for c in np.array_split(places, args.workers * 4) if len(c)]
    parts = Parallel(n_jobs=args.workers)(delayed(run_places)(loader, rectify, aligner_conf, c) for c in chunks)
    df = pd.DataFrame([r for part in parts for r in part])
    seconds = time.perf_counter() - t0

    ds = instantiate({**loader, "n_places": 1})  # the traversals' times (place 0) and the world's light
    world = ds.meta["world"]
    cond, hours, daylight = {}, {}, {}
    for r in ds.records:
        light = world.lighting_at(r.time)
        elev = float(np.degrees(np.arcsin(np.clip(light.sun_dir[2], -1, 1))))
        cond[r.traversal], hours[r.traversal], daylight[r.traversal] = condition_of_elevation(elev), light.hour, light.daylight
    map_cond = cond[loader["map_traversal"]]
    df["condition"] = df.traversal.map(cond)
    df["cross"] = df.condition != map_cond
    if args.csv:
        df.to_csv(args.csv, index=False)

    names = list(aligner_conf)
    print(f"world seed {loader['seed']}, {len(places)} of {loader['n_places']} places x {loader['n_traversals']} traversals, "
          f"map traversal {loader['map_traversal']} ({hours[loader['map_traversal']]:05.2f} h, {map_cond}); "
          f"errors in px at 320 wide, failure > {FAIL_PX:.0f} px; {seconds:.0f} s")
    head = f"{'trav':>4} {'hour':>5} {'cond':>8} {'dayl':>4} |" + "|".join(
        f" {n + ' mean':>15} {'median':>6} {'fail%':>5} " for n in names)
    print(head)
    print("-" * len(head))

    def line(label, sub):
        cells = "|".join(f" {sub[n].mean():15.1f} {sub[n].median():6.1f} {100 * (sub[n] > FAIL_PX).mean():5.1f} "
                         for n in names)
        return f"{label} |{cells}"

    for t, sub in df.groupby("traversal"):
        print(line(f"{t:4d} {hours[t]:5.1f} {cond[t]:>8} {daylight[t]:4.2f}", sub))
    print("-" * len(head))
    for label, sub in [("same-condition", df[~df.cross]), ("cross-condition", df[df.cross])] + [
            (f"query {c}", df[df.condition == c]) for c in ("day", "twilight", "night")]:
        if len(sub):
            print(line(f"{label:>20} {len(sub):4d}", sub))


if __name__ == "__main__":
    main()
