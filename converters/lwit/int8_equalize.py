"""Activation equalisation of the int8 detector (SPEC section 8): before calibration, each
activation tensor that one quantised layer writes (through a ReLU) and one quantised layer
reads has its channels rescaled, the producer's weight row and bias of channel c times s[c]
and the consumer's weight column(s) of c divided by s[c]. ReLU(s x) = s ReLU(x) for s > 0,
so the fp32 function is unchanged (up to float rounding); the producer's s8 weights are
per output channel, so their codes do not change either. What changes is the u8 tensor:
with one scale per tensor, a channel whose range is far below the tensor's gets few codes;
s[c] = (R / r[c])^ALPHA (r[c] the channel's calibration maximum, R the tensor's, s capped
at S_MAX) gives it more, at the cost of a coarser grid for its consumer columns (the
consumer's weights stay per output channel). Cross-layer equalisation (Nagel et al. 2019)
with the activation ranges, not the weight ranges, as what is equalised.

The pairs: a bottleneck's conv1 -> conv2 and conv2 -> conv3, box-head fc6 -> fc7, and the
mask head's conv i -> conv i+1 and conv 4 -> the deconvolution. Tensors read by several
layers, added as residuals or read by fp32 layers are not rescaled."""
import numpy as np
import torch

from .detector import RESNET50_BLOCKS

ALPHA = 0.5
S_MAX = 16.0


def pairs():
    """[(producer, consumer, consumer's input-channel axis in its PyTorch weight)]."""
    out = []
    for li, blocks in enumerate(RESNET50_BLOCKS, start=1):
        for b in range(blocks):
            blk = f"backbone.body.layer{li}.{b}"
            out += [(f"{blk}.conv1", f"{blk}.conv2", 1), (f"{blk}.conv2", f"{blk}.conv3", 1)]
    out.append(("roi_heads.box_head.fc6", "roi_heads.box_head.fc7", 1))
    mask = [f"roi_heads.mask_head.{i}.0" for i in range(4)]
    out += [(a, b, 1) for a, b in zip(mask, mask[1:])]
    out.append((mask[-1], "roi_heads.mask_predictor.conv5_mask", 0))
    return out


def channel_maxima(model, views):
    """{producer: per-channel max of its ReLU'd output} of the fp32 model over the views."""
    maxima, handles = {}, []
    for producer, _, _ in pairs():
        def hook(mod, inp, out, name=producer):
            y = out.detach().clamp(min=0)
            if y.numel() == 0:  # a head on a view without proposals or detections
                return
            y = y.transpose(0, 1).reshape(y.shape[1], -1) if y.ndim > 2 else y.t()
            m = y.max(dim=1).values.double().numpy()
            maxima[name] = np.maximum(maxima[name], m) if name in maxima else m
        handles.append(model.get_submodule(producer).register_forward_hook(hook))
    try:
        with torch.no_grad():
            for _, img in views:
                model([torch.from_numpy(img).permute(2, 0, 1).float().div(255.0)])
    finally:
        for h in handles:
            h.remove()
    return maxima


def channel_scales(r, alpha=None, s_max=None):
    """s[c] = clamp((max r / r[c])^alpha, 1, s_max) (default ALPHA, S_MAX); 1 for a channel
    never positive."""
    alpha = ALPHA if alpha is None else alpha
    s_max = S_MAX if s_max is None else s_max
    r = np.asarray(r, np.float64)
    top = r.max() if r.size else 0.0
    s = np.ones_like(r)
    live = r > 0
    if top > 0:
        s[live] = np.clip((top / r[live]) ** alpha, 1.0, s_max)
    return s


def equalized(tensors, maxima, alpha=None, s_max=None):
    """A copy of the detector's (folded fp32) `tensors` with each pair rescaled by
    channel_scales of its producer's maxima (1 where it has none); and {producer: s}."""
    out, scales = dict(tensors), {}
    for producer, consumer, axis in pairs():
        p, c = f"detector.{producer}", f"detector.{consumer}"
        if producer in maxima:
            s = channel_scales(maxima[producer], alpha, s_max)
        else:  # never observed (a head on calibration views without detections): unchanged
            s = np.ones(np.asarray(out[f"{p}.bias"]).shape[0])
        scales[producer] = s
        w = np.asarray(out[f"{p}.weight"], np.float64)
        out[f"{p}.weight"] = (w * s.reshape((-1,) + (1,) * (w.ndim - 1))).astype(np.float32)
        out[f"{p}.bias"] = (np.asarray(out[f"{p}.bias"], np.float64) * s).astype(np.float32)
        w = np.asarray(out[f"{c}.weight"], np.float64)
        shape = [1] * w.ndim
        shape[axis] = -1
        out[f"{c}.weight"] = (w / s.reshape(shape)).astype(np.float32)
    return out, scales
