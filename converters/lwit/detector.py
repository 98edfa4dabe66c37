"""The detector side of the converter: the torchvision model of SPEC section 2 (the source
of the expected tensor names and shapes), old→new key names, and BatchNorm folding."""
import re
from pathlib import Path

import numpy as np
import torch

from . import lwt_format, sizes
from .bn_fold import fold_bn

# SPEC section 2: every argument not named here stays at torchvision's default.
SPEC_ARGS = dict(num_classes=sizes.C, min_size=sizes.H, max_size=sizes.W,
                 box_detections_per_img=sizes.N)

BN_SUFFIXES = ("weight", "bias", "running_mean", "running_var", "num_batches_tracked")

# The fully-connected weights the runtime multiplies with gemm_prepacked_b: stored in the
# file's layout 1 (FC panels, weights/FORMAT.md) so that the box head reads them in place.
FC_PANEL_TENSORS = (
    "detector.roi_heads.box_head.fc6.weight",
    "detector.roi_heads.box_head.fc7.weight",
    "detector.roi_heads.box_predictor.cls_score.weight",
    "detector.roi_heads.box_predictor.bbox_pred.weight",
)


# The runtime decides which 3x3 convs run as Winograd F(4,3), by two constants of
# runtime/detector/trunk_plan.h (backbone.cpp conv2_winograd: the stride-1 bottleneck conv2s
# at most kBackboneWinogradMaxWidth wide; fpn.cpp fpn_layer_winograd: the layer blocks of
# the kFpnWinogradLevels finest levels). The converter reads those constants from the
# header rather than repeating the decision. Each such conv gets a companion
# `<conv>.weight_wf4` in layout 2, its weight transformed at conversion so that the runtime
# does not transform it on every call.
TRUNK_PLAN_H = Path(__file__).resolve().parents[2] / "runtime" / "detector" / "trunk_plan.h"
RESNET50_BLOCKS = (3, 4, 6, 3)  # bottlenecks per layer; layer i's conv2 is 64 * 2^(i-1) wide


def trunk_plan_constant(name, header=TRUNK_PLAN_H):
    """The value of `constexpr int NAME = <int>;` in runtime/detector/trunk_plan.h."""
    found = re.findall(rf"constexpr\s+int\s+{name}\s*=\s*(\d+)\s*;", header.read_text())
    if len(found) != 1:
        raise RuntimeError(f"{header}: expected one 'constexpr int {name} = N;', found {len(found)}")
    return int(found[0])


def winograd_f4_convs(max_width, fpn_levels):
    """The convs the runtime runs as Winograd F(4,3), given trunk_plan.h's two constants.
    Block 0 of layers 2..4 has a stride-2 conv2 (torchvision's ResNet v1.5)."""
    convs = []
    for layer, blocks in enumerate(RESNET50_BLOCKS, start=1):
        if 64 << (layer - 1) > max_width:
            continue
        first = 0 if layer == 1 else 1
        convs += [f"detector.backbone.body.layer{layer}.{b}.conv2" for b in range(first, blocks)]
    return tuple(convs + [f"detector.backbone.fpn.layer_blocks.{i}.0" for i in range(fpn_levels)])


WINOGRAD_F4_CONVS = winograd_f4_convs(trunk_plan_constant("kBackboneWinogradMaxWidth"),
                                      trunk_plan_constant("kFpnWinogradLevels"))


def winograd_f4_name(conv):
    return f"{conv}.weight{lwt_format.WINOGRAD_F4_SUFFIX}"


def winograd_f4_tensors(tensors):
    """{companion name: the conv's weight} for WINOGRAD_F4_CONVS, given the detector's
    tensors; write them with layout LAYOUT_WINOGRAD_F4 (the writer transforms them)."""
    return {winograd_f4_name(conv): tensors[f"{conv}.weight"] for conv in WINOGRAD_F4_CONVS}


def detector_layouts(winograd_weights=True):
    """{file name: layout code} of the detector tensors not stored row-major: the FC
    panels, and the Winograd companions unless winograd_weights is False."""
    out = {name: lwt_format.LAYOUT_FC_PANELS for name in FC_PANEL_TENSORS}
    if winograd_weights:
        out.update({winograd_f4_name(c): lwt_format.LAYOUT_WINOGRAD_F4 for c in WINOGRAD_F4_CONVS})
    return out


def build_detector(frozen_bn=False):
    """torchvision's maskrcnn_resnet50_fpn with the SPEC arguments, random weights, eval mode.
    weights_backbone=None (no download) gives nn.BatchNorm2d; frozen_bn=True builds it the
    way torchvision does for a pretrained backbone, with FrozenBatchNorm2d."""
    from torchvision.models import resnet50
    from torchvision.models.detection import MaskRCNN, maskrcnn_resnet50_fpn
    from torchvision.models.detection.backbone_utils import _resnet_fpn_extractor
    from torchvision.ops import FrozenBatchNorm2d
    if frozen_bn:
        body = resnet50(weights=None, norm_layer=FrozenBatchNorm2d)
        model = MaskRCNN(_resnet_fpn_extractor(body, 3), **SPEC_ARGS)
    else:
        model = maskrcnn_resnet50_fpn(weights=None, weights_backbone=None, **SPEC_ARGS)
    return model.eval()


def conv_bn_pairs(model):
    """[(conv key prefix, bn key prefix)]: each BatchNorm and the convolution it follows
    (its previous sibling in the parent module), taken from the model's structure."""
    from torchvision.ops import FrozenBatchNorm2d
    pairs = []
    for parent_name, parent in model.named_modules():
        prev = None
        for name, child in parent.named_children():
            if isinstance(child, (torch.nn.BatchNorm2d, FrozenBatchNorm2d)):
                if not isinstance(prev[1], torch.nn.Conv2d) or prev[1].bias is not None:
                    raise AssertionError(f"{parent_name}.{name}: BatchNorm not after a bias-free conv")
                join = (parent_name + ".") if parent_name else ""
                pairs.append((join + prev[0], join + name))
            prev = (name, child)
    return pairs


_REFERENCE = {}


def reference_layout():
    """(shapes, pairs) of the SPEC model: shapes = {key: shape} of its state_dict without
    num_batches_tracked; pairs = conv_bn_pairs. Built once (a model takes ~1 s)."""
    if not _REFERENCE:
        model = build_detector()
        _REFERENCE["shapes"] = {k: tuple(v.shape) for k, v in model.state_dict().items()
                                if not k.endswith(".num_batches_tracked")}
        _REFERENCE["pairs"] = conv_bn_pairs(model)
    return _REFERENCE["shapes"], _REFERENCE["pairs"]


# torchvision < 0.13 key names → 0.13+ (the _load_from_state_dict of FeaturePyramidNetwork,
# RPNHead and MaskRCNNHeads in torchvision 0.14).
_RENAMES = [
    (re.compile(r"^backbone\.fpn\.(inner_blocks|layer_blocks)\.(\d+)\.(weight|bias)$"),
     r"backbone.fpn.\1.\2.0.\3"),
    (re.compile(r"^rpn\.head\.conv\.(weight|bias)$"), r"rpn.head.conv.0.0.\1"),
]
_MASK_FCN = re.compile(r"^roi_heads\.mask_head\.mask_fcn(\d+)\.(weight|bias)$")


def normalise_key(key):
    """A detector key in torchvision ≥ 0.13 style, without a leading `module.`."""
    if key.startswith("module."):
        key = key[len("module."):]
    for pattern, repl in _RENAMES:
        key = pattern.sub(repl, key)
    m = _MASK_FCN.match(key)
    if m:
        key = f"roi_heads.mask_head.{int(m.group(1)) - 1}.0.{m.group(2)}"
    return key


def normalise_state_dict(state_dict):
    out = {}
    for key, value in state_dict.items():
        new = normalise_key(key)
        if new in out:
            raise ValueError(f"detector: tensors {key} and another one both name {new}")
        out[new] = value
    return out


def _as_f32(name, value):
    if not torch.is_tensor(value):
        raise ValueError(f"detector: {name} is a {type(value).__name__}, not a tensor")
    if not value.is_floating_point():
        raise ValueError(f"detector: tensor {name} has dtype {value.dtype}, expected floating point")
    return value.detach().to(torch.float64)


def _fmt(shape):
    return "(" + ", ".join(str(s) for s in shape) + ")"


def detector_tensors(state_dict, bn_eps=1e-5, log=None):
    """{file name: float32 array} of the detector: names checked against the SPEC model
    (unknown, missing, mis-shaped → ValueError naming the tensor), BatchNorm folded."""
    shapes, pairs = reference_layout()
    sd = normalise_state_dict(state_dict)
    nbt = {k for k in sd if k.endswith(".num_batches_tracked")}
    bn_prefixes = {bn for _, bn in pairs}
    for k in sorted(nbt):
        if k.rsplit(".", 1)[0] not in bn_prefixes:
            raise ValueError(f"detector: unexpected tensor {k}")
    unexpected = sorted(k for k in sd if k not in shapes and k not in nbt)
    if unexpected:
        raise ValueError("detector: unexpected tensor " + ", ".join(unexpected))
    missing = sorted(k for k in shapes if k not in sd)
    if missing:
        raise ValueError("detector: missing tensor " + ", ".join(missing))
    for k, shape in shapes.items():
        got = tuple(sd[k].shape)
        if got != shape:
            raise ValueError(f"detector: tensor {k} has shape {_fmt(got)}, expected {_fmt(shape)}")

    out, used = {}, set(nbt)
    for conv, bn in pairs:
        p = {s: _as_f32(f"{bn}.{s}", sd[f"{bn}.{s}"]) for s in BN_SUFFIXES[:4]}
        w, b = fold_bn(_as_f32(f"{conv}.weight", sd[f"{conv}.weight"]), None,
                       p["weight"], p["bias"], p["running_mean"], p["running_var"], bn_eps)
        out[f"detector.{conv}.weight"] = w
        out[f"detector.{conv}.bias"] = b
        used.update([f"{conv}.weight"] + [f"{bn}.{s}" for s in BN_SUFFIXES[:4]])
    for k in shapes:
        if k not in used:
            out[f"detector.{k}"] = _as_f32(k, sd[k])
    if log:
        log(f"detector: {len(sd)} tensors read, {len(pairs)} BatchNorms folded (eps {bn_eps:g}), "
            f"{len(out)} tensors out")
    return {k: v.numpy().astype(np.float32) for k, v in out.items()}
