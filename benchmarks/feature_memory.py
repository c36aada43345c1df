"""What each local-feature baseline costs to carry (issue 31): its weights on disk and the peak resident memory of a
process that builds it and aligns the first pairs of stromovka, each baseline in a process of its own (as
``benchmarks/sift_memory.py`` measures SIFT: ``ru_maxrss``).

    python -m benchmarks.feature_memory [--aligners sift,xfeat,...] [--data ../shared/data] [--pairs 20] \
        [key=value ...]

Prints per aligner: its weights files' megabytes, the process's peak resident memory before the aligner is built
(Python, torch, OpenCV, the images) and after it aligned ``--pairs`` pairs, and their difference. The pairs are the
pipeline's (``benchmarks.sift_speed.real_groups``), the aligner is conf's, both composed with the ``key=value``
overrides as a stage composes them (``stages.cli.compose_config``).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
from pathlib import Path

from benchmarks import add_overrides, parse_args

ROOT = Path(__file__).resolve().parents[1]
BASELINES = "sift,xfeat,aliked,aliked_lightglue,disk_lightglue,xfeat_lighterglue"


def weights_of(node) -> list[str]:
    """Every ``weights`` path in a composed aligner node."""
    if isinstance(node, dict):
        return [v for k, v in node.items() if k == "weights" and isinstance(v, str)] + \
            [w for v in node.values() for w in weights_of(v)]
    return []


def one(name: str, data: Path | None, pairs: int, overrides: list[str]) -> dict | None:
    from omegaconf import OmegaConf

    from benchmarks.sift_speed import real_groups
    from stages.cli import build_component, compose_config, resolve_path

    groups = real_groups(data, overrides)
    if groups is None:
        return None
    group = groups[1]  # stromovka
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    with compose_config([f"+aligner={name}", *overrides]) as cfg:
        node = cfg.aligner.impl
        aligner = build_component(node)
    for m, q, _ in group.pairs[:pairs]:
        aligner(group.images[m], group.images[q])
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    files = [resolve_path(w) for w in weights_of(OmegaConf.to_container(node, resolve=True))]
    return {"weights_mb": sum(f.stat().st_size for f in files) / 1e6, "before_mb": before, "after_mb": after}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--aligners", default=BASELINES)
    parser.add_argument("--data", type=Path, default=None,
                        help="a folder holding planetarium/ and stromovka/ (default: each conf's dataset.loader.root)")
    parser.add_argument("--pairs", type=int, default=20)
    parser.add_argument("--one", help=argparse.SUPPRESS)
    add_overrides(parser)
    args = parse_args(parser)
    if args.one:
        print(json.dumps(one(args.one, args.data, args.pairs, args.overrides)))
        return
    print("| aligner | weights MB | peak RSS before / after MB | aligner's share MB |")
    print("|---|---|---|---|")
    data = ["--data", str(args.data)] if args.data is not None else []
    for name in args.aligners.split(","):
        out = subprocess.run([sys.executable, "-m", "benchmarks.feature_memory", "--one", name, *data,
                              "--pairs", str(args.pairs), *args.overrides], cwd=ROOT, capture_output=True, text=True,
                             check=True)
        r = json.loads(out.stdout.strip().splitlines()[-1])
        if r is None:  # the data set is missing: the process said so
            print(out.stdout.strip().splitlines()[0])
            return
        print(f"| {name} | {r['weights_mb']:.1f} | {r['before_mb']:.0f} / {r['after_mb']:.0f} | "
              f"{r['after_mb'] - r['before_mb']:.0f} |", flush=True)


if __name__ == "__main__":
    main()
