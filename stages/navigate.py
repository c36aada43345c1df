"""Stage `navigate`: teach and repeat in the synthetic world; does a robot get home with these landmarks?

``python -m stages.plan_navigation dataset=synthetic`` then ``python -m stages.navigate dataset=synthetic`` (both
with any ``navigate.combinations=[perfect,none,none-sift]``) runs ``landmarks.navigation.experiment`` (there: the
cost model) in the dataset's own world with the plan's combinations and latencies, and writes
``pipeline.layout.navigation`` (summary.json, trajectories.csv and .png, convergence.png, table.md, report.md and
.html; the header names detector precision, device, commit and configuration hash).

Each combination's drive is kept in ``pipeline.layout.navigation_drives`` under the digest of its inputs
(``drive_inputs``): a run after one aligner's change drives only the combinations that use it and reads the others
back (``landmarks.navigation.drive_cache``), with the same outputs as driving them all. Drives with measured
latencies depend on the machine's load and are always driven.
"""

from __future__ import annotations

import json
import time

from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from landmarks.artifacts import Layout, require
from landmarks.artifacts.atomic import atomic_dir, write_bytes_atomic, write_csv_atomic, write_json_atomic
from landmarks.artifacts.code_digest import sha256_file, target_modules
from landmarks.artifacts.project_sources import source_digests
from landmarks.artifacts.settings import settings_hash
from landmarks.navigation import OdometryError, RepeatSettings
from landmarks.navigation.combinations import detector_methods
from landmarks.navigation.drive_cache import DriveCache, library_versions
from landmarks.navigation.experiment import REFERENCES, Condition, NavigationSettings, navigate, parse_time
from landmarks.navigation.report import navigation_report, provenance
from stages.cli import (
    PROJECT_ROOT,
    StageError,
    build_component,
    component,
    git_revision,
    layout_of,
    params_hash,
    stage_main,
)
from stages.detector_glue import live_detector_of


def settings_of(cfg: DictConfig) -> NavigationSettings:
    nav, plain = cfg.navigate, OmegaConf.to_container(cfg.navigate, resolve=True)
    if nav.render not in ("pyramid", "direct"):
        raise StageError(f"navigate.render must be pyramid or direct, got {nav.render!r}")
    return NavigationSettings(
        teach_time=parse_time(nav.teach_time, "navigate.teach_time"),
        repeat=RepeatSettings(**{**plain["repeat"], "latency_s": None}),
        conditions=tuple(Condition(str(c.name), parse_time(c.time, f"navigate.conditions[{i}].time"),
                                   int(c.get("laps", 1)), None if c.get("teach") is None
                                   else parse_time(c.teach, f"navigate.conditions[{i}].teach"))
                         for i, c in enumerate(nav.conditions)),
        odometry=OdometryError(**plain["odometry"]), speed_mps=float(nav.speed_mps),
        map_spacing_m=float(nav.map_spacing_m), path_start_m=float(nav.path.start_m),
        path_length_m=None if nav.path.length_m is None else float(nav.path.length_m),
        corridor_m=float(nav.corridor_m), perfect_depth_m=float(nav.perfect_depth_m),
        direct_render=nav.render == "direct", pyramid_levels=int(cfg.rectify.pyramid_levels), seed=int(cfg.seed))


def aligner_of(cfg: DictConfig, name: str):
    aligner = name.split("-", 1)[1]
    try:
        return build_component(component(cfg, "aligner", aligner).impl)
    except Exception as exc:  # a missing or broken aligner config: Hydra's message, on one line
        raise StageError(f"{name}: cannot build aligner {aligner!r} ({str(exc).splitlines()[0]})") from None


def detector_of(cfg: DictConfig, layout: Layout, method: str):
    from landmarks.detect.weights import WeightsError

    try:
        return live_detector_of(cfg, layout.model_of(method) / f"{layout.fold(cfg.navigate.fold)}.pt")[0]
    except WeightsError as exc:
        raise StageError(str(exc)) from None


def check_plan(cfg: DictConfig, layout: Layout, plan: dict, configured: dict) -> None:
    """The plan must be of this configuration and these models (a run by hand may follow an edit or a training)."""
    stale = None
    asked = (configured["combinations"], configured["repeat"]["latency_s"])
    if (plan.get("requested"), plan.get("latency_mode")) != asked:
        stale = "navigate.combinations or navigate.repeat.latency_s"
    for name, drive in plan["drives"].items():
        method, aligner = name.split("-", 1)
        model = layout.model_of(method) / f"{layout.fold(cfg.navigate.fold)}.pt"
        if drive["aligner"] != OmegaConf.to_container(component(cfg, "aligner", aligner), resolve=True):
            stale = f"{name}'s aligner settings"
        elif "model" in drive and (not model.is_file() or drive["model"] != sha256_file(model)):
            stale = f"{name}'s detector"
    if stale:
        raise StageError(f"{layout.navigation_plan}: {stale} changed since the plan was made: run "
                         "`python -m stages.plan_navigation` (with the same overrides) first")


def drive_inputs(cfg: DictConfig, plan: dict, names: list[str]) -> dict[str, dict]:
    """Everything each of ``names``'s drives depends on: the stage's own parameters (dvc.yaml's) but the other
    combinations' latencies; the plan's record of its aligner and detector; the precision this CPU runs the detector
    in; the digest of the code it runs, computed now from the sources (a run by hand after an edit must not read
    back what the old code drove); and the versions of the libraries its numbers come from."""
    from landmarks.detect.precision import resolve_precision

    plain = {key: OmegaConf.to_container(cfg[key], resolve=True) for key in ("navigate", "dataset", "infer", "model")}
    shared = {"navigate": {k: v for k, v in plain["navigate"].items() if k not in ("combinations", "latencies")},
              "world": plain["dataset"]["loader"], "infer": plain["infer"], "model": plain["model"],
              "rectify": [int(cfg.rectify.pyramid_levels), int(cfg.rectify.reference_width)], "seed": int(cfg.seed),
              "precision": resolve_precision(str(cfg.infer.precision), "cpu"), "libraries": library_versions()}
    drives = {name: plan["drives"].get(name) for name in names}
    stage = {"stages.navigate"} | target_modules([plain["dataset"], plain["model"]])
    code = source_digests({name: stage | target_modules((drive or {}).get("aligner")) for name, drive in drives.items()},
                          PROJECT_ROOT)
    return {name: {**shared, "name": name, "latency_s": plan["latency_s"][name], "drive": drives[name],
                   "code": code[name]} for name in names}


def run(cfg: DictConfig) -> None:
    started, layout = time.perf_counter(), layout_of(cfg)
    settings, configured = settings_of(cfg), OmegaConf.to_container(cfg.navigate, resolve=True)
    plan = json.loads(require(layout.navigation_plan, "python -m stages.plan_navigation").read_text())
    names, latency = list(plan["combinations"]), plan["latency_s"]
    baseline = cfg.pipeline.baseline.method
    check_plan(cfg, layout, plan, configured)
    cache = DriveCache(layout.navigation_drives)
    keyed = [name for name in names if latency[name] is not None]
    keys = {name: settings_hash(inputs) for name, inputs in drive_inputs(cfg, plan, keyed).items()}
    done = {name: drive for name, key in keys.items() if (drive := cache.load(name, key)) is not None}
    aligners = {name: aligner_of(cfg, name) for name in names if name not in REFERENCES and name not in done}
    detectors = {m: detector_of(cfg, layout, m) for m in detector_methods(aligners, baseline)}
    dataset = instantiate(cfg.dataset.loader)  # its own world and camera; after every cheap check
    if "world" not in dataset.meta or "camera" not in dataset.meta:
        raise StageError(f"dataset {cfg.dataset.name!r} is not simulated: navigate needs dataset=synthetic")
    if done:
        print(f"navigate: {', '.join(done)} read back from {cache.root} (their inputs are unchanged)")

    def keep(drive):
        if drive.name in keys:
            try:
                cache.save(drive, keys[drive.name])
            except OSError as exc:  # a full disk or a read-only folder costs the cache, not the run
                print(f"navigate: {cache.path(drive.name, keys[drive.name])}: not kept ({exc.strerror or exc})")

    result = navigate(dataset.meta["world"], dataset.meta["camera"], settings, names, aligners, detectors, latency,
                      done=done, on_drive=keep)
    report = navigation_report(result, configured, latency,
                               provenance(str(cfg.infer.precision), git_revision(), params_hash(cfg)),
                               cfg.dataset.name)
    seconds = time.perf_counter() - started
    with atomic_dir(layout.navigation) as out:
        write_json_atomic(out / "summary.json", report.summary)
        write_csv_atomic(out / "trajectories.csv", report.steps)
        for name, data in report.files.items():
            write_bytes_atomic(out / name, data)
    write_json_atomic(layout.navigation_timing, {"seconds": seconds})  # apart: the navigation folder reproduces
    print(report.table)
    print(f"navigate: {len(result.runs)} runs in {seconds:.0f} s -> {layout.navigation}")


main = stage_main(run)

if __name__ == "__main__":
    main()
