"""`python -m stages.teach +method=<m> +aligner=<a>`: one traversal of a rectified dataset as a route map file.

Not a DVC stage: the command a researcher runs to put a combination of the study on a robot (docs/robot.md). It
reads the rectified dataset, the combination's aligner (its composed settings: the hash the alignment CSVs record)
and, for a landmark aligner, the trained detector of ``teach.fold``; teaches every place of ``teach.traversal``
(``landmarks.navigation.route_map.RouteMap.teach``) and writes one file (``RouteMap.save``) holding the places, the
teach-time side, the detector's weights, the aligner's weights files and the provenance.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from landmarks.artifacts.code_digest import sha256_file
from landmarks.artifacts.commands import dataset_args
from landmarks.artifacts.rectified import Rectified
from landmarks.navigation.route_map import Place, RouteMap
from landmarks.navigation.route_map_file import SUFFIX, weights_values
from stages.cli import (
    StageError,
    aligner_settings_hash,
    build_component,
    component,
    git_revision,
    layout_of,
    resolve_path,
    selected_combinations,
    stage_main,
    task_overrides,
    uses_detections,
)
from stages.detector_glue import live_detector_of


def taught_records(rect: Rectified, traversal: int | None):
    records = rect.records
    if traversal is None:
        pairs = rect.eval_pairs or rect.pairs
        if not pairs:
            raise StageError(f"{rect.root}: no pairs name a map traversal: give teach.traversal=<index>")
        traversal = rect.record_by_id[pairs[0].map_id].traversal
    chosen = sorted((r for r in records if r.traversal == traversal), key=lambda r: r.place)
    if not chosen:
        known = sorted({r.traversal for r in records})
        raise StageError(f"teach.traversal={traversal}: no such traversal in {rect.root} (0-{known[-1]})")
    return traversal, chosen


def detector_of(cfg: DictConfig, layout, method: str):
    """The detector of ``teach.fold``, its weights and the settings the map records, and its file."""
    path = layout.model_of(method) / f"{layout.fold(cfg.teach.fold)}.pt"
    detector, model, filters = live_detector_of(cfg, path)
    spec = {"builder": OmegaConf.to_container(cfg.model.builder, resolve=True),
            "pretrained": cfg.model.get("weights") is not None, "filters": filters}
    return detector, model.state_dict(), spec, path


def run(cfg: DictConfig) -> None:
    combos = selected_combinations(cfg)
    if cfg.get("method") is None or cfg.get("aligner") is None or len(combos) != 1:
        raise StageError("teach needs one combination: +method=<m> +aligner=<a> (none for the baseline's method)")
    combo = combos[0]
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified, dataset_args(task_overrides(), cfg.dataset.name))
    traversal, records = taught_records(rect, cfg.teach.traversal)
    aligner_cfg = component(cfg, "aligner", combo.aligner)
    spec = OmegaConf.to_container(aligner_cfg.impl, resolve=True)
    aligner = build_component(aligner_cfg.impl)
    detector = state = detector_settings = model_path = None
    if uses_detections(aligner_cfg):
        if combo.method == cfg.pipeline.baseline.method:
            raise StageError(f"aligner {combo.aligner!r} needs detections: pick a mask method (+method=...)")
        detector, state, detector_settings, model_path = detector_of(cfg, layout, combo.method)
    spacing = float(rect.meta.get("source_meta", {}).get("place_spacing_m") or cfg.teach.place_spacing_m)
    places = [Place(r.image_id, r.place * spacing, float(r.time)) for r in records]
    images = {r.image_id: rect.eval_image(r.image_id) for r in records}
    provenance = {"commit": git_revision(), "dataset": cfg.dataset.name, "rectified": rect.identity,
                  "traversal": traversal, "combination": combo.name, "seed": int(cfg.seed), "place_spacing_m": spacing,
                  "settings_hash": aligner_settings_hash(cfg, combo.aligner),
                  "detector_sha256": sha256_file(model_path) if model_path else None,
                  "rectify": {"working_size": rect.meta["working_size"], "pyramid_levels": rect.meta["pyramid_levels"],
                              "eval_size": list(rect.eval_shape[::-1])}}
    route = RouteMap.teach(images, places, aligner, detector,
                           info={"aligner": spec, "detector": detector_settings, "provenance": provenance})
    out = resolve_path(cfg.teach.out) if cfg.teach.out else layout.root / "route_maps" / f"{combo.name}{SUFFIX}"
    route.save(out, state, {name: resolve_path(name) for name in weights_values(spec)})
    size = Path(out).stat().st_size
    print(f"{combo.name}: taught traversal {traversal} ({len(places)} places, {places[0].distance_m:.1f}-"
          f"{places[-1].distance_m:.1f} m) -> {out} ({size / 1e6:.2f} MB, {size / len(places) / 1e3:.0f} kB a place)")


main = stage_main(run)

if __name__ == "__main__":
    main()
