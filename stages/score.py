"""Stage `score`: errors, CDFs, failure rates, intervals and timings of every combination aligned on a dataset.

Reads the alignment CSVs of every seed of ``pipeline.seeds`` (``<results>/<dataset>/seeds/<seed>/alignment/*.csv``,
the baseline's ``<results>/<dataset>/alignment/``) and scores each combination and the no-information reference
(``score.reference``: a constant estimate) with the seeds' pairs pooled (``landmarks.evaluate.scoring``). Writes
``layout.scores`` (``scores.json``, DVC metrics), its seconds apart in ``layout.timings`` (``timings.json``: the
scores' bytes are then the same on every run) and ``layout.cdf`` (``cdf.csv``, a DVC plot).
"""

from __future__ import annotations

from hydra import compose
from omegaconf import DictConfig, OmegaConf

from landmarks.artifacts.alignments import load_runs
from landmarks.artifacts.atomic import write_csv_atomic, write_json_atomic
from landmarks.artifacts.commands import dataset_args
from landmarks.artifacts.rectified import Rectified
from landmarks.artifacts.settings import settings_hash
from landmarks.artifacts.timings import SCORE_TIMING_KEYS, split_each
from landmarks.evaluate.scoring import score_dataset, unscored_dataset
from landmarks.evaluate.settings import ScoreSettings
from stages.cli import StageError, layout_of, scored_combinations, stage_main, task_overrides


def aligner_settings(cfg: DictConfig, aligners: list[str]) -> dict[str, str]:
    """Each aligner's ``settings_hash`` as the align stage records it: the picked one (``+aligner=``) with the
    command line's overrides of it (``aligner.impl.x=...``), every other one composed with the rest of the command
    line (those overrides address the picked aligner only)."""
    picked = cfg.get("aligner")
    rest = task_overrides()
    out = {}
    for name in aligners:
        composed = picked if picked is not None and picked.name == name else \
            compose(config_name="config", overrides=[*rest, f"+aligner={name}"]).aligner
        out[name] = settings_hash(OmegaConf.to_container(composed.impl, resolve=True))
    return out


def no_pairs_line(cfg: DictConfig, rect: Rectified) -> str:
    """Why a rectified artifact without evaluation pairs cannot be scored: no ground truth (a recording without
    its ground-truth file has no pair at all), or ground truth whose pairs the split evaluates none of."""
    if rect.meta.get("n_pairs", len(rect.pairs)) == 0 or not rect.meta.get("has_ground_truth", True):
        gt_file, root = cfg.dataset.loader.get("ground_truth_file"), cfg.dataset.loader.get("root")
        where = f" ({root}/{gt_file})" if gt_file and root else f" ({gt_file})" if gt_file else ""
        return (f"{rect.root}: no evaluation pairs: the recording has no ground truth{where}, so its alignments "
                f"cannot be scored; add it (traversal,place,shift_px) and re-run `{rect.command('stages.rectify')}`")
    return (f"{rect.root}: ground truth was given but no pair is evaluated; nothing to score (check dataset.split "
            f"and the map traversal, then re-run `{rect.command('stages.rectify')}`)")


def run(cfg: DictConfig) -> None:
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified, dataset_args(task_overrides(), cfg.dataset.name))
    has_ground_truth = rect.meta.get("has_ground_truth", True)
    if not rect.eval_pairs:
        raise StageError(no_pairs_line(cfg, rect))
    combos = scored_combinations(cfg)
    hashes = aligner_settings(cfg, list(dict.fromkeys(c.aligner for c in combos)))
    settings = {c.name: hashes[c.aligner] for c in combos}
    runs = load_runs(layout, rect, combos, cfg.pipeline.seeds, settings)
    settings = ScoreSettings.from_dict(OmegaConf.to_container(cfg.score, resolve=True))
    kw = dict(width=float(rect.meta["eval_width"]), rectified=rect.identity)
    if has_ground_truth:
        result = score_dataset(runs, settings, **kw)
    else:
        result = unscored_dataset(runs, settings, dataset=rect.meta["dataset"], **kw)
    print("\n".join(result.lines))
    rect.check_unchanged()
    scores, timings = split_each(result.scores, SCORE_TIMING_KEYS)
    write_json_atomic(layout.timings, timings)  # first: a reader never finds new scores beside old seconds
    write_json_atomic(layout.scores, scores)
    write_csv_atomic(layout.cdf, result.cdf)


main = stage_main(run)

if __name__ == "__main__":
    main()
