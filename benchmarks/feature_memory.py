"""What each local-feature baseline costs to carry (issue 31): its weights on disk and the peak resident memory of a
process that builds it and aligns the first pairs of stromovka, each baseline in a process of its own (as
``benchmarks/sift_memory.py`` measures SIFT: ``ru_maxrss``).

    PYTHONPATH=src:. python benchmarks/feature_memory.py [--aligners sift,xfeat,...] [--data ../shared/data] \
        [--pairs 20]

Prints per aligner: its weights files' megabytes, the process's peak resident memory before the aligner is built
(Python, torch, OpenCV, the images) and after it aligned ``--pairs`` pairs, and their difference.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASELINES = "sift,xfeat,aliked,aliked_lightglue,disk_lightglue,xfeat_lighterglue"


def weights_of(node) -> list[str]:
    """Every ``weights`` path in a composed aligner node."""
    if isinstance(node, dict):
        return [v for k, v in node.items() if k == "weights" and isinstance(v, str)] + \
            [w for v in node.values() for w in weights_of(v)]
    return []


def one(name: str, data: Path, pairs: int) -> dict:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf
    from sift_speed import real_groups

    from stages.cli import CONFIG_DIR, build_component

    group = real_groups(data)[1]  # stromovka
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        node = compose(config_name="config", overrides=[f"+aligner={name}"]).aligner.impl
    aligner = build_component(node)
    for m, q, _ in group.pairs[:pairs]:
        aligner(group.images[m], group.images[q])
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    files = [ROOT / w for w in weights_of(OmegaConf.to_container(node, resolve=True))]
    return {"weights_mb": sum(f.stat().st_size for f in files) / 1e6, "before_mb": before, "after_mb": after}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--aligners", default=BASELINES)
    parser.add_argument("--data", type=Path, default=ROOT / ".." / "shared" / "data")
    parser.add_argument("--pairs", type=int, default=20)
    parser.add_argument("--one", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if not args.data.is_dir():
        print(f"skipped: no data folder at {args.data} (see ../shared/data/README.md)")
        return
    if args.one:
        print(json.dumps(one(args.one, args.data, args.pairs)))
        return
    print("| aligner | weights MB | peak RSS before / after MB | aligner's share MB |")
    print("|---|---|---|---|")
    for name in args.aligners.split(","):
        out = subprocess.run([sys.executable, __file__, "--one", name, "--data", str(args.data),
                              "--pairs", str(args.pairs)], capture_output=True, text=True, check=True)
        r = json.loads(out.stdout.strip().splitlines()[-1])
        print(f"| {name} | {r['weights_mb']:.1f} | {r['before_mb']:.0f} / {r['after_mb']:.0f} | "
              f"{r['after_mb'] - r['before_mb']:.0f} |", flush=True)


if __name__ == "__main__":
    main()
