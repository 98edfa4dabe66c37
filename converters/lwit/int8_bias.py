"""Empirical bias correction of the int8 detector (SPEC section 8): the integer model is
simulated (int8_reference) on the calibration views, and each quantised layer's float bias
is moved by the difference between fp32's and the simulation's per-channel mean output
(the layer's own output, before the residual and ReLU), then quantised to int32 again.

Quantisation noise through a ReLU has a non-zero mean, and such means add up over the
depth of the network instead of averaging out; this removes them layer by layer. All
layers are corrected at once on each pass, so a layer's correction sees the upstream
corrections of the previous pass only; PASSES passes bring the means close."""
import numpy as np
import torch

from . import calibration, quantize_detector as qd
from .int8_reference import simulated_detector

PASSES = 2


def simulated_means(tensors, q, views):
    """{file layer name: per-channel mean output} of the simulated int8 detector (file
    tensors q) on the views."""
    observed = {}
    model = simulated_detector(calibration.folded_model(tensors), q, observe=observed)
    with torch.no_grad():
        for _, img in views:
            model([calibration.to_input(img)])
    return {name: s / max(n, 1) for name, (s, n) in observed.items()}


def corrected_tensors(tensors, acts, inputs, views, rounding="nearest", passes=PASSES, log=None):
    """quantize_detector.quantized_tensors' (tensors, layouts) with the biases corrected
    empirically; inputs: collect_stats' LayerInputs (their fp32 output means are the target)."""
    offsets = {}
    q, layouts = qd.quantized_tensors(tensors, acts, inputs, rounding)
    for p in range(passes):
        means = simulated_means(tensors, q, views)
        for layer, li in inputs.items():
            name = f"detector.{layer}"
            if name in means and li.out_n:
                offsets[name] = offsets.get(name, 0.0) + (li.output_mean() - means[name])
        q, layouts = qd.quantized_tensors(tensors, acts, inputs, rounding, bias_offsets=offsets)
        if log:
            shift = np.median([float(np.abs(v).mean()) for v in offsets.values()])
            log(f"  bias correction pass {p + 1}/{passes} (median per-layer mean |offset| {shift:.3g})")
    return q, layouts
