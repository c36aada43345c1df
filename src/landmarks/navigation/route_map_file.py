"""A taught route as one file a robot reads without Hydra, DVC or the training code (torch and the library stay).

The file is a zip archive (stored, not compressed: its members are compressed already), ``<name>.routemap``:

- ``manifest.json``: ``format`` ("landmarks-route-map"), ``version``; ``places`` (key, distance_m, time); the
  aligner's settings as a ``_target_`` tree and their ``settings_hash`` (the hash the alignment CSVs record, so a
  map and a study row can be matched); the detector's (builder ``_target_`` tree, whether its layout is the
  pretrained one, the study's filters) or null; ``provenance`` (commit, rectified identity, dataset, traversal,
  combination); and the sha256 of every other member.
- ``images/<key>.png``: each place's image at the evaluation resolution, as the aligner saw it.
- ``taught.npz``: each place's teach-time side (the aligner's features, the landmark detections) as arrays, its
  structure in the manifest (``taught``): dataclasses of ``landmarks`` by name, tuples, lists, numbers, None.
- ``detector.pt``: the detector's state dict (``torch.save``, read with ``weights_only=True``: no code runs).
- the files the aligner's settings name as ``weights`` (a learned backbone's, LightGlue's), under the name the
  settings give them (``weights/aliked_n16-5be87048.pth``), so the map is complete in itself. Loading extracts each
  once to ``$XDG_CACHE_HOME/landmarks/weights/<sha256>/`` (default ``~/.cache``) and points the settings there.

Why a zip of PNG, npz, pt and JSON: each member is a format every robot stack reads (numpy, torch, any JSON
parser), the manifest is readable by a person, and nothing in it can execute code when loaded (no pickle).
Every check on load is one ``DataError`` naming the file: not a zip, another format, a newer version, a member
missing or changed (its sha256), settings that do not hash to the recorded value, or another expected hash.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import io
import json
import os
import zipfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from landmarks.artifacts.atomic import write_bytes_atomic
from landmarks.artifacts.settings import settings_hash
from landmarks.data.imageio import decode_rgb, encode_png
from landmarks.data.records import DataError
from landmarks.navigation.route_map import Place, RouteMap

FORMAT = "landmarks-route-map"
VERSION = 1
SUFFIX = ".routemap"


def build(spec):
    """Instantiate a ``_target_`` tree (a plain dict as a composed config's container holds it) without Hydra: each
    dict with ``_target_`` becomes ``target(**its other entries, built)``, inner ones first. Only ``landmarks``
    targets are built, so a map file cannot name arbitrary code."""
    if isinstance(spec, list):
        return [build(v) for v in spec]
    if not isinstance(spec, dict):
        return spec
    kwargs = {k: build(v) for k, v in spec.items() if k != "_target_"}
    if "_target_" not in spec:
        return kwargs
    target = str(spec["_target_"])
    module, _, name = target.rpartition(".")
    if not module.startswith("landmarks."):
        raise DataError(f"_target_ {target!r}: a map file builds landmarks' own components only")
    return getattr(importlib.import_module(module), name)(**kwargs)


def _flatten(obj, arrays: dict[str, np.ndarray], path: str):
    """A JSON tree for ``obj``, its arrays put in ``arrays`` under ``path``-derived names."""
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return {"value": obj}
    if isinstance(obj, np.ndarray):
        arrays[path] = obj
        return {"array": path}
    if isinstance(obj, (tuple, list)):
        return {type(obj).__name__: [_flatten(v, arrays, f"{path}.{i}") for i, v in enumerate(obj)]}
    if dataclasses.is_dataclass(obj) and type(obj).__module__.startswith("landmarks."):
        cls = type(obj)
        return {"dataclass": f"{cls.__module__}:{cls.__qualname__}",
                "fields": {f.name: _flatten(getattr(obj, f.name), arrays, f"{path}.{f.name}")
                           for f in dataclasses.fields(obj) if f.init}}
    raise TypeError(f"a taught side holds a {type(obj).__name__}, which a map file cannot store")


def _unflatten(node: dict, arrays):
    if "value" in node:
        return node["value"]
    if "array" in node:
        return arrays[node["array"]]
    if "tuple" in node or "list" in node:
        items = [_unflatten(v, arrays) for v in node.get("tuple", node.get("list"))]
        return tuple(items) if "tuple" in node else items
    module, _, qualname = node["dataclass"].partition(":")
    if not module.startswith("landmarks."):
        raise ValueError(f"{node['dataclass']}: not a landmarks dataclass")
    cls = importlib.import_module(module)
    for part in qualname.split("."):
        cls = getattr(cls, part)
    return cls(**{k: _unflatten(v, arrays) for k, v in node["fields"].items()})


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def weights_values(spec) -> list[str]:
    """Every ``weights`` value of a ``_target_`` tree (the files a learned aligner loads), in order."""
    if isinstance(spec, list):
        return [w for v in spec for w in weights_values(v)]
    if not isinstance(spec, dict):
        return []
    own = [spec["weights"]] if isinstance(spec.get("weights"), str) else []
    return own + [w for k, v in spec.items() if k != "weights" for w in weights_values(v)]


def _with_weights(spec, paths: Mapping[str, str]):
    if isinstance(spec, list):
        return [_with_weights(v, paths) for v in spec]
    if not isinstance(spec, dict):
        return spec
    return {k: paths.get(v, v) if k == "weights" and isinstance(v, str) else _with_weights(v, paths)
            for k, v in spec.items()}


def save_route_map(route: RouteMap, path: Path, detector_state: Mapping | None = None,
                   files: Mapping[str, Path] | None = None) -> None:
    """Write ``route`` (its ``info`` holds ``aligner``, ``detector`` and ``provenance``) atomically to ``path``;
    ``files``: where each ``weights`` value of the aligner's settings is on this machine (embedded)."""
    info = route.info
    if "aligner" not in info:
        raise ValueError("save_route_map: route.info must hold the aligner's settings ('aligner': a _target_ tree)")
    if (info.get("detector") is None) != (detector_state is None) and route.detector is not None:
        raise ValueError("save_route_map: a map with a detector needs its settings and its state")
    members: dict[str, bytes] = {}
    for name in weights_values(info["aligner"]):
        if files is None or name not in files:
            raise ValueError(f"save_route_map: where is the aligner's weights file {name!r}? (files=)")
        members[name] = Path(files[name]).read_bytes()
    for place in route.places:
        members[f"images/{place.key}.png"] = encode_png(route.images[place.key])
    arrays: dict[str, np.ndarray] = {}
    taught = {p.key: _flatten(route.taught[p.key], arrays, p.key) for p in route.places}
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    members["taught.npz"] = buffer.getvalue()
    if detector_state is not None:
        import torch

        buffer = io.BytesIO()
        torch.save(dict(detector_state), buffer)
        members["detector.pt"] = buffer.getvalue()
    manifest = {"format": FORMAT, "version": VERSION,
                "places": [dataclasses.asdict(p) for p in route.places],
                "aligner": info["aligner"], "settings_hash": settings_hash(info["aligner"]),
                "detector": info.get("detector") if detector_state is not None else None,
                "provenance": info.get("provenance", {}), "taught": taught,
                "members": {name: _sha256(data) for name, data in sorted(members.items())}}
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as archive:
        archive.writestr("manifest.json", json.dumps(manifest, indent=1, sort_keys=True))
        for name, data in sorted(members.items()):
            archive.writestr(name, data)
    write_bytes_atomic(path, out.getvalue())


def _read(path: Path) -> tuple[dict, dict[str, bytes]]:
    try:
        with zipfile.ZipFile(path) as archive:
            members = {name: archive.read(name) for name in archive.namelist()}
    except FileNotFoundError:
        raise DataError(f"{path}: no such map file") from None
    except (zipfile.BadZipFile, OSError, EOFError) as exc:
        raise DataError(f"{path}: not a route map file ({type(exc).__name__}: {str(exc).splitlines()[0]})") from None
    try:
        manifest = json.loads(members.pop("manifest.json"))
    except (KeyError, ValueError):
        raise DataError(f"{path}: not a route map file (no readable manifest.json)") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise DataError(f"{path}: not a route map file (format {manifest.get('format')!r}, expected {FORMAT!r})")
    if not isinstance(manifest.get("version"), int) or manifest["version"] > VERSION:
        raise DataError(f"{path}: route map version {manifest.get('version')!r}; this library reads up to "
                        f"{VERSION}: update landmarks, or teach the map again")
    for name, digest in manifest.get("members", {}).items():
        if name not in members:
            raise DataError(f"{path}: {name} is missing from the map file")
        if _sha256(members[name]) != digest:
            raise DataError(f"{path}: {name} changed since the map was taught (its sha256 differs from the manifest's)")
    return manifest, members


def load_route_map(path: Path, expect_settings_hash: str | None = None) -> RouteMap:
    """The route of ``path``, its aligner and detector built; one ``DataError`` for any mismatch."""
    manifest, members = _read(path)
    recorded = manifest.get("settings_hash")
    if settings_hash(manifest.get("aligner", {})) != recorded:
        raise DataError(f"{path}: the aligner's settings do not hash to the recorded {recorded!r} (edited?)")
    if expect_settings_hash is not None and recorded != expect_settings_hash:
        raise DataError(f"{path}: taught with aligner settings {recorded}, not the expected {expect_settings_hash}")
    try:
        places = tuple(Place(str(p["key"]), float(p["distance_m"]), float(p["time"])) for p in manifest["places"])
        images = {p.key: decode_rgb(members[f"images/{p.key}.png"], f"{path}:images/{p.key}.png") for p in places}
        with np.load(io.BytesIO(members["taught.npz"]), allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
        taught = {p.key: _unflatten(manifest["taught"][p.key], arrays) for p in places}
        aligner = build(_with_weights(manifest["aligner"], _extracted(path, manifest, members)))
        info = {k: manifest[k] for k in ("aligner", "detector", "provenance", "settings_hash", "version")}
    except DataError:
        raise
    except (KeyError, TypeError, ValueError, AttributeError, ImportError) as exc:
        raise DataError(f"{path}: unreadable route map ({type(exc).__name__}: {str(exc).splitlines()[0]})") from None
    detector = None
    if manifest.get("detector") is not None:
        detector = _detector(path, manifest["detector"], members.get("detector.pt"))
    route = RouteMap(images, detector=detector, places=places, aligner=aligner, taught=taught, info=info)
    return route


def _extracted(path: Path, manifest: dict, members: dict[str, bytes]) -> dict[str, str]:
    """{weights value: a local file with those bytes}: each embedded file, written once to the cache."""
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "landmarks" / "weights"
    out = {}
    for name in weights_values(manifest["aligner"]):
        if name not in members:
            raise DataError(f"{path}: the aligner's weights file {name} is missing from the map file")
        target = cache / manifest["members"][name] / Path(name).name
        if not target.is_file():
            write_bytes_atomic(target, members[name])
        out[name] = str(target)
    return out


def _detector(path: Path, spec: dict, state_bytes: bytes | None):
    """The live detector of the map: the builder's model in its recorded layout, the map's weights, the filters."""
    import torch

    from landmarks.detect.detector import live_detector

    if state_bytes is None:
        raise DataError(f"{path}: the manifest names a detector but detector.pt is missing")
    try:
        state = torch.load(io.BytesIO(state_bytes), map_location="cpu", weights_only=True)
        # the pretrained layout (frozen batch norm) comes from building with weights; the map's own then replace them
        model = build({**spec["builder"], "weights": state if spec["pretrained"] else None})
        model.load_state_dict(state)
    except (RuntimeError, KeyError, TypeError, ValueError) as exc:
        raise DataError(f"{path}: detector.pt does not fit the recorded detector ({str(exc).splitlines()[0]})") from None
    return live_detector(model.eval(), **spec["filters"])
