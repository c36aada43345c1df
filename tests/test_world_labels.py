"""Detections scored against a world's labels (landmarks.detect.world_labels), on planted label images."""

import numpy as np
import pytest

from landmarks.data.synthetic import is_dynamic, is_static
from landmarks.detect.world_labels import labels_at, score_against_labels, static_instances
from landmarks.masks.quality import mask_iou, matched_instances
from landmarks.types.detections import Detections


def planted_labels() -> np.ndarray:
    """40 x 80: sky above, ground below, a building (5), a tree (7), a one-pixel pole (9) and a car (1003)."""
    labels = np.zeros((40, 80), np.int32)
    labels[20:] = 1
    labels[4:20, 4:24] = 5        # 320 px
    labels[8:24, 40:48] = 7       # 128 px
    labels[10, 60] = 9            # 1 px: too small to count
    labels[16:24, 64:76] = 1003   # 96 px, dynamic
    return labels


def test_static_instances_keep_each_static_id_above_the_minimum_area():
    labels = planted_labels()
    inst = static_instances(labels, is_static, (40, 80), min_area_fraction=0.01)
    assert inst.shape == (2, 40, 80)
    assert inst[0].sum() == 320 and inst[0][4:20, 4:24].all()
    assert inst[1].sum() == 128 and inst[1][8:24, 40:48].all()
    # The largest-area limit drops the building (320 / 3200 = 0.1 of the image).
    assert len(static_instances(labels, is_static, (40, 80), 0.01, max_area_fraction=0.05)) == 1


def test_static_instances_downsample_by_area_and_labels_by_nearest():
    labels = planted_labels()
    inst = static_instances(labels, is_static, (20, 40), min_area_fraction=0.01)
    assert inst.shape == (2, 20, 40)
    assert inst[0].sum() == 80 and inst[0][2:10, 2:12].all()
    small = labels_at(labels, (20, 40))
    assert small.shape == (20, 40) and set(np.unique(small)) <= set(np.unique(labels))
    assert small[2, 2] == 5 and small[10, 35] == 1003


def test_matching_is_one_to_one():
    inst = static_instances(planted_labels(), is_static, (40, 80), 0.01)
    twice = np.stack([inst[0], inst[0]])
    assert matched_instances(twice, inst) == 1
    assert matched_instances(inst, inst) == 2
    assert matched_instances(np.zeros((0, 40, 80), bool), inst) == 0
    np.testing.assert_allclose(mask_iou(inst, inst), np.eye(2))


@pytest.mark.parametrize("car_score, expected_ap50", [(0.5, 0.5), (0.99, 0.25)])
def test_score_plants_a_known_answer(car_score, expected_ap50):
    """One detection on the building (score 0.9) and one on the car: half the instances found; AP@0.5 is 0.5 when
    the true one ranks first (precision 1 up to recall 0.5) and 0.25 when the false one does (precision 0.5)."""
    labels = planted_labels()
    truth = static_instances(labels, is_static, (40, 80), 0.01)
    car = labels == 1003
    det = Detections.from_masks(np.stack([truth[0], car]), scores=np.array([0.9, car_score]))
    r = score_against_labels([det], [truth], [is_static(labels)], [is_dynamic(labels)])
    assert r["recall"] == 0.5
    assert r["on_static"] == pytest.approx(320 / 416) and r["on_dynamic"] == pytest.approx(96 / 416)
    assert r["segm_map_50"] == pytest.approx(expected_ap50, abs=0.01)
    assert r["n_images"] == 1 and r["detections_per_image"] == 2 and r["instances_per_image"] == 2
    perfect = score_against_labels([Detections.from_masks(truth)], [truth], [is_static(labels)], [is_dynamic(labels)])
    assert perfect["segm_map"] == pytest.approx(1.0) and perfect["recall"] == 1.0 and perfect["on_dynamic"] == 0


def test_score_refuses_mismatched_lengths():
    labels = planted_labels()
    with pytest.raises(ValueError, match="1 detections, 0 truths"):
        score_against_labels([Detections.empty(40, 80)], [], [is_static(labels)], [is_dynamic(labels)])


def test_scores_by_condition_split_the_images_by_their_label():
    """Two images of one world: by day the building is found exactly, at night nothing is: recall 1/2 by day (the
    tree is missed), 0 at night, 1/4 over both."""
    from landmarks.detect.world_labels import scores_by_condition

    labels = planted_labels()
    building = np.zeros((1, 40, 80), bool)
    building[0, 4:20, 4:24] = True
    found = {"day": Detections.from_masks(building), "night": Detections.from_masks(np.zeros((0, 40, 80), bool))}
    out = scores_by_condition(found, lambda _: labels, {"day": "day", "night": "night"}, (40, 80), is_static,
                              is_dynamic, 0.01, 1.0)
    assert set(out) == {"all", "day", "night"}
    assert out["day"]["recall"] == 0.5 and out["night"]["recall"] == 0.0 and out["all"]["recall"] == 0.25
    assert out["day"]["on_static"] == 1.0 and out["all"]["n_images"] == 2


def test_mask_metrics_give_the_instance_recall_per_condition():
    """The mask stage's own figures (landmarks.masks.generate.mask_metrics) on the same planted world: the
    building found by day, nothing at night; instances are counted in the upper half the methods look at."""
    from dataclasses import dataclass

    from landmarks.data.records import ImageRecord
    from landmarks.masks.generate import mask_metrics

    @dataclass
    class Labelled:
        record_by_id: dict

        def has_labels(self):
            return True

        def labels(self, image_id):
            return planted_labels()

    records = {"d": ImageRecord("d", 0, 0, 0.0, "day"), "n": ImageRecord("n", 0, 1, 1.0, "night")}
    building = np.zeros((1, 40, 80), bool)
    building[0, 4:20, 4:24] = True
    m = mask_metrics(Labelled(records), {"d": building, "n": np.zeros((0, 40, 80), bool)}, {}, [])
    # upper half (rows 0-19): the building (rows 4-19) and the tree's upper part (rows 8-19) are the instances
    assert m["instance_recall_by_condition"] == {"day": 0.5, "night": 0.0}
    assert m["instance_recall"] == 0.25 and m["precision"] == 1.0
