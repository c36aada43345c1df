"""The rectify stage's artifact, the one description of the dataset every later stage uses: its writer
(:func:`write_rectified`) and its reader (:class:`Rectified`)."""

from __future__ import annotations

import functools
import hashlib
import json
from dataclasses import asdict, dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd

from landmarks.artifacts.atomic import write_bytes_atomic, write_csv_atomic, write_json_atomic
from landmarks.artifacts.commands import stage_command, with_dataset
from landmarks.artifacts.errors import ArtifactError, require
from landmarks.data.imageio import decode_label_png, decode_rgb, read_image_bytes
from landmarks.data.records import ImageRecord, Pair
from landmarks.data.rectify import pyramid_down, pyramid_size
from landmarks.data.rectify_dataset import RectifyPlan, file_digest, rectify_images
from landmarks.data.split import Fold

RECORDS_CSV, PAIRS_CSV, FOLDS_JSON, META_JSON = "records.csv", "pairs.csv", "folds.json", "meta.json"
FILES_JSON = "files.json"  # image id -> the sha256 of its image and labels PNGs, checked before each read
IMAGES_DIR, LABELS_DIR = "images", "labels"
PROVENANCE_JSON = "provenance.json"  # in a folder artifact (masks, models, detections): what it was made from


def tables_digest(root: Path) -> str:
    """sha256 of the rectified artifact's tables, as written."""
    h = hashlib.sha256()
    for name in (RECORDS_CSV, PAIRS_CSV, FOLDS_JSON):
        data = (root / name).read_bytes() if (root / name).is_file() else b"<missing>"
        h.update(name.encode() + b"\0" + str(len(data)).encode() + b"\0" + data)
    return h.hexdigest()


def rectified_identity(tables: str, image_digests: dict[str, str], params: dict) -> str:
    """The identity of a rectified artifact: its tables, every image's content and the rectify parameters."""
    doc = {"tables": tables, "images": sorted(image_digests.items()), "params": params}
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()[:16]


def read_provenance(folder: Path) -> str | None:
    """The rectified identity a folder artifact records (None: none recorded, or unreadable)."""
    try:
        return json.loads((folder / PROVENANCE_JSON).read_text()).get("rectified")
    except (OSError, ValueError, AttributeError):
        return None


def write_image(out: Path, image_id: str, image: bytes, labels: bytes | None) -> None:
    """One rectified image (and its labels) into the artifact folder ``out`` (see ``rectify_images``)."""
    write_bytes_atomic(out / IMAGES_DIR / f"{image_id}.png", image)
    if labels is not None:
        write_bytes_atomic(out / LABELS_DIR / f"{image_id}.png", labels)


def write_rectified(out: Path, plan: RectifyPlan, source: str | None, n_jobs: int = 1) -> tuple[str, list[str]]:
    """Rectify the plan's images into ``out`` and write its tables and meta.json; the artifact's identity and the
    warnings reading the images gave (recorded in meta.json after the loader's). ``source`` is the configured root,
    not the resolved path: outputs must not depend on the clone's location."""
    dataset, folds = plan.dataset, plan.folds
    digests, files, image_warnings = rectify_images(plan, functools.partial(write_image, out), n_jobs)
    write_json_atomic(out / FILES_JSON, dict(sorted(files.items())))
    write_csv_atomic(out / RECORDS_CSV, plan.records)
    write_csv_atomic(out / PAIRS_CSV, plan.pairs)
    write_json_atomic(out / FOLDS_JSON, [
        {"index": f.index, "train_ids": list(f.train_ids), "eval_pair_ids": list(f.eval_pair_ids)} for f in folds
    ])
    tables = tables_digest(out)
    params = {**asdict(plan.params), "size": list(plan.size), "calibration": plan.calibration}
    identity = rectified_identity(tables, digests, params)
    write_json_atomic(out / META_JSON, {
        # What every later artifact records and is checked against (Rectified.check_made_from).
        "identity": identity,
        "tables_digest": tables,
        "warnings": [*dataset.meta.get("warnings", []), *image_warnings],
        "dataset": dataset.name,
        "source_size": [dataset.width, dataset.height],
        "working_size": list(plan.size),
        "eval_width": plan.eval_width,
        "pyramid_levels": plan.params.pyramid_levels,
        "gt_scale_source_to_eval": plan.scale,
        "n_images": len(dataset.records),
        "n_places": len(dataset.places),
        "n_traversals": len(dataset.traversals),
        "n_pairs": len(dataset.pairs),
        "n_eval_pairs": sum(len(f.eval_pair_ids) for f in folds),
        "has_ground_truth": dataset.has_ground_truth,  # False: pairs to align, not to score (gt_px empty)
        "n_folds": len(folds),
        "has_labels": dataset.read_labels is not None,
        "source": source,
        # Scalars only: a loader's meta may hold objects (the synthetic world) and absolute paths.
        "source_meta": {k: v for k, v in dataset.meta.items() if k != "source" and isinstance(v, (int, float, str, bool))},
    })
    return identity, image_warnings


@dataclass
class Rectified:
    """Rectified images (working resolution), records, evaluation pairs (gt at the evaluation width), folds.

    ``dataset_args``: the command-line arguments that pick this dataset (``landmarks.artifacts.commands.dataset_args``,
    e.g. ``dataset=folders dataset.loader.root=/data/run``), which every command an error line suggests carries
    (:meth:`command`); None: ``dataset=<its name>``, right for a ``conf/dataset`` option only."""

    root: Path
    dataset_args: str | None = None

    @classmethod
    def open(cls, root: Path, dataset_args: str | None = None) -> Rectified:
        """Open the artifact and check that its tables are the ones its meta.json describes (a truncated or replaced
        pairs.csv, a corrupt meta.json: one line, before anything is computed from them)."""
        rect = cls(Path(root), dataset_args)
        require(rect.root / META_JSON, rect.command("stages.rectify"), dvc=False)
        rect.meta  # noqa: B018 -- parse now: a corrupt meta.json fails here
        rect.check_tables()
        return rect

    @property
    def selection(self) -> str:
        """The arguments that pick this dataset on a stage's command line (without ``dataset_args``: the name
        meta.json records, once read, else the results folder's)."""
        if self.dataset_args is not None:
            return self.dataset_args
        meta = self.__dict__.get("meta")  # never read here: a corrupt meta.json's own line asks for this
        return f"dataset={(meta.get('dataset') if isinstance(meta, dict) else None) or self.root.parent.name}"

    def command(self, stage: str, *args: str) -> str:
        """``python -m stages.<stage> <this dataset's arguments> <args>``: a command an error line suggests."""
        return stage_command(stage, self.selection, *args)

    @cached_property
    def meta(self) -> dict:
        path = self.root / META_JSON
        try:
            meta = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ArtifactError(f"{path}: corrupt rectified metadata ({exc.__class__.__name__}); re-run "
                                f"`{self._rerun}`") from None
        if not isinstance(meta, dict) or "eval_width" not in meta:
            raise ArtifactError(f"{path}: not a rectified metadata file; re-run `{self._rerun}`")
        return meta

    @property
    def identity(self) -> str | None:
        """The content hash of this artifact (tables, images, rectify parameters): what later artifacts record."""
        return self.meta.get("identity")

    def check_tables(self) -> None:
        want = self.meta.get("tables_digest")
        if want is None:
            return  # made before identities were recorded
        got = tables_digest(self.root)
        if got != want:
            raise ArtifactError(f"{self.root}: records.csv, pairs.csv or folds.json differ from what meta.json "
                                f"describes (truncated or replaced); re-run `{self._rerun}`")

    def check_unchanged(self) -> None:
        """Raise unless the artifact on disk is still the one opened: a rectify run that swapped the folder while
        this stage read it would otherwise give results mixing two datasets."""
        try:
            now = json.loads((self.root / META_JSON).read_text()).get("identity")
        except (OSError, ValueError):
            now = "<unreadable>"
        if now != self.identity:
            raise ArtifactError(f"{self.root}: the rectified artifact changed while this stage read it (a rectify run "
                             f"at the same time?); nothing was written; re-run")

    def check_made_from(self, artifact: Path, recorded: str | None, rerun: str) -> None:
        """One line unless ``artifact`` records this rectified artifact's identity (masks from another rectify, a
        stale alignment against a newer rectify). ``rerun`` gets this dataset's arguments where it names none."""
        rerun = with_dataset(rerun, self.selection)
        if self.identity is None:
            return
        if recorded != self.identity:
            what = "records no rectified identity" if recorded is None else f"was made from rectified {recorded}"
            raise ArtifactError(f"{artifact}: {what}, the current {self.root} is {self.identity}; re-run `{rerun}`")

    @cached_property
    def records(self) -> list[ImageRecord]:
        df = pd.read_csv(self.root / RECORDS_CSV, dtype={"image_id": str, "condition": str})
        labels = df["condition"].where(df["condition"].notna(), None) if "condition" in df else [None] * len(df)
        return [ImageRecord(r.image_id, int(r.place), int(r.traversal), float(r.time), c)
                for r, c in zip(df.itertuples(), labels)]

    @cached_property
    def record_by_id(self) -> dict[str, ImageRecord]:
        return {r.image_id: r for r in self.records}

    @cached_property
    def conditions(self) -> dict[str, str] | None:
        """{image_id: condition label} (day / twilight / night, or a season: ``landmarks.data.conditions``), None
        when rectify labelled no image (records.csv without a condition column); unlabelled images are absent."""
        df = pd.read_csv(self.root / RECORDS_CSV, dtype={"image_id": str, "condition": str})
        if "condition" not in df:
            return None
        df = df.dropna(subset=["condition"])
        return dict(zip(df["image_id"], df["condition"]))

    @cached_property
    def pairs(self) -> list[Pair]:
        df = pd.read_csv(self.root / PAIRS_CSV, dtype={"map_id": str, "query_id": str})
        return [Pair(int(r.pair_id), r.map_id, r.query_id, float(r.gt_px)) for r in df.itertuples()]

    @cached_property
    def folds(self) -> list[Fold]:
        raw = json.loads((self.root / FOLDS_JSON).read_text())
        return [Fold(f["index"], tuple(f["train_ids"]), tuple(f["eval_pair_ids"])) for f in raw]

    @cached_property
    def eval_pairs(self) -> list[Pair]:
        """Every pair scored, in pair order; each belongs to exactly one fold."""
        ids = {pid for f in self.folds for pid in f.eval_pair_ids}
        return [p for p in self.pairs if p.pair_id in ids]

    def fold_of_pair(self) -> dict[int, int]:
        return {pid: f.index for f in self.folds for pid in f.eval_pair_ids}

    def fold_eval_image_ids(self, fold: Fold) -> list[str]:
        """The map and query images of ``fold``'s evaluation pairs, each once, sorted."""
        pairs = {p.pair_id: p for p in self.pairs}
        return sorted({i for pid in fold.eval_pair_ids for i in (pairs[pid].map_id, pairs[pid].query_id)})

    @property
    def eval_shape(self) -> tuple[int, int]:
        """(height, width) of the evaluation images (``eval_image``): the working size, ``pyramid_levels`` down."""
        w, h = self.meta["working_size"]
        w, h = pyramid_size(w, h, int(self.meta.get("pyramid_levels", 0)))
        return h, w

    def image_path(self, image_id: str) -> Path:
        return self.root / IMAGES_DIR / f"{image_id}.png"

    @cached_property
    def file_digests(self) -> dict[str, dict] | None:
        """image id -> ``{"image": sha256, "labels": sha256 or None}`` as rectify wrote them (None: an artifact made
        before they were recorded; its files are then not checked)."""
        path = self.root / FILES_JSON
        if not path.is_file():
            return None
        try:
            return json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            raise ArtifactError(f"{path}: corrupt list of the rectified files; re-run `{self._rerun}`") from None

    @property
    def _rerun(self) -> str:
        return self.command("stages.rectify")

    def _checked(self, path: Path, image_id: str, kind: str) -> bytes:
        """The file's bytes, after checking them against what rectify recorded (a replaced, resized or truncated
        rectified image: one line naming it)."""
        data = read_image_bytes(path)
        recorded = self.file_digests
        if recorded is not None:
            want = (recorded.get(image_id) or {}).get(kind)
            if want is None:
                raise ArtifactError(f"{path}: rectify recorded no such {kind} in {self.root / FILES_JSON}; re-run "
                                    f"`{self._rerun}`")
            if file_digest(data) != want:
                raise ArtifactError(f"{path}: changed since rectify wrote it (its sha256 differs from the one in "
                                    f"{self.root / FILES_JSON}); re-run `{self._rerun}`")
        return data

    def image(self, image_id: str) -> np.ndarray:
        """Working-resolution RGB image (mask generation), checked against its recorded digest."""
        path = self.image_path(image_id)
        return decode_rgb(self._checked(path, image_id, "image"), path)

    def eval_image(self, image_id: str) -> np.ndarray:
        """Evaluation-resolution RGB image (network and alignment): one pyramid level below the working one."""
        return pyramid_down(self.image(image_id), int(self.meta["pyramid_levels"]))

    def has_labels(self) -> bool:
        return (self.root / LABELS_DIR).is_dir()

    def labels(self, image_id: str) -> np.ndarray:
        """The image's label image (int32), checked against its recorded digest."""
        path = self.root / LABELS_DIR / f"{image_id}.png"
        return decode_label_png(self._checked(path, image_id, "labels"), path)
