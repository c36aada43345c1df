"""The route map a robot carries (issue 35): taught once, written as one file, read back without Hydra, and each
frame aligned with the place nearest its odometry distance; a damaged or mismatched file is one line."""

from __future__ import annotations

import functools
import json
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from conftest import PROJECT_ROOT
from test_align_xfeat import textured

from landmarks.artifacts.settings import settings_hash
from landmarks.data.records import DataError
from landmarks.navigation.route_map import Place, RouteMap
from landmarks.navigation.route_map_file import build

H, W = 160, 320


STEP = 40  # px of the panorama between neighbouring places: neighbours see most of one scene, as along a path


@functools.lru_cache(maxsize=4)
def panorama(seed: int) -> np.ndarray:
    return textured(seed, h=H, w=W + 80 + 200 * STEP)


def view(place: int, shift: int = 0, seed: int = 0) -> np.ndarray:
    """Place ``place``'s view of the path's panorama (``seed``), the content moved right by ``shift`` px
    (x(query) - x(map) = shift)."""
    x = 40 + place * STEP - shift
    return np.ascontiguousarray(panorama(seed)[:, x:x + W])


def sift_spec() -> dict:
    from confs import composed
    from omegaconf import OmegaConf

    return OmegaConf.to_container(composed("+aligner=sift").aligner.impl, resolve=True)


def taught(spec: dict, places: int = 4, spacing_m: float = 2.0) -> RouteMap:
    images = {f"p{i}": view(i) for i in range(places)}
    route = [Place(f"p{i}", i * spacing_m, 1_650_000_000.0 + i) for i in range(places)]
    return RouteMap.teach(images, route, build(spec), info={"aligner": spec, "provenance": {"traversal": "run0"}})


def test_build_makes_the_configured_component_without_hydra():
    """The map's `_target_` builder gives the object Hydra's instantiate gives (the same settings, same answer)."""
    from confs import component

    spec = sift_spec()
    mine, hydras = build(spec), component("aligner", "sift")
    a, b = mine(view(1), view(1, 7)), hydras(view(1), view(1, 7))
    assert (a.shift_px, a.votes, a.ok) == (b.shift_px, b.votes, b.ok)
    with pytest.raises(DataError, match="landmarks' own components only"):
        build({"_target_": "os.system", "command": "true"})


def test_repeat_aligns_with_the_place_nearest_the_distance_and_survives_the_file(tmp_path):
    route = taught(sift_spec())
    assert [route.place_at(d).key for d in (-5.0, 0.9, 1.1, 3.0, 100.0)] == ["p0", "p0", "p1", "p1", "p3"]
    frame = view(2, 9)
    before = route.repeat(frame, 4.3)
    assert before.place.key == "p2" and before.alignment.ok and abs(before.alignment.shift_px - 9) <= 1
    path = tmp_path / "route.routemap"
    route.save(path)
    loaded = RouteMap.load(path, expect_settings_hash=settings_hash(sift_spec()))
    after = loaded.repeat(frame, 4.3)
    assert after.place == before.place and after.alignment == before.alignment
    assert loaded.info["provenance"] == {"traversal": "run0"} and loaded.places == route.places


def test_the_api_runs_without_hydra(tmp_path):
    """What a ROS 2 node does: load the file, repeat a frame; Hydra and OmegaConf are never imported."""
    path = tmp_path / "route.routemap"
    taught(sift_spec()).save(path)
    np.save(tmp_path / "frame.npy", view(1, -6))
    code = ("import sys, numpy as np\nfrom landmarks.navigation.route_map import RouteMap\n"
            f"m = RouteMap.load({str(path)!r})\nr = m.repeat(np.load({str(tmp_path / 'frame.npy')!r}), 2.2)\n"
            "assert 'hydra' not in sys.modules and 'omegaconf' not in sys.modules, 'hydra imported'\n"
            "print(r.place.key, round(r.alignment.shift_px), r.alignment.ok, r.timing.total_s > 0)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["p1", "-6", "True", "True"]


def rewrite(path, name: str, change) -> None:
    """Rewrite member ``name`` of the map file with ``change(bytes) -> bytes``."""
    with zipfile.ZipFile(path) as z:
        members = {n: z.read(n) for n in z.namelist()}
    members[name] = change(members[name])
    with zipfile.ZipFile(path, "w") as z:
        for n, data in members.items():
            z.writestr(n, data)


def manifest_edit(**changes):
    def change(data: bytes) -> bytes:
        manifest = json.loads(data)
        for key, value in changes.items():
            target, *rest = key.split("__")
            if rest:
                manifest[target][rest[0]] = value
            else:
                manifest[key] = value
        return json.dumps(manifest).encode()
    return change


@pytest.mark.parametrize("damage, line", [
    (lambda p: p.write_bytes(p.read_bytes()[:200]), "not a route map file"),
    (lambda p: p.write_text("hello"), "not a route map file"),
    (lambda p: rewrite(p, "taught.npz", lambda b: b[:-10] + b"0123456789"), "taught.npz changed since the map"),
    (lambda p: rewrite(p, "images/p1.png", lambda b: b + b"\0"), "images/p1.png changed since the map"),
    (lambda p: rewrite(p, "manifest.json", manifest_edit(version=99)), "route map version 99; this library reads"),
    (lambda p: rewrite(p, "manifest.json", manifest_edit(format="other")), "format 'other', expected"),
    (lambda p: rewrite(p, "manifest.json", manifest_edit(aligner__max_dy_px=99)), "do not hash to the recorded"),
    (lambda p: p.unlink(), "no such map file"),
    (lambda p: rewrite(p, "manifest.json", lambda b: json.dumps({k: v for k, v in json.loads(b).items()
                                                                  if k != "provenance"}).encode()),
     "unreadable route map (KeyError"),
])
def test_a_damaged_map_file_is_one_line_naming_it(tmp_path, damage, line):
    path = tmp_path / "route.routemap"
    taught(sift_spec()).save(path)
    damage(path)
    with pytest.raises(DataError) as caught:
        RouteMap.load(path)
    assert str(path) in str(caught.value) and line in str(caught.value) and "\n" not in str(caught.value)


def test_a_map_of_other_settings_is_refused(tmp_path):
    path = tmp_path / "route.routemap"
    taught(sift_spec()).save(path)
    with pytest.raises(DataError, match="taught with aligner settings .*, not the expected 000000000000"):
        RouteMap.load(path, expect_settings_hash="000000000000")


def test_a_learned_aligner_carries_its_weights_in_the_map(tmp_path, monkeypatch, xfeat_weights):
    """XFeat's network file goes into the map under the name its settings give it; loaded elsewhere (no weights/
    folder), the map extracts it to the cache and aligns exactly as taught."""
    from confs import composed
    from omegaconf import OmegaConf

    spec = OmegaConf.to_container(composed("+aligner=xfeat").aligner.impl, resolve=True)
    name = spec["backend"]["weights"] if "backend" in spec else None
    assert name is not None and name.startswith("weights/")
    local = {name: xfeat_weights}
    images = {"p0": view(0), "p1": view(1)}
    places = [Place("p0", 0.0, 0.0), Place("p1", 2.0, 1.0)]
    from landmarks.navigation.route_map_file import _with_weights

    route = RouteMap.teach(images, places, build(_with_weights(spec, local)), info={"aligner": spec})
    path = tmp_path / "route.routemap"
    route.save(path, files=local)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    loaded = RouteMap.load(path)
    frame = view(1, 5)
    assert loaded.repeat(frame, 2.0).alignment == route.repeat(frame, 2.0).alignment
    assert list((tmp_path / "cache").rglob("*.pt"))


@pytest.mark.slow  # builds and runs a Mask R-CNN
def test_a_landmark_aligner_and_its_detector_survive_the_file(tmp_path):
    """steered with a (from-scratch, seeded) detector: the map stores the detector's weights and settings, and the
    loaded map detects and aligns exactly as the taught one."""
    import torch
    from confs import composed
    from omegaconf import OmegaConf

    from landmarks.detect.detector import live_detector

    cfg = composed("+aligner=steered")
    spec = OmegaConf.to_container(cfg.aligner.impl, resolve=True)
    builder = OmegaConf.to_container(cfg.model.builder, resolve=True)
    filters = {"min_score": 0.0, "max_area_fraction": 1.0, "mask_threshold": 0.5, "precision": "float32"}
    torch.manual_seed(0)
    model = build({**builder, "weights": None}).eval()
    detector = live_detector(model, **filters)
    images = {"p0": view(0), "p1": view(1)}
    places = [Place("p0", 0.0, 0.0), Place("p1", 2.0, 1.0)]
    info = {"aligner": spec, "detector": {"builder": builder, "pretrained": False, "filters": filters}}
    route = RouteMap.teach(images, places, build(spec), detector=detector, info=info)
    path = tmp_path / "route.routemap"
    route.save(path, detector_state=model.state_dict())
    loaded = RouteMap.load(path)
    frame = view(1, 5)
    a, b = route.repeat(frame, 2.0), loaded.repeat(frame, 2.0)
    assert a.alignment == b.alignment
    assert np.array_equal(loaded.detector([frame])[0].scores, detector([frame])[0].scores)


def test_the_project_root_is_not_needed_to_load(tmp_path):
    """The file is read from anywhere: no path in it points into the project (the weights are inside)."""
    path = tmp_path / "route.routemap"
    taught(sift_spec()).save(path)
    with zipfile.ZipFile(path) as z:
        assert str(PROJECT_ROOT) not in z.read("manifest.json").decode()
