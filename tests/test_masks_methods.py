"""Every mask method end to end on a small constructed route: 3 traversals x 3 places."""

import pickle

import cv2
import numpy as np
import pytest
from confs import component

from landmarks.data.records import ImageRecord
from landmarks.masks.autodidact import AutodidactMasks
from landmarks.masks.base import unplanned
from landmarks.masks.optflow import OptFlowMasks
from landmarks.masks.refine import Refinement, combine_results
from landmarks.masks.temporal import TemporalMasks

EPOCH = 1.7e9
HOURS = (0.0, 5.0, 9.5)  # capture time of each traversal


def texture(rng, h, w, sigma=1.5):
    t = cv2.GaussianBlur(rng.random((h, w)), (0, 0), sigma)
    return (t - t.min()) / (t.max() - t.min())


def route(h=80, w=160):
    """Images of 3 places x 3 traversals: sky, textured 'buildings' whose colours and lighting change with the
    traversal, and ground. The camera moves sideways along the route, near things faster (parallax)."""
    rng = np.random.default_rng(0)
    sky_tex, near_tex, ground_tex = texture(rng, h, w + 60), texture(rng, h, w + 120), texture(rng, h, w + 200)
    buildings = np.zeros((h, w + 120), int)  # 0: none, else building index
    for i, x0 in enumerate(range(10, w + 100, w // 3)):
        buildings[h // 8 : h // 2 + h // 16, x0 : x0 + w // 5] = i % 3 + 1
    palette = np.array([[200, 60, 40], [40, 160, 60], [210, 200, 60]], float)
    records, images = [], {}
    for t in range(3):
        light = (1.0, 0.6, 0.8)[t]
        colours = np.vstack([np.zeros(3), np.roll(palette, t, axis=0)])  # row 0: no building
        for p in range(3):
            img = np.empty((h, w, 3))
            img[:] = np.array([110, 150, 220])[None, None] + 40 * sky_tex[:, 10 * p : 10 * p + w, None]
            near = buildings[:, 30 * p : 30 * p + w]
            shade = 0.6 + 0.8 * near_tex[:, 30 * p : 30 * p + w, None]
            img = np.where(near[..., None] > 0, colours[near] * shade, img)
            img[h // 2 :] = 60 + 100 * ground_tex[h // 2 :, 50 * p : 50 * p + w, None]
            image_id = f"t{t}_p{p}"
            images[image_id] = np.clip(img * light, 0, 255).astype(np.uint8)
            records.append(ImageRecord(image_id, p, t, EPOCH + 3600 * HOURS[t] + 20 * p))
    return records, images


def run_all(method, records, images):
    by_id = {r.image_id: r for r in records}
    jobs = method.plan(records)
    return jobs, combine_results([method.run(job, images, by_id) for job in jobs])


METHODS = [
    AutodidactMasks(Refinement(), colours=32, partners=2, min_dist_between_blobs=2),  # test_blob_grouping_distance
    AutodidactMasks(Refinement(), colours=64, partners=1, min_dist_between_blobs=10),
    OptFlowMasks(Refinement(radius=0)),
    # 3 visits are too few for the study's period window
    TemporalMasks(Refinement(radius=0), reference=None, period_min=0.0, period_max=1e9, n_features=500),
]


@pytest.mark.parametrize("method", METHODS, ids=lambda m: type(m).__name__)
@pytest.mark.parametrize("size", [(80, 160), (61, 127)])
def test_method_end_to_end(method, size):
    records, images = route(*size)
    jobs, (masks, table) = run_all(method, records, images)
    assert unplanned(records, jobs) == []
    assert set(masks) == set(images)
    for m in masks.values():
        assert m.dtype == bool and m.ndim == 3 and m.shape[1:] == size
    assert sum(len(m) for m in masks.values()) > 0
    if isinstance(method, TemporalMasks):
        assert table is not None and set(table.place) <= {0, 1, 2}
    else:
        assert table is None


@pytest.mark.parametrize("method", METHODS[::2], ids=lambda m: type(m).__name__)
def test_methods_are_deterministic_and_picklable(method):
    records, images = route()
    clone = pickle.loads(pickle.dumps(method))  # joblib ships methods to worker processes
    (_, (first, _)), (_, (second, _)) = run_all(method, records, images), run_all(clone, records, images)
    assert all(np.array_equal(first[k], second[k]) for k in first)


def test_conf_settings_run_on_the_route():
    records, images = route()
    for method in (component("method", name) for name in ("autodidact32", "autodidact64", "optflow", "temporal",
                                                          "persistent")):
        _, (masks, _) = run_all(method, records, images)
        assert set(masks) == set(images)
