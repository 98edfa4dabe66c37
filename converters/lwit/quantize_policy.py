"""The int8 policy (SPEC section 8; weights/FORMAT.md "Integer LSTM", "The int8 policy"):
vis_proj as a quantised linear layer (s8 weights, u8 input and ReLU'd output) and the
seven LSTM cells (enc_goal l0/l1, enc_instr l0/l1, idec.lstm_action, idec.lstm_object,
adec.lstm) as integer cells with a 16-bit cell state (int8_lstm.Int8LstmCell). Everything
else of the policy stays fp32.

Calibration runs the fp32 reference policy (reference_policy.ReferenceEpisode) over the
calibration episodes: their goal and instructions, and on each image frame the fp32
detector's detections and box features from the detector's calibration pass
(calibration.collect(..., detections=True)). Observed per cell: x and h (the h a cell reads,
including the initial states the policy sets, and the h it writes) and max |c|; for vis_proj
its input features and ReLU'd output. The ranges then follow the detector's rule
(calibration.choose_range), except where a cell's input is an embedding row (enc_*.l0 reads
emb_word rows, idec's cells emb_action / emb_object rows): there the input domain is known
exactly, so x's range is the extremes of that matrix.

The policy's ranges are the observed extremes (POLICY_RULE, whatever --calibration-rule says
for the detector): its calibration sees few timesteps (13 on the two example episodes), and
clipping them costs agreement. Measured on the demo model, calibrated on clean_plate and
look_at_book_in_light, over the policy fixture's four bring-your-own episodes (99 timesteps,
86 with fp32's top-two margin >= 0.1): the same action at 97.7 % of those with max, 93.0 %
with percentile (99.99th), 96.5 % with mse; mean total variation of p_action 0.048, 0.107,
0.090."""
import copy

import numpy as np
import torch

from . import calibration, int8_layers
from . import reference_policy as rp
from .int8_lstm import Int8LstmCell, cell_shift_for
from .sizes import D

VIS_PROJ = "vis_proj"
POLICY_RULE = "max"
# The embedding whose rows a cell reads as x (its range is the matrix's extremes).
EMBEDDING_INPUTS = {"enc_goal.l0": "emb_word.weight", "enc_instr.l0": "emb_word.weight",
                    "idec.lstm_action": "idec.emb_action.weight",
                    "idec.lstm_object": "idec.emb_object.weight"}


def cells():
    """[(cell, w_ih, w_hh, b_ih, b_hh)]: each integer cell's name (FORMAT.md) and its
    state_dict keys, in the order the converter builds them (a layer 1 after its layer 0)."""
    out = []
    for enc in ("enc_goal", "enc_instr"):
        for l in (0, 1):
            out.append((f"{enc}.l{l}", f"{enc}.weight_ih_l{l}", f"{enc}.weight_hh_l{l}",
                        f"{enc}.bias_ih_l{l}", f"{enc}.bias_hh_l{l}"))
    for c in ("idec.lstm_action", "idec.lstm_object", "adec.lstm"):
        out.append((c, f"{c}.weight_ih", f"{c}.weight_hh", f"{c}.bias_ih", f"{c}.bias_hh"))
    return out


def quantized_keys():
    """The fp32 state_dict keys the int8 file replaces (none of them is kept)."""
    keys = [f"{VIS_PROJ}.weight", f"{VIS_PROJ}.bias"]
    for _, w_ih, w_hh, b_ih, b_hh in cells():
        keys += [w_ih, w_hh, b_ih, b_hh]
    return keys


class CellStats:
    def __init__(self):
        self.x, self.h, self.c_max, self.steps = calibration.Stats(), calibration.Stats(), 0.0, 0

    def add(self, x, h_in, h_out, c_out):
        self.x.add(x)
        self.h.add(h_in)
        self.h.add(h_out)
        self.c_max = max(self.c_max, float(c_out.abs().max()))
        self.steps += 1


class _ObservedCell(torch.nn.Module):
    """An LSTMCell that records its x, h and c into a CellStats."""

    def __init__(self, cell, stats):
        super().__init__()
        self.cell, self.stats = cell, stats

    def forward(self, x, hc):
        h, c = self.cell(x, hc)
        self.stats.add(x, hc[0], h, c)
        return h, c


class _ObservedLSTM(torch.nn.Module):
    """A 2-layer nn.LSTM run as two LSTMCells (same weights), recording each layer."""

    def __init__(self, lstm, stats):
        super().__init__()
        self.layers = []
        for l, s in enumerate(stats):
            cell = torch.nn.LSTMCell(lstm.input_size if l == 0 else lstm.hidden_size, lstm.hidden_size)
            cell.load_state_dict({k: getattr(lstm, f"{k}_l{l}").detach() for k in
                                  ("weight_ih", "weight_hh", "bias_ih", "bias_hh")})
            self.layers.append(_ObservedCell(cell, s))

    def forward(self, x):  # T x 1 x I, as ReferencePolicy.encode calls it
        hs, cs = [], []
        seq = x[:, 0]
        for layer in self.layers:
            h = c = torch.zeros(1, D)
            out = []
            for t in range(seq.shape[0]):
                h, c = layer(seq[t:t + 1], (h, c))
                out.append(h[0])
            seq = torch.stack(out)
            hs.append(h[0])
            cs.append(c[0])
        return seq[:, None], (torch.stack(hs)[:, None], torch.stack(cs)[:, None])


def observed_model(model):
    """A copy of the reference policy whose cells and vis_proj record their activations;
    returns (copy, {cell: CellStats}, {"input", "output": Stats} of vis_proj)."""
    m = copy.deepcopy(model).eval()
    stats = {cell: CellStats() for cell, *_ in cells()}
    m.enc_goal = _ObservedLSTM(model.enc_goal, [stats["enc_goal.l0"], stats["enc_goal.l1"]])
    m.enc_instr = _ObservedLSTM(model.enc_instr, [stats["enc_instr.l0"], stats["enc_instr.l1"]])
    m.idec.lstm_action = _ObservedCell(model.idec.lstm_action, stats["idec.lstm_action"])
    m.idec.lstm_object = _ObservedCell(model.idec.lstm_object, stats["idec.lstm_object"])
    m.adec.lstm = _ObservedCell(model.adec.lstm, stats["adec.lstm"])
    vis = {"input": calibration.Stats(), "output": calibration.Stats()}
    m.vis_proj.register_forward_hook(
        lambda mod, inp, out: (vis["input"].add(inp[0]), vis["output"].add(out.clamp(min=0))) and None)
    return m, stats, vis


def reference_model(tensors, vocab):
    """The fp32 reference policy holding the file's fp32 policy tensors."""
    model = rp.ReferencePolicy(len(vocab))
    sd = {k[len("policy."):]: torch.from_numpy(np.ascontiguousarray(v)) for k, v in tensors.items()
          if k.startswith("policy.")}
    model.load_state_dict(sd, strict=True)
    return model.eval()


def calibrate(model, vocab, episodes, log=None):
    """Runs the fp32 policy over episodes [(name, goal, instructions, frames)], frames being
    each K views of {"features" n x F, "scores" n}; returns the observed statistics
    (cells, vis_proj) and the number of policy timesteps run. An episode whose texts the
    policy refuses is skipped (logged); none left is an error."""
    m, stats, vis = observed_model(model)
    words = rp.Vocabulary(vocab)
    timesteps, used = 0, 0
    for name, goal, instructions, frames in episodes:
        try:
            ep = rp.ReferenceEpisode(m, words, goal, instructions)
        except rp.LanguageError as e:
            if log:
                log(f"  policy calibration: skipping {name}: {e}")
            continue
        used += 1
        for frame in frames:
            records, done = ep.step(frame)
            timesteps += len(records)
            if done:
                break
        if log:
            log(f"  policy calibration: {name}: {ep.t} timesteps on {ep.frame_index} frames")
    if used == 0:
        raise ValueError("policy calibration: no calibration episode has a goal and instructions "
                         "the policy accepts")
    return stats, vis, timesteps


def _embedding_activation(tensors, key):
    w = np.asarray(tensors[f"policy.{key}"], np.float32)
    return int8_layers.Activation.from_range(float(w.min()), float(w.max()))


def quantized_tensors(tensors, stats, vis, rule=POLICY_RULE):
    """The file's tensors with vis_proj and the seven cells replaced by their int8 tensors
    (no fp32 copy kept), and {name: layout} of the int8 weights."""
    out = {k: v for k, v in tensors.items() if k[len("policy."):] not in set(quantized_keys())}
    layouts = {}

    def act(s):
        return int8_layers.Activation.from_range(*calibration.choose_range(s, rule))
    p = "policy."
    t, lay = int8_layers.layer_tensors(p + VIS_PROJ, tensors[p + f"{VIS_PROJ}.weight"],
                                       tensors[p + f"{VIS_PROJ}.bias"], act(vis["input"]), act(vis["output"]))
    out.update(t)
    layouts.update(lay)
    built = {}
    for cell, w_ih, w_hh, b_ih, b_hh in cells():
        s = stats[cell]
        if cell in EMBEDDING_INPUTS:
            act_x = _embedding_activation(tensors, EMBEDDING_INPUTS[cell])
        elif cell.endswith(".l1"):
            act_x = built[cell[:-1] + "0"].act_h  # layer 1 reads layer 0's h codes
        else:
            act_x = act(s.x)
        h_lo, h_hi = calibration.choose_range(s.h, rule)
        act_h = int8_layers.Activation.from_range(max(h_lo, -1.0), min(h_hi, 1.0))
        try:
            q = Int8LstmCell(tensors[p + w_ih], tensors[p + w_hh], tensors[p + b_ih], tensors[p + b_hh],
                             act_x, act_h, cell_shift_for(s.c_max))
        except ValueError as e:
            raise ValueError(f"policy.{cell}: {e}")
        built[cell] = q
        t, lay = q.tensors(p + cell, p + w_ih, p + w_hh, p + b_hh)
        out.update(t)
        layouts.update(lay)
    return out, layouts
