"""Activation statistics of the fp32 detector on calibration frames, and the rules that turn
them into u8 ranges (SPEC section 8). The model run is torchvision's (the converter's
reference) with the converted, BatchNorm-folded weights, so it computes what the fp32 file
computes.

Each activation tensor of the int8 layer graph (quantize_detector.LAYERS) is observed by a
hook: its exact min and max, and a deterministic strided sample of at most SAMPLES values
per call, from which the percentile and MSE rules choose the range."""
import numpy as np
import torch

from . import detector as det
from .calibration_frames import RULES

SAMPLES = 4096  # values kept per tensor per hook call
PERCENTILE = 99.99
MSE_CANDIDATES = 64


class Stats:
    """Min, max and a sample of one activation tensor over all calibration calls."""

    def __init__(self):
        self.lo, self.hi, self.count, self.parts = np.inf, -np.inf, 0, []

    def add(self, t):
        x = t.detach().reshape(-1)
        if x.numel() == 0:  # e.g. the mask head's input on a view without detections
            return
        self.count += x.numel()
        self.lo = min(self.lo, float(x.min()))
        self.hi = max(self.hi, float(x.max()))
        step = max(1, -(-x.numel() // SAMPLES))
        self.parts.append(x[step // 2::step].numpy().astype(np.float32).copy())

    def sample(self):
        return np.concatenate(self.parts) if self.parts else np.zeros(1, np.float32)


def choose_range(stats, rule):
    """(lo, hi) of a tensor by rule: "max" = the observed extremes; "percentile" = the
    (100 - PERCENTILE) and PERCENTILE percentiles of the sample; "mse" = the range, shrunk
    from the extremes by a common factor, whose u8 quantisation of the sample has the least
    squared error."""
    lo, hi = min(stats.lo, 0.0), max(stats.hi, 0.0)
    if rule == "max":
        return lo, hi
    s = stats.sample().astype(np.float64)
    if rule == "percentile":
        return min(float(np.percentile(s, 100 - PERCENTILE)), 0.0), max(float(np.percentile(s, PERCENTILE)), 0.0)
    if rule == "mse":
        best, best_err = (lo, hi), np.inf
        for f in np.geomspace(0.02, 1.0, MSE_CANDIDATES):
            a, b = lo * f, hi * f
            if b - a <= 0:
                continue
            scale = (b - a) / 255.0
            zp = np.clip(np.round(-a / scale), 0, 255)
            q = np.clip(np.round(s / scale) + zp, 0, 255)
            err = np.mean((scale * (q - zp) - s) ** 2)
            if err < best_err:
                best, best_err = (a, b), err
        return best
    raise ValueError(f"unknown calibration rule {rule!r} (one of {', '.join(RULES)})")


def folded_model(tensors):
    """torchvision's detector (SPEC arguments) holding the file's folded fp32 detector
    tensors: each BatchNorm replaced by the identity, its conv given the folded bias."""
    model = det.build_detector()
    for conv, bn in det.conv_bn_pairs(model):
        parent_name, _, child = bn.rpartition(".")
        parent = model.get_submodule(parent_name) if parent_name else model
        setattr(parent, child, torch.nn.Identity())
        c = model.get_submodule(conv)
        c.bias = torch.nn.Parameter(torch.zeros(c.out_channels))
    sd = {k[len("detector."):]: torch.from_numpy(np.ascontiguousarray(v)) for k, v in tensors.items()
          if k.startswith("detector.") and not k.endswith(det.lwt_format.WINOGRAD_F4_SUFFIX)}
    model.load_state_dict(sd, strict=True)
    return model.eval()


def to_input(img):
    return torch.from_numpy(img).permute(2, 0, 1).float().div(255.0)


def attach_observers(model, observed):
    """Forward hooks feeding observed[tensor id] (a Stats) from the modules that produce
    the tensors of the int8 layer graph; returns the hook handles. observed maps tensor id
    -> (module name, "in" | "in_list" | "out" | "relu"): the module's input (or each tensor of
    its input list), output, or ReLU'd output."""
    stats, handles = {}, []
    for tid, (module, what) in observed.items():
        stats[tid] = Stats()
        m = model.get_submodule(module)
        if what == "in":
            handles.append(m.register_forward_pre_hook(lambda mod, inp, s=stats[tid]: s.add(inp[0])))
        elif what == "in_list":
            handles.append(m.register_forward_pre_hook(
                lambda mod, inp, s=stats[tid]: [s.add(t) for t in inp[0]] and None))
        else:
            relu = what == "relu"
            handles.append(m.register_forward_hook(
                lambda mod, inp, out, s=stats[tid], relu=relu: s.add(out.clamp(min=0) if relu else out)))
    return stats, handles


class _Detections:
    """Hooks that give each view's final detections their box features (the TwoMLPHead
    output of the proposal each came from), as the fp32 runtime passes them to the policy."""

    def __init__(self, model):
        self.model, self.out = model, {}
        rh = model.roi_heads
        self.handles = [m.register_forward_hook(lambda mod, inp, o, n=n: self.out.__setitem__(n, o))
                        for n, m in (("rpn", model.rpn), ("box_head", rh.box_head),
                                     ("box_predictor", rh.box_predictor))]

    def view(self, result):
        """{"features" n x F, "scores" n} of torchvision's result for the last view."""
        from .fixtures.detector_reference import postprocess_with_source
        class_logits, box_regression = self.out["box_predictor"]
        _, scores, _, source = postprocess_with_source(
            self.model.roi_heads, class_logits, box_regression, self.out["rpn"][0][0],
            (det.sizes.H, det.sizes.W))
        assert torch.equal(scores, result["scores"]), "re-implemented postprocessing: scores differ"
        return {"features": self.out["box_head"][source].numpy().copy(), "scores": scores.numpy().copy()}


def collect(model, views, observed, log=None, views_per_frame=5, detections=None):
    """Run the model over every view (label, H x W x 3 uint8, a frame's views adjacent);
    {tensor id: Stats}. Logs once per frame. detections: a list that receives each view's
    {"features", "scores"} (the policy's calibration input), or None."""
    stats, handles = attach_observers(model, observed)
    dets = _Detections(model) if detections is not None else None
    if dets:
        handles += dets.handles
    try:
        with torch.no_grad():
            for i, (label, img) in enumerate(views):
                result = model([to_input(img)])[0]
                if dets:
                    detections.append(dets.view(result))
                if log and (i + 1) % views_per_frame == 0:
                    log(f"  calibrated frame {(i + 1) // views_per_frame}/{len(views) // views_per_frame}"
                        f" ({label.rsplit(' ', 1)[0]})")
    finally:
        for h in handles:
            h.remove()
    return stats
