"""A simulation of the int8 detector (the int8 reference of SPEC section 8), reading the
scales, multipliers, shifts and integer weights of the int8 file's tensors: torchvision's
detector with each quantised layer replaced by its integer arithmetic (int8_scheme), the
rest (RPN 1x1 convs, RoIAlign, predictors, decoding, NMS, paste) fp32 as SPEC allows.

Each simulated layer takes its fp32 input, quantises it with the layer's input
quantisation (exact: the input is the previous layer's dequantised codes, so the codes come
back unchanged), computes the int32 accumulators exactly (float64 convolution of integer
values: |sum| < 2^53), adds the residual term, requantises with the one rounding rule, and
returns the dequantised output. weights_only=True instead runs each layer in fp32 on
dequantised s8 weights (the weights-only figure), and a layer named in `keep` runs in fp32
on its fp32 weight and bias (what keeping that layer fp32 would buy: SPEC lets the runtime
quantise them all, so this is measurement only)."""
from collections import OrderedDict

import numpy as np
import torch
import torch.nn.functional as F

from . import int8_scheme
from .int8_layers import read_activation
from .quantize_detector import DECONV, layer_graph


class SimLayer(torch.nn.Module):
    """One quantised conv, linear or deconvolution of the int8 file."""

    def __init__(self, t, name, kind, stride=1, padding=0, weights_only=False, keep=None, observe=None):
        super().__init__()
        self.kind, self.stride, self.padding, self.weights_only = kind, stride, padding, weights_only
        self.name, self.observe = name, observe
        self.fp32 = None
        if keep and name in keep:  # (weight in PyTorch's layout, bias), float64
            self.fp32 = tuple(torch.from_numpy(np.asarray(a, np.float64)) for a in keep[name])
        q = t[f"{name}.weight"].astype(np.float64)
        if kind == "deconv":  # stored [out, 2, 2, in] -> PyTorch's [in, out, 2, 2]
            q = np.transpose(q, (3, 0, 1, 2))
        self.w = torch.from_numpy(np.ascontiguousarray(q))
        self.scale = torch.from_numpy(t[f"{name}.weight.scale"].astype(np.float64))
        self.bias = torch.from_numpy(t[f"{name}.bias"].astype(np.float64))
        self.mult, self.shift = t[f"{name}.weight.multiplier"], t[f"{name}.weight.shift"]
        self.a_in, self.a_out = read_activation(t, f"{name}.input"), read_activation(t, f"{name}.output")
        self.res = None
        if f"{name}.res.multiplier" in t:
            self.res = (read_activation(t, f"{name}.res.input"), t[f"{name}.res.multiplier"], t[f"{name}.res.shift"])

    def _op(self, x, w):
        if self.kind == "conv":
            return F.conv2d(x, w, stride=self.stride, padding=self.padding)
        if self.kind == "linear":
            return x @ w.t()
        return F.conv_transpose2d(x, w, stride=2)

    def _channel(self, v, ndim):
        return v.reshape((-1,) + (1,) * (ndim - 2)) if ndim > 2 else v

    def _observe(self, y):
        """Adds y's (the layer's own output before residual and ReLU, real) per-channel sum
        and count to observe[name]."""
        if self.observe is not None:
            dims = [d for d in range(y.ndim) if d != (1 if y.ndim > 2 else y.ndim - 1)]
            s = self.observe.setdefault(self.name, [0.0, 0])
            s[0] = s[0] + y.double().sum(dims).numpy()
            s[1] += y.numel() // y.shape[1 if y.ndim > 2 else -1]

    def forward(self, x, residual=None):
        if self.fp32 is not None:
            y = self._op(x.double(), self.fp32[0])
            y = y + self._channel(self.fp32[1], y.ndim)
            self._observe(y)
            if residual is not None:
                y = y + residual.double()
            return (F.relu(y) if self.relu else y).float()
        if self.weights_only:
            wscale = self.scale.reshape((1, -1, 1, 1) if self.kind == "deconv" else (-1,) + (1,) * (self.w.ndim - 1))
            y = self._op(x.double(), self.w * wscale)
            unit = float(self.a_in.scale) * self.scale
            y = y + self._channel(self.bias * unit, y.ndim)
            self._observe(y)
            if residual is not None:
                y = y + residual.double()
            return (F.relu(y) if self.relu else y).float()
        a = self.a_in
        codes = torch.clamp(torch.round(x.double() / float(a.scale)) + a.zero_point, 0, 255)
        acc = self._op(codes - a.zero_point, self.w)
        acc = acc + self._channel(self.bias, acc.ndim)
        acc = int8_scheme.wrap_int32(acc.numpy().astype(np.int64))
        shape = (1, -1) + (1,) * (acc.ndim - 2)
        if self.observe is not None:
            unit = np.float64(a.scale) * self.scale.numpy()
            self._observe(torch.from_numpy(acc * (unit.reshape(shape) if acc.ndim > 2 else unit)))
        if self.res is not None:
            r, rm, rs = self.res
            rc = np.clip(np.round(residual.double().numpy() / np.float64(r.scale)) + r.zero_point, 0, 255)
            acc = int8_scheme.wrap_int32(acc + int8_scheme.residual_term(rc.astype(np.int64), r.zero_point,
                                                                         rm.reshape(shape), rs.reshape(shape)))
        lo = self.a_out.zero_point if self.relu else 0
        out = int8_scheme.requantize(acc, self.mult.reshape(shape), self.shift.reshape(shape), self.a_out.zero_point, lo, 255)
        return torch.from_numpy(self.a_out.dequantize(out))

    relu = False


def _sim(t, name, kind="conv", relu=False, **kw):
    m = SimLayer(t, f"detector.{name}", kind, **kw)
    m.relu = relu
    return m


class SimBottleneck(torch.nn.Module):
    def __init__(self, t, prefix, block, w):
        super().__init__()
        conv2 = block.conv2
        self.conv1 = _sim(t, f"{prefix}.conv1", relu=True, **w)
        self.conv2 = _sim(t, f"{prefix}.conv2", relu=True, stride=conv2.stride, padding=conv2.padding, **w)
        self.conv3 = _sim(t, f"{prefix}.conv3", relu=True, **w)
        self.down = None
        if block.downsample is not None:
            self.down = _sim(t, f"{prefix}.downsample.0", stride=block.downsample[0].stride, **w)

    def forward(self, x):
        identity = self.down(x) if self.down is not None else x
        return self.conv3(self.conv2(self.conv1(x)), residual=identity)


class SimFPN(torch.nn.Module):
    def __init__(self, t, w):
        super().__init__()
        self.inner = torch.nn.ModuleList(_sim(t, f"backbone.fpn.inner_blocks.{i}.0", **w) for i in range(4))
        self.layer = torch.nn.ModuleList(_sim(t, f"backbone.fpn.layer_blocks.{i}.0", padding=1, **w) for i in range(4))

    def forward(self, x):
        names, x = list(x.keys()), list(x.values())
        last = self.inner[3](x[3])
        results = [self.layer[3](last)]
        for i in range(2, -1, -1):
            top = F.interpolate(last, size=x[i].shape[-2:], mode="nearest")
            last = self.inner[i](x[i], residual=top)
            results.insert(0, self.layer[i](last))
        results.append(F.max_pool2d(results[-1], 1, 2, 0))
        return OrderedDict(zip(names + ["pool"], results))


def simulated_detector(model, tensors, weights_only=False, keep=None, observe=None):
    """`model` (torchvision, the folded fp32 detector: calibration.folded_model) with its
    quantised layers replaced by their simulation from the int8 file's `tensors`; keep:
    {file layer name (detector.<layer>): (fp32 weight, bias)} of layers run in fp32;
    observe: a dict that each layer's forward fills with {file layer name: [per-channel sum,
    count]} of its own real output (before the residual and ReLU)."""
    w = dict(weights_only=weights_only, keep=keep, observe=observe)
    body = model.backbone.body
    body.conv1 = _sim(tensors, "backbone.body.conv1", relu=True, stride=2, padding=3, **w)
    for li in range(1, 5):
        layer = getattr(body, f"layer{li}")
        for b in range(len(layer)):
            layer[b] = SimBottleneck(tensors, f"backbone.body.layer{li}.{b}", layer[b], w)
    model.backbone.fpn = SimFPN(tensors, w)
    model.rpn.head.conv[0][0] = _sim(tensors, "rpn.head.conv.0.0", relu=True, padding=1, **w)
    bh = model.roi_heads.box_head
    bh.fc6 = _sim(tensors, "roi_heads.box_head.fc6", kind="linear", relu=True, **w)
    bh.fc7 = _sim(tensors, "roi_heads.box_head.fc7", kind="linear", relu=True, **w)
    for i in range(4):
        model.roi_heads.mask_head[i][0] = _sim(tensors, f"roi_heads.mask_head.{i}.0", relu=True, padding=1, **w)
    model.roi_heads.mask_predictor.conv5_mask = _sim(tensors, DECONV, kind="deconv", relu=True, **w)
    assert len(layer_graph()[0]) == 69
    return model.eval()
