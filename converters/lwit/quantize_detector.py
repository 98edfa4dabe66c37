"""The int8 detector (SPEC section 8): which layers are quantised, which activation tensor
each reads, writes and adds, and their tensors in the weight file.

Quantised: every conv of the backbone, the FPN, the RPN 3x3 and the mask head, the mask
deconvolution, box-head fc6 and fc7. They stay fp32: the RPN's 1x1 objectness and box
convs, the box predictor, the mask logits conv (and preprocessing, RoIAlign, decoding, NMS,
paste). Activation tensors are u8 per tensor; a tensor read by several layers has one
quantisation:
- a bottleneck's conv3 adds its identity (the block input, or its downsample's output) as
  a residual and writes the block output (after the ReLU);
- an FPN lateral (inner) conv adds the upsampled coarser merged map as a residual and
  writes its level's merged map; the four layer (3x3) convs share one output tensor
  quantisation ("fpn.out"), which the RPN conv reads on every level (and the max-pooled
  P6 inherits);
- the box head's fc6 reads its RoIAlign output quantised ("box.roi"), the mask head its own
  ("mask.roi").

The deconvolution conv5_mask (PyTorch weight [in, out, 2, 2]) is stored as the i8
[out, 2, 2, in] (FORMAT.md): rows = output channels, each the 4 taps' K = in weights."""
import numpy as np

from . import calibration, int8_layers, int8_rounding, lwt_format
from .detector import RESNET50_BLOCKS

DECONV = "roi_heads.mask_predictor.conv5_mask"

# The converter's defaults (converters/README.md "int8 agreement": measured against the
# alternatives): activation equalisation on, weights rounded to nearest.
EQUALIZE = True
ROUNDING = "nearest"


def layer_graph():
    """[(layer, input tensor, output tensor, residual tensor or None)] in model order, and
    {tensor id: (module, "in" | "out" | "relu")}: where calibration observes each tensor."""
    layers, observed = [], {"input": ("backbone.body", "in")}
    layers.append(("backbone.body.conv1", "input", "stem", None))
    observed["stem"] = ("backbone.body.conv1", "relu")
    prev = "stem"
    for li, blocks in enumerate(RESNET50_BLOCKS, start=1):
        for b in range(blocks):
            blk = f"backbone.body.layer{li}.{b}"
            residual = prev
            if b == 0:
                layers.append((f"{blk}.downsample.0", prev, f"{blk}.downsample", None))
                observed[f"{blk}.downsample"] = (f"{blk}.downsample", "out")
                residual = f"{blk}.downsample"
            layers.append((f"{blk}.conv1", prev, f"{blk}.conv1", None))
            layers.append((f"{blk}.conv2", f"{blk}.conv1", f"{blk}.conv2", None))
            layers.append((f"{blk}.conv3", f"{blk}.conv2", blk, residual))
            observed[f"{blk}.conv1"] = (f"{blk}.conv1", "relu")
            observed[f"{blk}.conv2"] = (f"{blk}.conv2", "relu")
            observed[blk] = (blk, "out")
            prev = blk
    for i in reversed(range(4)):
        top = f"backbone.body.layer{i + 1}.{RESNET50_BLOCKS[i] - 1}"
        layers.append((f"backbone.fpn.inner_blocks.{i}.0", top, f"fpn.inner.{i}",
                       f"fpn.inner.{i + 1}" if i < 3 else None))
        layers.append((f"backbone.fpn.layer_blocks.{i}.0", f"fpn.inner.{i}", "fpn.out", None))
        observed[f"fpn.inner.{i}"] = (f"backbone.fpn.layer_blocks.{i}", "in")
    observed["fpn.out"] = ("rpn.head", "in_list")  # the five maps the RPN conv reads (P6 too)
    layers.append(("rpn.head.conv.0.0", "fpn.out", "rpn.conv", None))
    observed["rpn.conv"] = ("rpn.head.conv", "out")
    layers.append(("roi_heads.box_head.fc6", "box.roi", "box.fc6", None))
    layers.append(("roi_heads.box_head.fc7", "box.fc6", "box.fc7", None))
    observed["box.roi"] = ("roi_heads.box_head", "in")
    observed["box.fc6"] = ("roi_heads.box_head.fc6", "relu")
    observed["box.fc7"] = ("roi_heads.box_head.fc7", "relu")
    prev = "mask.roi"
    observed["mask.roi"] = ("roi_heads.mask_head", "in")
    for i in range(4):
        layers.append((f"roi_heads.mask_head.{i}.0", prev, f"mask.{i}", None))
        observed[f"mask.{i}"] = (f"roi_heads.mask_head.{i}", "out")
        prev = f"mask.{i}"
    layers.append((DECONV, prev, "mask.deconv", None))
    observed["mask.deconv"] = (DECONV, "relu")
    return layers, observed


def collect_stats(model, views, log=None, layer_inputs=False, detections=None):
    """{tensor id: calibration.Stats} of the fp32 model on the views (and, into the list
    `detections` when given, each view's detections and box features); with layer_inputs,
    also {layer: int8_rounding.LayerInputs} (for quantized_tensors' rounding), same pass."""
    layers = [layer for layer, _, _, _ in layer_graph()[0]] if layer_inputs else []
    inputs, handles = int8_rounding.attach(model, layers)
    try:
        stats = calibration.collect(model, views, layer_graph()[1], log=log, detections=detections)
    finally:
        for h in handles:
            h.remove()
    return (stats, inputs) if layer_inputs else stats


def activations(stats, rule):
    """{tensor id: int8_layers.Activation} by the calibration rule."""
    return {tid: int8_layers.Activation.from_range(*calibration.choose_range(s, rule))
            for tid, s in sorted(stats.items())}


def quantized_tensors(tensors, acts, inputs=None, rounding="nearest", bias_correction=False, bias_offsets=None):
    """The int8 detector's file tensors: `tensors` (the fp32 file's, folded) with each
    quantised layer's weight and bias replaced by layer_tensors' (no fp32 copy kept), and
    {name: layout} of the int8 weights. inputs: {layer: int8_rounding.LayerInputs} from
    collect_stats, needed by rounding "gptq" and bias_correction (int8_rounding).
    bias_offsets: {layer: float array [out]} added to the layer's float bias before it is
    quantised (int8_bias's empirical correction)."""
    if (rounding != "nearest" or bias_correction) and inputs is None:
        raise ValueError(f"weight rounding {rounding!r} / bias correction need the layers' calibration inputs")
    layers, _ = layer_graph()
    out = {k: v for k, v in tensors.items() if not k.endswith(lwt_format.WINOGRAD_F4_SUFFIX)}
    layouts = {}
    for layer, t_in, t_out, t_res in layers:
        name = f"detector.{layer}"
        w, b = out.pop(f"{name}.weight"), out.pop(f"{name}.bias")
        if bias_offsets and name in bias_offsets:
            b = (np.asarray(b, np.float64) + bias_offsets[name]).astype(np.float32)
        if layer == DECONV:
            w = np.ascontiguousarray(np.transpose(w, (1, 2, 3, 0)))  # [in, out, kh, kw] -> [out, kh, kw, in]
        rnd = None
        if rounding != "nearest" or bias_correction:
            def rnd(w, b, scales, li=inputs[layer], deconv=layer == DECONV):
                return int8_rounding.round_layer(w, b, scales, li, rounding, bias_correction, deconv)
        t, lay = int8_layers.layer_tensors(name, w, b, acts[t_in], acts[t_out],
                                           residual=acts[t_res] if t_res else None, rounding=rnd)
        out.update(t)
        layouts.update(lay)
    return out, layouts


def calibrate_and_quantize(tensors, views, rule, log=None, equalize=EQUALIZE, rounding=ROUNDING, detections=None):
    """quantized_tensors' (tensors, layouts) of the fp32 file `tensors`, calibrated on the
    views (label, H x W x 3 uint8) by `rule`: first, if equalize, the activation
    equalisation (int8_equalize, one fp32 pass for its channel ranges), then the calibration
    pass (with the layer inputs if rounding needs them; each view's fp32 detections and box
    features into the list `detections` when given), then the rounding."""
    from . import int8_equalize
    log = log or (lambda msg: None)
    if equalize:
        log(f"calibration: per-channel ranges over {len(views)} views (activation equalisation)")
        maxima = int8_equalize.channel_maxima(calibration.folded_model(tensors), views)
        tensors, scales = int8_equalize.equalized(tensors, maxima)
        log(f"calibration: {len(scales)} activation tensors equalised")
    log(f"calibration: running the fp32 detector over {len(views)} views")
    got = collect_stats(calibration.folded_model(tensors), views, log=log, layer_inputs=rounding != "nearest",
                        detections=detections)
    stats, inputs = got if rounding != "nearest" else (got, None)
    acts = activations(stats, rule)
    log(f"calibration: {len(acts)} activation tensors, ranges by the {rule} rule"
        + (f", weights by {rounding} rounding" if rounding != "nearest" else ""))
    return quantized_tensors(tensors, acts, inputs, rounding)


def quantized_layer_names():
    return [f"detector.{layer}" for layer, _, _, _ in layer_graph()[0]]
