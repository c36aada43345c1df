"""The landmark detector: a torchvision Mask R-CNN with two classes (background, landmark).

Two backbones, both with a four-level feature pyramid (strides 4, 8, 16, 32, plus the FPN's max-pooled
fifth level), so both use the same anchor generator and RoI pooling:

- ``"mobilenet_v2_fpn"``: MobileNetV2 features under an FPN; the faster on a CPU (``python -m benchmarks.bench_detector``).
- ``"resnet50_fpn"``: torchvision's ``maskrcnn_resnet50_fpn`` architecture.

``weights`` (a file path or an in-memory state dict) may be either

- a whole detector's state dict (keys ``backbone.*``, ``rpn.*``, ``roi_heads.*``), e.g. torchvision's COCO
  ``maskrcnn_resnet50_fpn`` weights: everything loads except the class-specific layers of the box and mask
  predictors, which are replaced for our two classes; or
- an ImageNet classifier's state dict for the chosen backbone (torchvision's ``mobilenet_v2-b0353104.pth`` or
  ``resnet50-*.pth``): it initialises the backbone; the classifier head is ignored.

With pretrained weights the backbone's batch norms are frozen (``FrozenBatchNorm2d``) and only its top
``trainable_backbone_layers`` of 5 stages train, as torchvision does: batches of two images are far too small
to re-estimate batch-norm statistics. From scratch, every layer trains with ordinary batch norm.

The defaults are CPU-friendly and fit the evaluation resolution (320 x 160, see ``preprocess``): the input is
not rescaled (min_size 160, max_size 320 instead of torchvision's 800/1333), anchors are half torchvision's
(16-256 px instead of 32-512, since the images are smaller than torchvision's 800 px scale), and fewer RPN
proposals and RoI samples are used.

To rebuild a trained detector, call ``build_model`` with the same arguments, ``weights`` included (the
pretrained weights decide the batch-norm type), then load the trained state dict.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import torch
from torch import nn
from torchvision.models import mobilenet_v2
from torchvision.models.detection import MaskRCNN
from torchvision.models.detection.anchor_utils import AnchorGenerator
from torchvision.models.detection.backbone_utils import BackboneWithFPN, resnet_fpn_backbone
from torchvision.models.detection.faster_rcnn import FastRCNNPredictor
from torchvision.models.detection.mask_rcnn import MaskRCNNPredictor
from torchvision.ops import FrozenBatchNorm2d, MultiScaleRoIAlign

from landmarks.detect.weights import WeightsError, load_state_dict

BACKBONES = ("mobilenet_v2_fpn", "resnet50_fpn")

# MobileNetV2 ``features`` blocks whose outputs feed the FPN: the last block at each stride 4, 8, 16, 32
# (channels 24, 32, 96, 1280). The names "0".."3" are the ones torchvision's RoI poolers look for.
_MOBILENET_RETURN_LAYERS = {"3": "0", "6": "1", "13": "2", "18": "3"}
_MOBILENET_IN_CHANNELS = [24, 32, 96, 1280]
# First ``features`` block of each of MobileNetV2's five stages (strides 2, 4, 8, 16, 32); used for freezing.
_MOBILENET_STAGE_STARTS = [0, 2, 4, 7, 14]

Weights = str | os.PathLike | Mapping[str, torch.Tensor] | None


def build_model(
    backbone: str = "mobilenet_v2_fpn",
    num_classes: int = 2,
    *,
    weights: Weights = None,
    weights_sha256: str | None = None,
    trainable_backbone_layers: int | None = None,
    min_size: int = 160,
    max_size: int = 320,
    anchor_sizes: Sequence[int] = (16, 32, 64, 128, 256),
    aspect_ratios: Sequence[float] = (0.5, 1.0, 2.0),
    rpn_pre_nms_top_n_train: int = 1000,
    rpn_pre_nms_top_n_test: int = 500,
    rpn_post_nms_top_n_train: int = 500,
    rpn_post_nms_top_n_test: int = 200,
    rpn_batch_size_per_image: int = 128,
    box_batch_size_per_image: int = 64,
    box_detections_per_img: int = 20,
    **maskrcnn_kwargs,
) -> MaskRCNN:
    """A Mask R-CNN for ``num_classes`` classes (background included) in training mode.

    backbone: one of ``BACKBONES``.
    weights: None (random initialisation), a path to a weights file or a state dict; see the module docstring.
    weights_sha256: when given, the weights file must have this sha256.
    trainable_backbone_layers: backbone stages (of 5, counted from the top) that train when ``weights`` is
        given; default 3. Ignored without weights (everything trains).
    min_size, max_size: the input is rescaled so its short side is min_size unless its long side would exceed
        max_size (torchvision's ``GeneralizedRCNNTransform``); 160/320 leaves a 320 x 160 image as it is.
    anchor_sizes: one anchor size per pyramid level (5 levels); aspect_ratios: used at every level.
    rpn_*, box_*: as in ``torchvision.models.detection.MaskRCNN``; rpn_pre_nms_top_n_* counts per pyramid
        level. The mask head dominates the CPU cost (about 1 GFLOP per RoI, forward only), and it runs on the
        sampled positive RoIs in training (at most a quarter of box_batch_size_per_image per image) and on
        every returned detection in inference (at most box_detections_per_img); hence 64 and 20 instead of
        torchvision's 512 and 100. torchvision's other defaults: RPN 2000/1000 pre-NMS, 2000/1000 post-NMS
        (train/test), 256 RPN samples.
    maskrcnn_kwargs: passed on to ``MaskRCNN`` (e.g. ``box_score_thresh``).
    """
    if backbone not in BACKBONES:
        raise ValueError(f"unknown backbone {backbone!r}; expected one of {BACKBONES}")
    if len(anchor_sizes) != 5:
        raise ValueError(f"expected 5 anchor sizes (4 FPN levels + pool), got {len(anchor_sizes)}")
    state = None
    if weights is not None:
        state = dict(weights) if isinstance(weights, Mapping) else load_state_dict(weights, weights_sha256)
    name = "<state dict>" if weights is None or isinstance(weights, Mapping) else str(weights)
    pretrained = state is not None
    trainable = (3 if trainable_backbone_layers is None else trainable_backbone_layers) if pretrained else 5
    if not 0 <= trainable <= 5:
        raise ValueError(f"trainable_backbone_layers must be in [0, 5], got {trainable}")
    norm_layer = FrozenBatchNorm2d if pretrained else nn.BatchNorm2d
    is_detector = state is not None and any(k.startswith("backbone.") for k in state)

    if backbone == "mobilenet_v2_fpn":
        features = mobilenet_v2(weights=None, norm_layer=norm_layer).features
        if pretrained and not is_detector:
            _load_classifier(features, state, "features.", ("classifier.",), name)
        freeze_before = (_MOBILENET_STAGE_STARTS + [len(features)])[5 - trainable]
        for block in features[:freeze_before]:
            block.requires_grad_(False)
        body = BackboneWithFPN(features, _MOBILENET_RETURN_LAYERS, _MOBILENET_IN_CHANNELS, out_channels=256)
    else:
        # The same construction as torchvision's maskrcnn_resnet50_fpn(weights=None, weights_backbone=None),
        # except that the batch-norm type follows ``weights``.
        body = resnet_fpn_backbone(
            backbone_name="resnet50", weights=None, norm_layer=norm_layer, trainable_layers=trainable
        )
        if pretrained and not is_detector:
            _load_classifier(body.body, state, "", ("fc.",), name)

    levels = ["0", "1", "2", "3"]
    model = MaskRCNN(
        body,
        # A detector state dict is loaded with its original predictors first; they are replaced below.
        num_classes=_num_classes_of(state, name) if is_detector else num_classes,
        min_size=min_size,
        max_size=max_size,
        rpn_anchor_generator=AnchorGenerator(
            sizes=tuple((int(s),) for s in anchor_sizes),
            aspect_ratios=(tuple(float(r) for r in aspect_ratios),) * len(anchor_sizes),
        ),
        box_roi_pool=MultiScaleRoIAlign(levels, output_size=7, sampling_ratio=2),
        mask_roi_pool=MultiScaleRoIAlign(levels, output_size=14, sampling_ratio=2),
        rpn_pre_nms_top_n_train=rpn_pre_nms_top_n_train,
        rpn_pre_nms_top_n_test=rpn_pre_nms_top_n_test,
        rpn_post_nms_top_n_train=rpn_post_nms_top_n_train,
        rpn_post_nms_top_n_test=rpn_post_nms_top_n_test,
        rpn_batch_size_per_image=rpn_batch_size_per_image,
        box_batch_size_per_image=box_batch_size_per_image,
        box_detections_per_img=box_detections_per_img,
        **maskrcnn_kwargs,
    )
    if is_detector:
        _load_detector(model, state, name)
        if backbone == "resnet50_fpn":
            # torchvision's COCO Mask R-CNN was trained with FrozenBatchNorm2d eps=0; torchvision sets the
            # same when it loads those weights (overwrite_eps), and so must we to reproduce its features.
            for module in model.modules():
                if isinstance(module, FrozenBatchNorm2d):
                    module.eps = 0.0
    # Fresh predictors for our classes (the tutorial's recipe): box classifier + regressor, and mask logits.
    model.roi_heads.box_predictor = FastRCNNPredictor(model.roi_heads.box_head.fc7.out_features, num_classes)
    mask_predictor = MaskRCNNPredictor(256, 256, num_classes)
    if is_detector:
        # conv5_mask (the mask head's upsampling) is class-agnostic: keep the loaded one.
        mask_predictor.conv5_mask = model.roi_heads.mask_predictor.conv5_mask
    model.roi_heads.mask_predictor = mask_predictor
    return model


def _num_classes_of(state: Mapping[str, torch.Tensor], name: str) -> int:
    key = "roi_heads.box_predictor.cls_score.weight"
    if key not in state:
        raise WeightsError(f"{name}: a detector state dict without {key}")
    return int(state[key].shape[0])


def _load_detector(model: MaskRCNN, state: Mapping[str, torch.Tensor], name: str) -> None:
    """Load a whole detector's state dict into ``model``, built with the same number of classes; every key
    must fit (the class-specific predictors are replaced afterwards)."""
    try:
        result = model.load_state_dict(state, strict=False)
    except RuntimeError as error:  # shape mismatches
        raise WeightsError(f"{name}: does not fit this detector ({str(error).splitlines()[-1].strip()})") from None
    problems = list(result.missing_keys) + list(result.unexpected_keys)
    if problems:
        raise WeightsError(f"{name}: does not fit this detector; e.g. key {problems[0]!r} ({len(problems)} keys)")


def _load_classifier(
    module: nn.Module, state: Mapping[str, torch.Tensor], prefix: str, ignored: tuple[str, ...], name: str
) -> None:
    """Load an ImageNet classifier's weights into its feature extractor ``module``: keys under ``prefix``
    lose it; keys under ``ignored`` (the classification head) are dropped; all others must fit exactly."""
    mapped = {k[len(prefix) :]: v for k, v in state.items() if k.startswith(prefix) and not k.startswith(ignored)}
    if not mapped:
        raise WeightsError(f"{name}: neither a Mask R-CNN nor a matching classifier state dict")
    try:
        module.load_state_dict(mapped, strict=True)
    except RuntimeError as error:
        detail = " ".join(str(error).split())[:200]
        raise WeightsError(f"{name}: does not fit the backbone ({detail})") from None
