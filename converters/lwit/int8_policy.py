"""The int8 policy reference (SPEC section 8): the reference policy of SPEC section 4 with
vis_proj and the seven LSTM cells run in the integer scheme, every scale, multiplier and
shift read from the weight file (weights/FORMAT.md "The int8 policy"). What the runtime's
int8 policy computes, step for step:

- language: each token's emb_word row quantised to the l0 cell's x codes; both layers
  start at h = the h zero point (real 0), c = 0; layer 1 reads layer 0's h codes; s_i / h_G
  are the last layer's h codes dequantised (float32).
- instruction decoder: on a reset h = s_m quantised to the cell's h codes, c = 0, no x;
  otherwise x = the previous argmax's embedding row quantised to the cell's x codes. p^ia /
  p^io from the dequantised h (fp32 out layers, softmax).
- vis_proj: the features quantised to its input codes, the integer GEMM with bias, ReLU and
  requantisation to its output codes, dequantised: v^k_n (fp32 from there on).
- action decoder: starts at h = h_G quantised to its h codes, c = 0; x = [v_t; s_m; q^a;
  q^o] quantised to its x codes; p^a from the dequantised h.
- attention, the mask decoder, softmax and sigmoid: fp32, as the reference policy."""
import numpy as np
import torch

from . import int8_layers, int8_scheme
from . import quantize_policy as qp
from . import reference_policy as rp
from .int8_lstm import Int8LstmCell
from .sizes import COMPLETE, D, F, K, N


def rounding_margin(x, act):
    """How far (in codes) the fp32 values x lie from a rounding boundary of their
    quantisation: min |frac(x / scale) - 1/2|. The action decoder's input is the one fp32
    product (attention, softmax) quantised each step; a runtime whose fp32 arithmetic differs
    in the last bits may round an element within about 1e-4 codes of a boundary the other
    way, and the recurrent state then differs from there on."""
    v = np.asarray(x, np.float64) / np.float64(act.scale)
    return float(np.min(np.abs(v - np.floor(v) - 0.5)))


class Int8Policy:
    """The int8 parts of a weight file's policy (file tensors: lwt_format.read_lwt) and the
    fp32 reference module holding the rest."""

    def __init__(self, tensors, vocab):
        p = "policy."
        self.cells = {cell: Int8LstmCell.from_tensors(tensors, p + cell, p + w_ih, p + w_hh, p + b_hh)
                      for cell, w_ih, w_hh, _, b_hh in qp.cells()}
        v = p + qp.VIS_PROJ
        self.vis_w = np.asarray(tensors[f"{v}.weight"], np.int8)
        self.vis_bias = tensors[f"{v}.bias"]
        self.vis_mult, self.vis_shift = tensors[f"{v}.weight.multiplier"], tensors[f"{v}.weight.shift"]
        self.vis_in = int8_layers.read_activation(tensors, f"{v}.input")
        self.vis_out = int8_layers.read_activation(tensors, f"{v}.output")
        quantised = set(qp.quantized_keys())
        self.model = rp.ReferencePolicy(len(vocab))
        sd = {k[len(p):]: torch.from_numpy(np.array(a)) for k, a in tensors.items()
              if k.startswith(p) and k[len(p):] in self.model.state_dict() and k[len(p):] not in quantised}
        missing = [k for k in self.model.state_dict() if k not in sd and k not in quantised]
        if missing:
            raise ValueError(f"int8 policy: missing fp32 tensors {missing}")
        self.model.load_state_dict(sd, strict=False)
        self.model.eval()
        self.vocab = rp.Vocabulary(vocab)

    def encode(self, enc, ids):
        """(h codes of the last layer, s float32) of one text."""
        l0, l1 = self.cells[f"{enc}.l0"], self.cells[f"{enc}.l1"]
        emb = self.model.emb_word.weight.detach().numpy()
        h0 = np.full(D, l0.act_h.zero_point, np.uint8)
        h1 = np.full(D, l1.act_h.zero_point, np.uint8)
        c0 = np.zeros(D, np.int16)
        c1 = np.zeros(D, np.int16)
        for i in ids:
            h0, c0 = l0.step(l0.quantize_x(emb[i]), h0, c0)
            h1, c1 = l1.step(h0, h1, c1)
        return torch.from_numpy(l1.dequantize_h(h1))

    def project(self, features):
        """v_n of the n valid rows (n x F float32) -> n x d float32, and the u8 codes."""
        f = np.asarray(features, np.float32).reshape(-1, F)
        if f.shape[0] == 0:
            return torch.zeros(0, D), np.zeros((0, D), np.uint8)
        x = self.vis_in.quantize(f).T  # F x n
        acc = int8_scheme.int8_gemm(self.vis_w, x, self.vis_in.zero_point, self.vis_bias)
        codes = int8_scheme.requantize(acc, self.vis_mult[:, None], self.vis_shift[:, None],
                                       self.vis_out.zero_point, lo=self.vis_out.zero_point).T
        return torch.from_numpy(self.vis_out.dequantize(codes)), codes


class Int8Episode:
    """ReferenceEpisode's loop (SPEC section 4) with the int8 parts: records with the same
    fields, plus each timestep's integer state ("int8": h codes and c of the decoders)."""

    @torch.no_grad()
    def __init__(self, policy, goal, instructions):
        self.p, m = policy, policy.model
        self.kinds, self.names = rp.action_kinds(), [name for name, _ in rp.load_actions()]
        goal_ids, instr_ids, self.unknown = rp.encode_episode(policy.vocab, goal, instructions)
        self.h_g = policy.encode("enc_goal", goal_ids)
        self.s_all = [policy.encode("enc_instr", ids) for ids in instr_ids]
        adec = policy.cells["adec.lstm"]
        self.adec = (adec.quantize_h(self.h_g.numpy()), np.zeros(D, np.int16))
        self.idec = None  # (h_a, c_a, h_o, c_o) codes
        self.prev = (0, 0)
        self.reset, self.m, self.t, self.frame_index, self.done = True, 0, 0, 0, False

    def state(self):
        """The decoders' integer state: {name: list of ints}, named as PolicyEpisodeState's
        fields (idec_hq_action, idec_cq_action, ..., adec_hq, adec_cq)."""
        h_a, c_a, h_o, c_o = self.idec
        return {"idec_hq_action": h_a.tolist(), "idec_cq_action": c_a.tolist(),
                "idec_hq_object": h_o.tolist(), "idec_cq_object": c_o.tolist(),
                "adec_hq": self.adec[0].tolist(), "adec_cq": self.adec[1].tolist()}

    def _idec_step(self, s):
        ca, co = self.p.cells["idec.lstm_action"], self.p.cells["idec.lstm_object"]
        idec = self.p.model.idec
        if self.reset:
            h_a, h_o = ca.quantize_h(s.numpy()), co.quantize_h(s.numpy())
            c_a = c_o = np.zeros(D, np.int16)
            x_a = x_o = None
        else:
            h_a, c_a, h_o, c_o = self.idec
            x_a = ca.quantize_x(idec.emb_action.weight[self.prev[0]].numpy())
            x_o = co.quantize_x(idec.emb_object.weight[self.prev[1]].numpy())
        h_a, c_a = ca.step(x_a, h_a, c_a)
        h_o, c_o = co.step(x_o, h_o, c_o)
        self.idec = (h_a, c_a, h_o, c_o)
        p_ia = torch.softmax(idec.out_action(torch.from_numpy(ca.dequantize_h(h_a))), 0)
        p_io = torch.softmax(idec.out_object(torch.from_numpy(co.dequantize_h(h_o))), 0)
        self.prev = (int(torch.argmax(p_ia)), int(torch.argmax(p_io)))
        return p_ia, p_io

    @torch.no_grad()
    def step(self, frame):
        """Policy timesteps on one frame's detections until a robot action or done:
        (records, done). frame: K views of {"features" n x F, "scores" n}."""
        assert not self.done, "the episode is done"
        m, kinds = self.p.model, self.kinds
        views = []
        for k in range(K):
            feats = np.asarray(frame[k]["features"], np.float32).reshape(-1, F)
            assert feats.shape[0] <= N
            v, _ = self.p.project(feats)
            views.append((v, torch.as_tensor(np.asarray(frame[k]["scores"], np.float32))))
        adec = self.p.cells["adec.lstm"]
        records = []
        while True:
            s = self.s_all[self.m]
            p_ia, p_io = self._idec_step(s)
            self.reset = False
            if kinds[self.prev[0]] == "manip":
                q_a, q_o = p_ia, p_io
            else:
                q_a, q_o = m.idec.p_nav_action, m.idec.p_nav_object
            v_t, gates = m.attend(views, s)
            x = torch.cat([v_t, s, q_a, q_o]).numpy()
            margin = rounding_margin(x, adec.act_x)
            xq = adec.quantize_x(x)
            self.adec = adec.step(xq, *self.adec)
            p_a = torch.softmax(m.adec.out(torch.from_numpy(adec.dequantize_h(self.adec[0]))), 0)
            action = int(torch.argmax(p_a))
            rec = {"t": self.t, "frame": self.frame_index, "instr": self.m,
                   "action": self.names[action], "action_index": action, "object": self.prev[1],
                   "p_action": p_a.tolist(), "p_instr_action": p_ia.tolist(),
                   "p_instr_object": p_io.tolist(), "view_gate": gates.tolist(),
                   "mask_det": -1, "p_mask": [], "int8": self.state(), "x_margin": margin,
                   "adec_xq": xq.tolist()}
            if kinds[action] == "manip" and views[0][0].shape[0] > 0:
                p_m = m.mask_scores(views[0][0], s, q_a, q_o)
                rec["mask_det"] = int(torch.argmax(p_m))
                rec["p_mask"] = p_m.tolist()
            records.append(rec)
            self.t += 1
            if action != COMPLETE:
                break
            self.m += 1
            self.reset = True
            if self.m == len(self.s_all):
                self.done = True
                break
        self.frame_index += 1
        return records, self.done


def run_episode(policy, goal, instructions, frames):
    """(records, done, unknown) of the int8 policy over frames (one per robot action)."""
    ep = Int8Episode(policy, goal, instructions)
    return rp.run_frames(ep, frames), ep.done, ep.unknown
