"""Every config composes, every component instantiates, and dvc.yaml's outputs are the stages' own paths."""

from __future__ import annotations

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.utils import get_class, get_method

from stages.cli import CONFIG_DIR, PROJECT_ROOT, all_combinations, layout_of

GROUPS = {g: sorted(p.stem for p in (Path(CONFIG_DIR) / g).glob("*.yaml")) for g in ("dataset", "method", "aligner", "model")}


@pytest.fixture(scope="module")
def hydra_ctx():
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        yield


def test_default_config_composes(hydra_ctx):
    cfg = compose(config_name="config")
    assert cfg.dataset.name == "synthetic" and "method" not in cfg and "aligner" not in cfg
    # the study's 4 mask methods and the persistent one x 7 aligners + the baselines (SIFT and the learned local
    # features), the strongest first
    combos = all_combinations(cfg, extras=False)
    assert len(combos) == 5 * 7 + len(cfg.pipeline.baselines) and len(cfg.pipeline.baselines) >= 4
    assert "persistent" in cfg.pipeline.methods
    assert combos[0].name == f"{cfg.pipeline.baseline.method}-{cfg.pipeline.baseline.aligner}"
    assert {"sift", "xfeat", "aliked_lightglue", "disk_lightglue"} <= set(cfg.pipeline.baselines)


@pytest.mark.parametrize("dataset", GROUPS["dataset"])
def test_every_dataset_composes(hydra_ctx, dataset):
    # A user's recordings (folders, rosbag) are named after their root folder, so two never share results.
    recording = dataset in ("folders", "rosbag")
    root = ["dataset.loader.root=/data/parking lot 2"] if recording else []
    cfg = compose(config_name="config", overrides=[f"dataset={dataset}", *root])
    assert cfg.dataset.name == ("parking_lot_2" if recording else dataset)
    assert cfg.dataset.loader.name == cfg.dataset.name
    get_method(cfg.dataset.loader._target_)
    get_class(cfg.dataset.split._target_)


@pytest.mark.parametrize("group", ["method", "aligner"])
def test_every_method_and_aligner_composes_and_names_itself(hydra_ctx, group):
    for name in GROUPS[group]:
        cfg = compose(config_name="config", overrides=[f"+{group}={name}"])
        node = cfg[group]
        assert node.name == name, f"conf/{group}/{name}.yaml must say name: {name}"
        if node.impl is not None:
            get_class(node.impl._target_)


def test_pipeline_lists_only_existing_components(hydra_ctx):
    cfg = compose(config_name="config")
    for combo in all_combinations(cfg):
        assert combo.method in GROUPS["method"] and combo.aligner in GROUPS["aligner"]
    for d in cfg.pipeline.datasets:
        assert d in GROUPS["dataset"]


@pytest.fixture(scope="module")
def dvc_index():
    """dvc.yaml's stages as DVC reads them (variables from params.yaml resolved)."""
    from dvc.repo import Repo

    with Repo(str(PROJECT_ROOT)) as repo:
        yield repo.index


def test_dvc_outputs_are_the_layouts_paths(hydra_ctx, dvc_index):
    cfg = compose(config_name="config")
    outs = {}
    for stage in dvc_index.stages:
        outs[stage.addressing] = {str(Path(o.fs_path).relative_to(PROJECT_ROOT)) for o in stage.outs}
    for dataset in cfg.pipeline.datasets:
        layout = layout_of(cfg, dataset)
        rel = lambda p: str(p.relative_to(PROJECT_ROOT))  # noqa: E731
        assert rel(layout.rectified) in outs[f"rectify@{dataset}"]
        baseline = cfg.pipeline.baseline
        produced = set().union(*outs.values())
        for combo in all_combinations(cfg):
            assert rel(layout.alignment_csv(combo.method, combo.aligner)) in produced or combo.method != baseline.method
        assert rel(layout.alignment_csv(baseline.method, baseline.aligner)) in produced
        for path in (layout.scores, layout.cdf, layout.stats, layout.report, layout.report_html, layout.figures,
                     layout.method_metrics, layout.timings, layout.timing_report):
            assert rel(path) in produced, f"no dvc.yaml stage outputs {rel(path)}"
        # every stage's seconds are an output of that stage (issue 30: apart from its results)
        for aligner in cfg.pipeline.baselines:  # each baseline its own stage, once per dataset (no seed)
            assert rel(layout.alignment_timing_csv(baseline.method, aligner)) in outs[f"align_baseline@{dataset}-{aligner}"]
        for seed in cfg.pipeline.seeds:
            seeded = layout.for_seed(seed)
            for method in cfg.pipeline.methods:
                key = f"{dataset}-{method}-{seed}"
                assert rel(layout.masks_timing(method)) in outs[f"generate_masks@{dataset}-{method}"]
                assert rel(seeded.training_timing(method)) in outs[f"train@{key}"]
                assert rel(seeded.detections_timing(method)) in outs[f"infer@{key}"]
                for aligner in cfg.pipeline.method_aligners:
                    assert rel(seeded.alignment_timing_csv(method, aligner)) in outs[f"align@{dataset}-{method}-{aligner}-{seed}"]
    synthetic = layout_of(cfg, "synthetic")
    assert rel(synthetic.navigation) in outs["navigate"] and rel(synthetic.navigation_timing) in outs["navigate"]
    assert rel(synthetic.results_root / cfg.pipeline.layout.summary) in outs["summary"]


def test_summary_depends_on_every_datasets_scores(hydra_ctx, dvc_index):
    """DVC cannot make a dependency list from pipeline.datasets, so dvc.yaml writes the summary's score files out."""
    cfg = compose(config_name="config")
    (summary,) = [s for s in dvc_index.stages if s.addressing == "summary"]
    deps = {Path(d.fs_path) for d in summary.deps}
    scores = {d for d in deps if d.name == cfg.pipeline.layout.scores}
    assert scores == {layout_of(cfg, d).scores for d in cfg.pipeline.datasets}, \
        "dvc.yaml's summary stage must depend on the scores of exactly pipeline.yaml's datasets"


def test_stages_depend_on_the_rectified_identity_not_on_its_thousands_of_files(hydra_ctx, dvc_index):
    """meta.json's identity covers every table, image and setting of a rectified folder (and every reader checks
    each image against files.json), so a stage that reads the folder depends on that one file: DVC then hashes one
    small file per stage on a no-op `dvc repro`, not the folder's thousands (issue 30). Only rectify tracks it."""
    from landmarks.artifacts.rectified import META_JSON

    cfg = compose(config_name="config")
    assert cfg.pipeline.layout.rectified_meta == META_JSON
    folders = {layout_of(cfg, d).rectified for d in cfg.pipeline.datasets}
    readers = 0
    for stage in dvc_index.stages:
        for dep in stage.deps:
            path = Path(dep.fs_path)
            assert path not in folders, f"{stage.addressing} depends on the whole {path}: depend on {META_JSON}"
            readers += path.parent in folders and path.name == META_JSON
    assert readers >= 10


def test_check_params_is_upstream_of_every_stage(dvc_index):
    """Every stage tracks params.yaml keys (or an output of one that does), so `dvc repro` of any target first runs
    check_params when conf/ or params.yaml changed, and stops there if they disagree."""
    import networkx as nx

    graph = dvc_index.graph  # edges point from a stage to the stages it depends on
    (check,) = [s for s in graph.nodes if s.addressing == "check_params"]
    assert {s for s in graph.nodes if s is not check} == nx.ancestors(graph, check)


def _imported_files(module: str) -> set[Path]:
    """Project source files that ``module`` runs when imported, transitively (the code stage's own walker)."""
    from landmarks.artifacts.code_digest import imported_files

    return imported_files([module], (PROJECT_ROOT / "src", PROJECT_ROOT), ("landmarks", "stages"))


CODE_DIGESTS = "${pipeline.results}/${pipeline.layout.code}/"
HAND_LISTED = ("check_params", "code")  # upstream of the digests: their code dependencies are folders


def test_every_stage_depends_on_the_digest_of_its_own_code():
    """A stage's output is a function of its code. check_params and code list folders that hold every project file
    they import; every other stage depends on its digest file (``<stage>.json``, or ``<stage>/<plug-in>.json`` for
    the stages that run one aligner or mask method) and on no source folder, so that only its own code re-runs it."""
    import re

    import yaml

    from stages.code import PLUGIN_STAGES, stage_modules

    stages = yaml.safe_load((PROJECT_ROOT / "dvc.yaml").read_text())["stages"]
    assert {s for s in HAND_LISTED if s in stages} == set(HAND_LISTED)
    for name, spec in stages.items():
        body = spec.get("do", spec)
        module = re.search(r"python -m stages\.(\w+)", body["cmd"]).group(1)
        deps = body.get("deps", [])
        if name in HAND_LISTED:
            folders = [PROJECT_ROOT / d for d in deps if "${" not in d]
            for path in _imported_files(f"stages.{module}"):
                assert any(path == d or d in path.parents for d in folders), (
                    f"dvc.yaml stage {name!r} imports {path.relative_to(PROJECT_ROOT)} but does not depend on it")
            continue
        assert module in stage_modules(), f"{name}: stages.{module} has no digest (stages/code.py NOT_DVC_STAGES)"
        code = [d for d in deps if d.startswith(CODE_DIGESTS)]
        assert not [d for d in deps if d.startswith(("src/", "stages"))], f"{name} lists source folders"
        if module in PLUGIN_STAGES:
            plugin_digest = re.escape(CODE_DIGESTS + module) + r"/\$\{[\w.]+\}\.json"
            assert len(code) == 1 and re.fullmatch(plugin_digest, code[0]), code
        else:
            assert f"{CODE_DIGESTS}{module}.json" in code, (name, code)


@pytest.fixture(scope="module")
def study(hydra_ctx):
    from omegaconf import OmegaConf

    return OmegaConf.to_container(compose(config_name="study"), resolve=True)


def test_a_digest_holds_its_stage_its_plug_in_and_their_imports_only(study):
    """Each digest lists exactly the walker's closure of its stage module and its config's _target_ modules:
    fused's holds the coarse aligner and SIFT it composes; template's holds no other aligner; one mask method's
    chain holds no other method; training holds no aligner and no mask method."""
    from stages.code import digests

    found = {name: set(d["files"]) for name, d in digests(study).items()}
    align = "src/landmarks/align/"
    assert {f"{align}fused.py", f"{align}template.py", f"{align}sift.py"} <= found["align/fused.json"]
    assert {f"{align}conv.py", f"{align}fused.py", f"{align}steered.py"}.isdisjoint(found["align/template.json"])
    assert "stages/align.py" in found["align/template.json"]
    masks = "src/landmarks/masks/"
    assert f"{masks}optflow.py" in found["generate_masks/optflow.json"]
    assert {f"{masks}autodidact.py", f"{masks}temporal.py"}.isdisjoint(found["generate_masks/optflow.json"])
    assert not any(f.startswith((align, f"{masks}optflow", f"{masks}temporal")) for f in found["train.json"])
    for name, files in found.items():
        stage = name.split("/")[0].removesuffix(".json")
        assert {p.relative_to(PROJECT_ROOT).as_posix() for p in _imported_files(f"stages.{stage}")} <= files, name


def test_command_line_normalisation():
    """`method=`/`aligner=` mean `+method=`/`+aligner=`, and -m may come anywhere (argparse wants it first)."""
    from stages.cli import _normalise_selection_overrides

    argv = ["dataset=stromovka", "-m", "method=optflow,temporal", "+aligner=conv", "rectify.width=320"]
    assert _normalise_selection_overrides(argv) == [
        "-m", "dataset=stromovka", "+method=optflow,temporal", "+aligner=conv", "rectify.width=320"]
    assert _normalise_selection_overrides(["+aligner=template", "-m"]) == ["-m", "+aligner=template"]


# params.yaml: conf/study.yaml composed (DVC's Hydra composition), what dvc.yaml reads and tracks.

PROJECT_FILES = ("stages", "conf", "dvc.yaml", "params.yaml", ".dvc/config")


def _python(cwd: Path, *args: str, **env: str):
    """``python *args`` in ``cwd`` with ``cwd``'s stages first on the path (the library from this checkout)."""
    import os
    import subprocess
    import sys

    path = os.pathsep.join([str(cwd), str(PROJECT_ROOT / "src"), os.environ.get("PYTHONPATH", "")])
    env = {**{k: v for k, v in os.environ.items() if k != "DVC_ROOT"}, "PYTHONPATH": path, **env}
    return subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True, env=env)


def test_params_yaml_is_the_composition_of_conf():
    """The committed params.yaml is what DVC's compose_and_dump writes from conf/ (`python -m stages.params`)."""
    proc = _python(PROJECT_ROOT, "-m", "stages.params", "--check")
    assert proc.returncode == 0, f"{proc.stderr.strip()}\n(after an edit to conf/: `python -m stages.params`)"


def test_params_yaml_holds_every_option():
    """Every mask method and aligner of conf/, and every dataset that composes without a command line (folders
    and rosbag need their root), has its own key (conf/study.yaml is generated from the folders)."""
    import yaml

    params = yaml.safe_load((PROJECT_ROOT / "params.yaml").read_text())
    assert sorted(params["methods"]) == GROUPS["method"]
    assert sorted(params["aligners"]) == GROUPS["aligner"]
    needs_root = {"folders", "rosbag"}
    assert sorted(params["datasets"]) == [d for d in GROUPS["dataset"] if d not in needs_root]
    assert set(params["pipeline"]["datasets"]) <= set(params["datasets"])
    for name, node in [*params["methods"].items(), *params["aligners"].items(), *params["datasets"].items()]:
        assert node["name"] == name


@pytest.fixture(scope="module")
def project_copy(tmp_path_factory):
    """The stages, conf/ and the DVC files in a scratch folder, with one aligner value changed in conf/."""
    import shutil

    root = tmp_path_factory.mktemp("project")
    for name in PROJECT_FILES:
        src, dst = PROJECT_ROOT / name, root / name
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.is_dir():
            shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(src, dst)
    aligner = root / "conf" / "aligner" / "template.yaml"
    aligner.write_text(aligner.read_text().replace("vertical_slack_px: 30.0", "vertical_slack_px: 20.0"))
    return root


def _refresh(project: Path) -> None:
    proc = _python(project, "-m", "stages.params")
    assert proc.returncode == 0, proc.stderr


def test_stale_params_stop_dvc_runs_with_one_line(project_copy):
    """An edit to conf/ that params.yaml has not followed stops check_params and every stage that this project's DVC
    runs (DVC_ROOT: one line naming the refresh command); a stage run by hand reads conf/ and is not stopped."""
    (project_copy / "params.yaml").unlink(missing_ok=True)
    missing = _python(project_copy, "-m", "stages.params", "--check")
    assert missing.returncode == 2 and missing.stderr.startswith("error: params.yaml is missing: run `python -m")
    (project_copy / "params.yaml").write_text((PROJECT_ROOT / "params.yaml").read_text())  # as committed
    check = _python(project_copy, "-m", "stages.params", "--check")
    stage = _python(project_copy, "-m", "stages.rectify", "--cfg", "job", DVC_ROOT=str(project_copy))
    for proc in (check, stage):
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("error: params.yaml is stale at aligners.")
        assert "run `python -m stages.params`" in proc.stderr
    assert _python(project_copy, "-m", "stages.rectify", "--cfg", "job").returncode == 0
    _refresh(project_copy)
    assert _python(project_copy, "-m", "stages.params", "--check").returncode == 0
    fresh = _python(project_copy, "-m", "stages.rectify", "--cfg", "job", DVC_ROOT=str(project_copy))
    assert fresh.returncode == 0 and "vertical_slack_px" not in fresh.stdout, fresh.stderr


def test_changing_one_aligner_reruns_only_its_stages(project_copy):
    """DVC's own params check per stage, on the lock it would record for the committed params.yaml: after an edit
    to conf/aligner/template.yaml, only that aligner's align stages change, those of the aligners composing it
    (fused: its coarse aligner), plan_navigation (which may name any aligner) and the ceiling study's row of
    fused."""
    import yaml
    from dvc.repo import Repo

    before = yaml.safe_load((PROJECT_ROOT / "params.yaml").read_text())
    _refresh(project_copy)
    after = yaml.safe_load((project_copy / "params.yaml").read_text())
    changed_aligners = {a for a in after["aligners"] if after["aligners"][a] != before["aligners"][a]}
    assert "template" in changed_aligners and after["aligners"]["template"]["impl"]["vertical_slack_px"] == 20.0
    assert {k for k in after if after[k] != before[k]} == {"aligners"}

    scratch = project_copy / "dvc_project"
    (scratch / ".dvc").mkdir(parents=True)
    for name in ("dvc.yaml", ".dvc/config"):
        (scratch / name).write_text((project_copy / name).read_text())
    (scratch / "params.yaml").write_text((PROJECT_ROOT / "params.yaml").read_text())
    with Repo(str(scratch), uninitialized=True) as repo:
        stages = list(repo.index.stages)
        for stage in stages:
            for dep in stage.params:
                dep.save()  # the values dvc.lock records for the committed params.yaml
        (scratch / "params.yaml").write_text((project_copy / "params.yaml").read_text())
        rerun = {s.name for s in stages if any(dep.workspace_status() for dep in s.params)}
    params = yaml.safe_load((PROJECT_ROOT / "params.yaml").read_text())
    cfg = params["pipeline"]
    # the ceiling study runs each of its aligners in a stage of its own (fused composes template)
    ceiling = {f"ceiling_align@{a}" for a in changed_aligners & set(params["studies"]["ceiling"]["aligners"])}
    expected = {"plan_navigation"} | ceiling | {
        f"{stage}@{d}-{m}-{a}-{seed}"
        for stage, aligners in (("align", cfg["method_aligners"]),)
        for a in aligners if a in changed_aligners
        for d in cfg["datasets"] for m in cfg["methods"] for seed in cfg["seeds"]}
    assert rerun == expected


def test_the_results_layout_keeps_datasets_seeds_and_pooled_detectors_apart(tmp_path):
    """Every artifact of one dataset is under its own folder; what a seed changes is under seeds/<seed>/; the pooled
    detector a dataset starts from is outside every dataset's folder and named after the dataset it leaves out."""
    from omegaconf import OmegaConf

    from landmarks.artifacts import Layout

    names = OmegaConf.to_container(OmegaConf.load(PROJECT_ROOT / "conf" / "pipeline.yaml").layout)
    a0 = Layout(tmp_path / "stromovka", names, 0, "none")
    a1, b0 = a0.for_seed(1), Layout(tmp_path / "planetarium", names, 0, "none")
    assert a0.model_of("optflow") != a1.model_of("optflow") and a0.model_of("optflow") != b0.model_of("optflow")
    assert a0.alignment_csv("none", "sift") == a1.alignment_csv("none", "sift")  # the baseline has no seed
    assert a0.alignment_csv("optflow", "conv") != a1.alignment_csv("optflow", "conv")
    pooled = a0.pooled_model_of("optflow")
    assert a0.root not in pooled.parents and b0.root not in pooled.parents
    assert pooled != b0.pooled_model_of("optflow") != a1.pooled_model_of("optflow")
    assert a0.fold(2) == "fold2"


def test_the_generated_conf_files_follow_the_folders():
    """conf/roster.yaml and conf/study.yaml are what `python -m stages.params` writes from the group folders."""
    from stages.roster import generated_conf

    for path, text in generated_conf().items():
        assert path.read_text() == text, f"{path.name} is stale: run `python -m stages.params`"


def test_the_roles_make_the_lists():
    """Each study aligner sits at its column; extra, baseline and manual ones where their role puts them."""
    from omegaconf import OmegaConf

    from stages.roster import roster

    lists = roster()
    for name in lists["aligners"]:
        assert OmegaConf.load(Path(CONFIG_DIR) / "aligner" / f"{name}.yaml").role == "study"
    columns = [OmegaConf.load(Path(CONFIG_DIR) / "aligner" / f"{n}.yaml").column for n in lists["aligners"]]
    assert columns == sorted(columns)
    for name in lists["baselines"]:
        assert OmegaConf.load(Path(CONFIG_DIR) / "aligner" / f"{name}.yaml").role == "baseline"
    assert lists["baselines"][0] == lists["baseline"]["aligner"]  # the strongest, which the comparisons are against
    assert OmegaConf.load(Path(CONFIG_DIR) / "aligner" / f"{lists['baselines'][0]}.yaml").strongest is True
    listed = {*lists["aligners"], *lists["extra_aligners"], *lists["baselines"]}
    manual = set(GROUPS["aligner"]) - listed
    assert all(OmegaConf.load(Path(CONFIG_DIR) / "aligner" / f"{n}.yaml").role == "manual" for n in manual)


@pytest.mark.parametrize(("name", "text", "expected"), [
    ("my-aligner", "name: my-aligner\nrole: extra\n", "'my-aligner' cannot name an aligner: a plain name without '-'"),
    ("odd", "name: odd\nrole: off\n", "role=False: must be one of study, extra, baseline, manual"),
    ("odd", "name: odd\n", "role=None: must be one of study, extra, baseline, manual"),
    ("odd", "name: odd\nrole: study\n", "column=None: a study aligner needs `column:`"),
    ("odd", "name: odd\nrole: study\ncolumn: first\n", "column='first': a study aligner needs `column:`"),
    ("odd", "name: odd\nrole: baseline\nstrongest: maybe\n", "strongest='maybe': must be true or false"),
    ("odd", "name: odd\nrole: baseline\nstrongest: true\n",
     "exactly one baseline aligner must say `strongest: true`, found ['aliked', 'odd']"),
    ("odd", "name: odd\nrole: extra\nstrongest: true\n", "only a baseline aligner says `strongest: true`"),
])
def test_a_bad_role_or_name_stops_in_one_line(tmp_path, name, text, expected):
    import shutil

    from stages.cli import StageError
    from stages.roster import roster

    conf = tmp_path / "conf"
    shutil.copytree(CONFIG_DIR, conf)
    (conf / "aligner" / f"{name}.yaml").write_text(text)
    with pytest.raises(StageError) as caught:
        roster(conf)
    assert expected in str(caught.value) and "\n" not in str(caught.value)
