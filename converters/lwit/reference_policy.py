"""The PyTorch reference of the LWIT policy (SPEC sections 3, 4 and 5).

- ReferencePolicy: the training-side module; its state_dict has exactly the SPEC section 3
  names and shapes (policy_names.policy_shapes).
- tokenize / Vocabulary / encode_episode: the language side of SPEC section 5.
- run_episode: the episode loop of SPEC section 4 over given per-step detections, returning
  one record per policy timestep (the fields of lwit-run's trace.jsonl, minus file paths).
- make_policy_checkpoint / demo_vocab: a seeded synthetic checkpoint whose episodes visit
  navigation, manipulation and COMPLETE within a few dozen steps (test and demo fixture).

Stable API (used by the converter's demo fixture and the policy fixtures):
    demo_vocab() -> [str]
    make_policy_checkpoint(seed, vocab) -> OrderedDict {key: float32 tensor}
    ReferencePolicy(vocab_size); load_state_dict(...)
    tokenize(text) -> [str]
    Vocabulary(words).encode(text, goal=False) -> (ids, unknown_count)
    encode_episode(vocab, goal, instructions) -> (goal_ids, [instr_ids], unknown_count)
    run_episode(model, vocab, goal, instructions, frames) -> (records, done, unknown)
    ReferenceEpisode(model, vocab, goal, instructions).step(frame) -> (records, done)
"""
import math
from collections import OrderedDict

import torch
from torch import nn

from .policy_names import policy_shapes
from .sizes import COMPLETE, D, E, F, K, L_MAX, N, NA, NO, T_MAX, load_actions


# ---------------------------------------------------------------------------------------------
# Language (SPEC section 5)

_WHITESPACE = b" \t\n\r\x0b\x0c"


def _is_word_byte(b):
    return (0x30 <= b <= 0x39) or (0x41 <= b <= 0x5A) or (0x61 <= b <= 0x7A) or b >= 0x80


def tokenize(text):
    """Tokens of text (str or UTF-8 bytes) as str. ASCII letters are lower-cased; a token is a
    maximal run of letters, digits and bytes >= 0x80, or a single other printable ASCII
    character (0x21..0x7E); whitespace separates tokens; other control bytes are dropped."""
    raw = text.encode("utf-8") if isinstance(text, str) else bytes(text)
    tokens, i = [], 0
    while i < len(raw):
        b = raw[i]
        if _is_word_byte(b):
            j = i
            while j < len(raw) and _is_word_byte(raw[j]):
                j += 1
            tokens.append(raw[i:j].lower().decode("utf-8", errors="surrogateescape"))
            i = j
        elif 0x21 <= b <= 0x7E:
            tokens.append(chr(b))
            i += 1
        else:  # whitespace or another control byte
            i += 1
    return tokens


class LanguageError(ValueError):
    """A goal/instruction set the policy refuses (SPEC section 5)."""


class Vocabulary:
    def __init__(self, words):
        self.words = list(words)
        self.index = {}
        for i, w in enumerate(self.words):
            self.index.setdefault(w, i)
        self.goal = self.index.get("<<goal>>")
        self.unk = self.index.get("<<unk>>", self.index.get("<unk>"))

    def __len__(self):
        return len(self.words)

    def encode(self, text, what="text", goal=False):
        """(ids, unknown count). Raises LanguageError for an empty text, more than T_max tokens,
        or no token in the vocabulary. The goal gets <<goal>> appended when present (it does
        not count towards T_max nor as a word found)."""
        tokens = tokenize(text)
        if not tokens:
            raise LanguageError(f"{what} is empty")
        if len(tokens) > T_MAX:
            raise LanguageError(f"{what} has {len(tokens)} tokens, at most {T_MAX}")
        ids, unknown, found = [], 0, 0
        for tok in tokens:
            i = self.index.get(tok)
            if i is None:
                unknown += 1
                if self.unk is not None:
                    ids.append(self.unk)
            else:
                found += 1
                ids.append(i)
        if found == 0:
            raise LanguageError(f"{what}: no word is in the vocabulary")
        if goal and self.goal is not None:
            ids.append(self.goal)
        return ids, unknown


def encode_episode(vocab, goal, instructions):
    """(goal_ids, [instruction ids], unknown words) or LanguageError."""
    if not instructions:
        raise LanguageError("no instructions")
    if len(instructions) > L_MAX:
        raise LanguageError(f"{len(instructions)} instructions, at most {L_MAX}")
    goal_ids, unknown = vocab.encode(goal, "goal", goal=True)
    instr_ids = []
    for i, text in enumerate(instructions):
        ids, u = vocab.encode(text, f"instruction {i}")
        instr_ids.append(ids)
        unknown += u
    return goal_ids, instr_ids, unknown


# ---------------------------------------------------------------------------------------------
# The module (SPEC section 3)

class InstructionDecoder(nn.Module):
    def __init__(self):
        super().__init__()
        self.emb_action = nn.Embedding(NA, D)
        self.emb_object = nn.Embedding(NO, D)
        self.lstm_action = nn.LSTMCell(D, D)
        self.lstm_object = nn.LSTMCell(D, D)
        self.out_action = nn.Linear(D, NA)
        self.out_object = nn.Linear(D, NO)
        self.p_nav_action = nn.Parameter(torch.zeros(NA))
        self.p_nav_object = nn.Parameter(torch.zeros(NO))


class HierarchicalAttention(nn.Module):
    def __init__(self):
        super().__init__()
        self.view_weight = nn.Parameter(torch.zeros(K, D, D))
        self.gate_weight = nn.Parameter(torch.zeros(D, D))


class ActionDecoder(nn.Module):
    def __init__(self):
        super().__init__()
        self.lstm = nn.LSTMCell(2 * D + NA + NO, D)
        self.out = nn.Linear(D, NA + 1)


class MaskDecoder(nn.Module):
    def __init__(self):
        super().__init__()
        self.query = nn.Linear(D, D)
        self.key = nn.Linear(D, D)
        self.value = nn.Linear(D, D)
        self.fc = nn.Linear(D, D)
        self.bilinear = nn.Parameter(torch.zeros(D + NA + NO, D))


class ReferencePolicy(nn.Module):
    def __init__(self, vocab_size):
        super().__init__()
        self.emb_word = nn.Embedding(vocab_size, E)
        self.enc_goal = nn.LSTM(E, D, num_layers=2)
        self.enc_instr = nn.LSTM(E, D, num_layers=2)
        self.vis_proj = nn.Linear(F, D)
        self.idec = InstructionDecoder()
        self.hatt = HierarchicalAttention()
        self.adec = ActionDecoder()
        self.mdec = MaskDecoder()

    # --- SPEC section 4, one piece per function -----------------------------------------------

    def encode(self, lstm, ids):
        """Last-layer hidden state after the last token (no padding)."""
        x = self.emb_word(torch.tensor(ids, dtype=torch.long)).unsqueeze(1)  # T x 1 x E
        _, (h, _) = lstm(x)
        return h[-1, 0]

    def project(self, features):
        """v_n = ReLU(vis_proj(f_n)) for the n valid rows (n x F -> n x d)."""
        return torch.relu(self.vis_proj(features))

    def instruction_step(self, state, reset, s):
        """One instruction-decoder step; state = (h_a, c_a, h_o, c_o, prev_a, prev_o)."""
        idec = self.idec
        if reset:
            h_a = h_o = s
            c_a = c_o = torch.zeros(D)
            x_a = x_o = torch.zeros(D)
        else:
            h_a, c_a, h_o, c_o, prev_a, prev_o = state
            x_a = idec.emb_action.weight[prev_a]
            x_o = idec.emb_object.weight[prev_o]
        h_a, c_a = idec.lstm_action(x_a[None], (h_a[None], c_a[None]))
        h_o, c_o = idec.lstm_object(x_o[None], (h_o[None], c_o[None]))
        h_a, c_a, h_o, c_o = h_a[0], c_a[0], h_o[0], c_o[0]
        p_ia = torch.softmax(idec.out_action(h_a), 0)
        p_io = torch.softmax(idec.out_object(h_o), 0)
        state = (h_a, c_a, h_o, c_o, int(torch.argmax(p_ia)), int(torch.argmax(p_io)))
        return state, p_ia, p_io

    def attend(self, views, s):
        """Hierarchical attention. views: K (v n x d, scores n) -> (v_t, gates K, per-view v^k)."""
        vk = []
        for k, (v, rho) in enumerate(views):
            if v.shape[0] == 0:
                vk.append(torch.zeros(D))
                continue
            alpha = torch.softmax(v @ (self.hatt.view_weight[k] @ s), 0)
            vk.append(((alpha * rho)[:, None] * v).sum(0))
        vk = torch.stack(vk)  # K x d
        gates = torch.sigmoid(vk @ (self.hatt.gate_weight @ s))
        return (gates[:, None] * vk).sum(0), gates

    def mask_scores(self, x, s, q_a, q_o):
        """p^m over the valid center detections x (n x d, n >= 1)."""
        m = self.mdec
        q, kx, vx = m.query(x), m.key(x), m.value(x)
        a = torch.softmax(q @ kx.t() / math.sqrt(D), 1) @ vx
        x_hat = torch.relu(m.fc(a)) + x
        g = torch.cat([s, q_a, q_o])
        return torch.sigmoid((x_hat @ m.bilinear.t()) @ g)


def action_kinds():
    """Kind name per action index (COMPLETE last)."""
    return [kind for _, kind in load_actions()]


class ReferenceEpisode:
    """SPEC section 4's episode loop, one robot step at a time:
        ep = ReferenceEpisode(model, vocab, goal, instructions)   # encodes the language
        records, done = ep.step(frame)                            # one robot action or done
    frame: K views, each a dict with 'features' (n x F), 'scores' (n) (and 'labels', 'boxes'),
    0 <= n <= N, numpy or torch."""

    @torch.no_grad()
    def __init__(self, model, vocab, goal, instructions, on_start=None):
        model.eval()
        self.model = model
        self.kinds = action_kinds()
        self.names = [name for name, _ in load_actions()]
        goal_ids, instr_ids, self.unknown = encode_episode(vocab, goal, instructions)
        h_g = model.encode(model.enc_goal, goal_ids)
        self.s_all = [model.encode(model.enc_instr, ids) for ids in instr_ids]
        if on_start is not None:
            on_start(h_g, self.s_all)
        self.h_a, self.c_a = h_g, torch.zeros(D)  # action decoder: never reset
        self.idec_state, self.reset, self.m, self.t = None, True, 0, 0
        self.frame_index, self.done = 0, False

    @torch.no_grad()
    def step(self, frame):
        """Policy timesteps on one frame's detections until a robot action or done:
        (records, done)."""
        assert not self.done, "the episode is done"
        model, kinds = self.model, self.kinds
        views = []
        for k in range(K):
            det = frame[k]
            feats = torch.as_tensor(det["features"], dtype=torch.float32).reshape(-1, F)
            n = feats.shape[0]
            assert n <= N, f"frame {self.frame_index} view {k}: {n} detections, at most {N}"
            rho = torch.as_tensor(det["scores"], dtype=torch.float32).reshape(n)
            views.append((model.project(feats), rho))
        records = []
        while True:  # COMPLETE reruns on the same detections
            s = self.s_all[self.m]
            self.idec_state, p_ia, p_io = model.instruction_step(self.idec_state, self.reset, s)
            self.reset = False
            if kinds[self.idec_state[4]] == "manip":
                q_a, q_o = p_ia, p_io
            else:
                q_a, q_o = model.idec.p_nav_action, model.idec.p_nav_object
            v_t, gates = model.attend(views, s)
            x = torch.cat([v_t, s, q_a, q_o])
            h_a, c_a = model.adec.lstm(x[None], (self.h_a[None], self.c_a[None]))
            self.h_a, self.c_a = h_a[0], c_a[0]
            p_a = torch.softmax(model.adec.out(self.h_a), 0)
            action = int(torch.argmax(p_a))
            rec = {"t": self.t, "frame": self.frame_index, "instr": self.m,
                   "action": self.names[action], "action_index": action,
                   "object": int(torch.argmax(p_io)),
                   "p_action": p_a.tolist(), "p_instr_action": p_ia.tolist(),
                   "p_instr_object": p_io.tolist(), "view_gate": gates.tolist(),
                   "mask_det": -1, "p_mask": []}
            if kinds[action] == "manip" and views[0][0].shape[0] > 0:
                p_m = model.mask_scores(views[0][0], s, q_a, q_o)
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


def run_episode(model, vocab, goal, instructions, frames, on_start=None):
    """Run SPEC section 4's loop over frames (one per robot action) until done or the frames
    run out. Returns (records, done, unknown): records are dicts of one policy timestep each."""
    ep = ReferenceEpisode(model, vocab, goal, instructions, on_start)
    return run_frames(ep, frames), ep.done, ep.unknown


def run_frames(ep, frames):
    """The records of episode `ep` (anything with step(frame) -> (records, done)) stepped over
    frames until done or the frames run out."""
    records = []
    for frame in frames:
        recs, done = ep.step(frame)
        records += recs
        if done:
            break
    return records


# ---------------------------------------------------------------------------------------------
# Synthetic checkpoint and vocabulary (fixtures and the demo model)

_DEMO_WORDS = """
<<pad>> <<seg>> <<goal>> <<stop>> <<unk>> . , ! ? ' - a an the to of in on at and then
is it its your you with from into onto up down left right turn go walk move head step
forward ahead back around across toward towards front behind next near by over under
top bottom side corner end edge middle far other same first second third two three
pick put place set take grab open close slice cut turn toggle switch off wash clean
rinse heat cool warm chill throw drop remove carry bring hold look face find
apple bread butterknife knife lettuce potato tomato egg mug cup bowl plate pan pot
kettle spatula spoon fork ladle soapbar soap bottle towel cloth vase watch keychain
creditcard pen pencil book laptop pillow remotecontrol remote box newspaper statue
cellphone phone alarmclock clock candle tissuebox sponge spraybottle dishsponge
cabinet counter countertop table diningtable coffeetable sidetable desk drawer shelf
fridge refrigerator microwave oven stove stoveburner burner sink sinkbasin bathtub
toilet garbagecan trash can bed sofa couch armchair chair dresser nightstand safe
lamp floorlamp desklamp light television tv tvstand window door room kitchen
white black red small large big wooden glass metal
""".split()


def demo_vocab():
    """A small ALFRED-like vocabulary: index 0 is <<pad>>; has <<goal>> and <<unk>>."""
    words = []
    for w in _DEMO_WORDS:
        if w not in words:
            words.append(w)
    return words


# Scales of the synthetic checkpoint: large enough that the decoders are decisive and that the
# action decoder's choice follows the views and the instruction (so episodes mix navigation,
# manipulation and COMPLETE), small enough that no LSTM saturates.
_SCALES = {
    "emb_word.weight": 0.5,
    "enc_goal.weight_ih_l0": 3.0 / math.sqrt(D),
    "enc_instr.weight_ih_l0": 3.0 / math.sqrt(D),
    "enc_instr.weight_hh_l0": 2.0 / math.sqrt(D),
    "enc_instr.weight_ih_l1": 2.5 / math.sqrt(D),
    "enc_instr.weight_hh_l1": 2.0 / math.sqrt(D),
    "idec.lstm_action.weight_hh": 2.5 / math.sqrt(D),
    "idec.lstm_object.weight_hh": 2.5 / math.sqrt(D),
    "vis_proj.weight": 1.0 / math.sqrt(F),
    "idec.out_action.weight": 12.0 / math.sqrt(D),
    "idec.out_object.weight": 30.0 / math.sqrt(D),
    "idec.emb_action.weight": 1.0,
    "idec.emb_object.weight": 1.0,
    "hatt.view_weight": 8.0 / math.sqrt(D),
    "hatt.gate_weight": 4.0 / math.sqrt(D),
    "adec.out.weight": 14.0 / math.sqrt(D),
    "adec.lstm.weight_ih": 3.0 / math.sqrt(D),
    "adec.lstm.weight_hh": 0.5 / math.sqrt(D),
    "mdec.bilinear": 3.0 / math.sqrt(D),
}
# Bias of the COMPLETE logit (adec.out.bias[12]): sets how often an instruction ends.
_COMPLETE_BIAS = 1.0


def make_policy_checkpoint(seed, vocab):
    """A seeded synthetic policy state_dict (OrderedDict of float32 tensors) for vocab
    (a list of words), with exactly the SPEC section 3 names and shapes."""
    gen = torch.Generator().manual_seed(int(seed))
    out = OrderedDict()
    for key, shape in policy_shapes(len(vocab)).items():
        if key in _SCALES:
            scale = _SCALES[key]
        elif "lstm" in key or key.startswith("enc_") or len(shape) == 1:
            scale = 1.0 / math.sqrt(D)  # torch's LSTM init; biases alike
        else:
            scale = 1.0 / math.sqrt(shape[-1])  # torch's Linear init
        t = (torch.rand(shape, generator=gen, dtype=torch.float32) * 2 - 1) * scale
        out[key] = t.contiguous()
    # p_nav_* are probability-like vectors in a trained model.
    for key in ("idec.p_nav_action", "idec.p_nav_object"):
        out[key] = torch.softmax(out[key] * 20, 0)
    out["adec.lstm.weight_ih"][:, :D] *= 3.0  # the fused view v_t drives the action decoder
    out["adec.out.bias"][COMPLETE] += _COMPLETE_BIAS
    return out


def make_reference_policy(seed, vocab):
    model = ReferencePolicy(len(vocab))
    model.load_state_dict(make_policy_checkpoint(seed, vocab))
    return model.eval()
