"""build_model: both backbones compose and run; pretrained weights load where they should."""

import pytest
import torch
import torchvision
from torchvision.ops import FrozenBatchNorm2d

from landmarks.detect.model import build_model
from landmarks.detect.weights import WeightsError

SMALL = dict(min_size=64, max_size=128)


@pytest.mark.parametrize("backbone", ["mobilenet_v2_fpn", "resnet50_fpn"])
def test_both_backbones_run_in_eval_mode(backbone):
    torch.manual_seed(0)
    model = build_model(backbone, **SMALL).eval()
    assert model.roi_heads.box_predictor.cls_score.out_features == 2
    assert model.roi_heads.mask_predictor.mask_fcn_logits.out_channels == 2
    with torch.inference_mode():
        (out,) = model([torch.rand(3, 64, 128)])
    n = len(out["scores"])
    assert out["boxes"].shape == (n, 4) and out["masks"].shape == (n, 1, 64, 128)
    assert n <= model.roi_heads.detections_per_img


def test_training_forward_returns_the_five_losses():
    torch.manual_seed(0)
    model = build_model(**SMALL)
    masks = torch.zeros(1, 64, 128, dtype=torch.uint8)
    masks[0, 10:30, 20:60] = 1
    target = {"boxes": torch.tensor([[20.0, 10, 60, 30]]), "labels": torch.tensor([1]), "masks": masks}
    losses = model([torch.rand(3, 64, 128)], [target])
    assert set(losses) == {"loss_classifier", "loss_box_reg", "loss_mask", "loss_objectness", "loss_rpn_box_reg"}
    assert all(torch.isfinite(v) for v in losses.values())


def test_imagenet_classifier_weights_initialise_a_frozen_bn_backbone():
    classifier = torchvision.models.mobilenet_v2().state_dict()  # same keys as the ImageNet file
    model = build_model(weights=classifier, trainable_backbone_layers=2, **SMALL)
    body = model.backbone.body
    assert torch.equal(body.state_dict()["4.conv.0.0.weight"], classifier["features.4.conv.0.0.weight"])
    assert isinstance(body["0"][1], FrozenBatchNorm2d)
    # Two of five stages train: stride 16 (blocks 7-13) and 32 (14-18); everything below is frozen.
    assert not any(p.requires_grad for p in body["6"].parameters())
    assert all(p.requires_grad for p in body["7"].parameters())
    # Without weights everything trains, with ordinary batch norm.
    scratch = build_model(**SMALL).backbone.body
    assert all(p.requires_grad for p in scratch.parameters()) and isinstance(scratch["0"][1], torch.nn.BatchNorm2d)


def test_a_detector_state_dict_loads_all_but_the_class_specific_layers():
    torch.manual_seed(0)
    source = build_model(num_classes=5, **SMALL).state_dict()  # stands in for COCO weights (91 classes)
    model = build_model(weights=source, **SMALL)
    loaded = model.state_dict()
    replaced = ("roi_heads.box_predictor.", "roi_heads.mask_predictor.mask_fcn_logits.")
    for key, value in source.items():
        if key.startswith(replaced):
            assert loaded[key].shape[0] in (2, 2 * 4)  # two classes (box regression: 4 numbers per class)
        elif not key.endswith("num_batches_tracked"):  # FrozenBatchNorm2d has no counter
            assert torch.equal(loaded[key], value), key


def test_unfitting_weights_and_unknown_backbones_are_refused():
    with pytest.raises(WeightsError, match="neither a Mask R-CNN nor"):
        build_model(weights={"fc.weight": torch.zeros(2, 2)}, **SMALL)
    with pytest.raises(WeightsError, match="does not fit"):
        build_model(weights={"features.0.0.weight": torch.zeros(1, 1, 1, 1)}, **SMALL)
    with pytest.raises(ValueError, match="unknown backbone"):
        build_model("vgg16")


def test_torchvision_coco_layout_loads_into_resnet50_fpn():
    # torchvision's own maskrcnn_resnet50_fpn (91 COCO classes) has the layout of the COCO weights file.
    coco_like = torchvision.models.detection.maskrcnn_resnet50_fpn(weights=None, weights_backbone=None).state_dict()
    model = build_model("resnet50_fpn", weights=coco_like, **SMALL)
    key = "backbone.fpn.layer_blocks.0.0.weight"
    assert torch.equal(model.state_dict()[key], coco_like[key])
    assert model.roi_heads.box_predictor.cls_score.out_features == 2
    assert all(m.eps == 0.0 for m in model.modules() if isinstance(m, FrozenBatchNorm2d))
