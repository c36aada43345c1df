"""Stage `code`: one digest file per stage and per plug-in, of exactly the project files each one runs.

Every other stage of dvc.yaml depends on its digest file instead of whole source folders
(``landmarks.artifacts.code_digest``), so a new aligner file re-runs only that aligner's stages. Writes
``<results>/<layout.code>/<stage>.json``, and for the stages that run one plug-in per DVC stage
(``PLUGIN_STAGES``) ``<results>/<layout.code>/<stage>/<name>.json``: ``{"sha256": ..., "files": [...]}``. The
digest's content depends on the files only, so an unchanged closure keeps its file's hash and DVC its stage cached.
It reads sources without importing them (each file parsed once).
"""

from __future__ import annotations

from hydra import compose
from omegaconf import DictConfig, OmegaConf

from landmarks.artifacts.atomic import write_json_atomic
from landmarks.artifacts.code_digest import ImportGraph, digest_files, target_modules
from landmarks.artifacts.project_sources import PACKAGES, search_path
from stages.cli import PROJECT_ROOT, layout_of, stage_main

SEARCH_PATH = search_path(PROJECT_ROOT)
# Stages that run one plug-in each: the params.yaml key whose entries are the plug-ins. (navigate runs the
# aligners that plan_navigation names; the plan holds their digests, so navigate's own digest leaves them out.)
PLUGIN_STAGES = {"align": "aligners", "generate_masks": "methods"}
# glue, and the stages whose code dependencies dvc.yaml lists by hand
NOT_DVC_STAGES = {"__init__", "cli", "detector_glue", "params", "code", "roster", "teach"}


def stage_modules() -> list[str]:
    return sorted(p.stem for p in (PROJECT_ROOT / "stages").glob("*.py") if p.stem not in NOT_DVC_STAGES)


def closure_digest(graph: ImportGraph, modules: set[str]) -> dict:
    files = graph.closure(sorted(modules))
    return {"sha256": digest_files(files, PROJECT_ROOT),
            "files": sorted(p.relative_to(PROJECT_ROOT).as_posix() for p in files)}


def digests(study: dict) -> dict[str, dict]:
    """``{relative file name: digest}`` for every stage and plug-in of ``study`` (params.yaml's composition)."""
    plugin_keys, graph = set(PLUGIN_STAGES.values()), ImportGraph(SEARCH_PATH, PACKAGES)
    shared = target_modules({k: v for k, v in study.items() if k not in plugin_keys})
    out = {}
    for stage in stage_modules():
        own = {f"stages.{stage}"} | shared
        if stage in PLUGIN_STAGES:
            for name, node in study[PLUGIN_STAGES[stage]].items():
                out[f"{stage}/{name}.json"] = closure_digest(graph, own | target_modules(node))
        else:
            out[f"{stage}.json"] = closure_digest(graph, own)
    return out


def run(cfg: DictConfig) -> None:
    study = OmegaConf.to_container(compose(config_name="study"), resolve=True)
    folder = layout_of(cfg).results_root / cfg.pipeline.layout.code
    found = digests(study)
    for name, digest in found.items():
        write_json_atomic(folder / name, digest)
    stale = [p for p in folder.rglob("*.json") if p.relative_to(folder).as_posix() not in found]
    for path in stale:
        path.unlink()  # a removed aligner's or stage's digest
    print(f"code digests: {len(found)} files -> {folder}")


main = stage_main(run)

if __name__ == "__main__":
    main()
