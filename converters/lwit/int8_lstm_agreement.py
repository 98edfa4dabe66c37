"""Agreement of the integer LSTM cell (lwit.int8_lstm) with the fp32 torch cell on the policy
fixture's own inputs: the seeded fixture policy (fixtures_policy.POLICY_SEED) runs its
episodes in fp32, forward hooks record what each LSTM cell reads, and the cells are then
quantised from the ranges seen on one episode (calibration) and run on another.

    python3 -m lwit.int8_lstm_agreement

Prints, per cell, the relative L2 error |h_int8 - h_fp32| / |h_fp32| of h after 1 and after
20 steps (both cells run from the same start state over the same recorded inputs, each on
its own recurrence) and the median one-step error from the fp32 state."""
import sys

import numpy as np
import torch

from . import reference_policy as rp
from .fixtures_policy import EPISODES, MAX_FRAMES, POLICY_SEED, DetectionMaker
from .int8_lstm import Int8LstmCell

CALIBRATION, EVALUATION = "full", "mixed"  # "mixed" has 40 frames: 20 steps and more
CELLS = ("adec.lstm", "idec.lstm_action", "enc_instr.l0")


def layer_cell(lstm, layer):
    """Layer `layer` of a torch.nn.LSTM as an nn.LSTMCell (the same weights)."""
    cell = torch.nn.LSTMCell(lstm.input_size, lstm.hidden_size)
    with torch.no_grad():
        for name in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"):
            getattr(cell, name).copy_(getattr(lstm, f"{name}_l{layer}"))
    return cell.eval()


def record(model, episode, cells):
    """{cell name: [(x, h, c)]} of every call of the cells while the fp32 policy runs
    `episode` (its first detection seed, as fixtures_policy draws it). The encoder's layer 0
    is replayed from its recorded token embeddings."""
    calls = {name: [] for name in cells}
    hooks = []
    for name in ("adec.lstm", "idec.lstm_action"):
        if name not in cells:
            continue

        def pre(module, args, name=name):
            x, (h, c) = args
            calls[name].append((x[0].numpy().copy(), h[0].numpy().copy(), c[0].numpy().copy()))
        hooks.append(model.get_submodule(name).register_forward_pre_hook(pre))
    tokens = []
    hooks.append(model.enc_instr.register_forward_pre_hook(lambda m, args: tokens.append(args[0][:, 0].numpy().copy())))
    e = list(EPISODES).index(episode)
    spec = EPISODES[episode]
    frames = DetectionMaker(100 * e).frames(spec["counts"], 16 if spec["counts"] == "full" else MAX_FRAMES)
    try:
        rp.run_episode(model, rp.Vocabulary(rp.demo_vocab()), spec["goal"], spec["instructions"], frames)
    finally:
        for hk in hooks:
            hk.remove()
    enc = layer_cell(model.enc_instr, 0)
    zero = np.zeros(enc.hidden_size, np.float32)
    for xs in tokens if "enc_instr.l0" in cells else ():  # each instruction's tokens from a zero state, as nn.LSTM starts
        h, c = zero, zero
        for x in xs:
            calls["enc_instr.l0"].append((x, h, c))
            h, c = fp32_step(enc, x, h, c)
    return calls, {"adec.lstm": model.adec.lstm, "idec.lstm_action": model.idec.lstm_action,
                   "enc_instr.l0": enc}


def fp32_step(cell, x, h, c):
    with torch.no_grad():
        h2, c2 = cell(torch.as_tensor(x)[None], (torch.as_tensor(h)[None], torch.as_tensor(c)[None]))
    return h2[0].numpy(), c2[0].numpy()


def calibrate(cell, calls):
    """Int8LstmCell from min/max of x and h and max |c| over the recorded calls and their
    outputs."""
    xs = np.stack([x for x, _, _ in calls])
    outs = [fp32_step(cell, x, h, c) for x, h, c in calls]
    hs = np.concatenate([np.stack([h for _, h, _ in calls]), np.stack([h for h, _ in outs])])
    cs = np.concatenate([np.stack([c for _, _, c in calls]), np.stack([c for _, c in outs])])
    return Int8LstmCell.from_torch(cell, (xs.min(), xs.max()), (hs.min(), hs.max()), np.abs(cs).max())


def rel(a, b):
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-30))


def agreement(cell, q, calls, steps=20):
    """(error after 1 step, after `steps` steps, median one-step error, steps run): both
    cells from the first call's state over the recorded inputs of the first `steps` calls."""
    x0, h, c = calls[0]
    hq, cq = q.quantize_h(h), q.quantize_c(c)
    errors = []
    n = min(steps, len(calls))
    for x, _, _ in calls[:n]:
        h, c = fp32_step(cell, x, h, c)
        hq, cq = q.step(q.quantize_x(x), hq, cq)
        errors.append(rel(q.dequantize_h(hq), h))
    one_step = []
    for x, h, c in calls:
        want, _ = fp32_step(cell, x, h, c)
        got, _ = q.step(q.quantize_x(x), q.quantize_h(h), q.quantize_c(c))
        one_step.append(rel(q.dequantize_h(got), want))
    return errors[0], errors[-1], float(np.median(one_step)), n


def measure():
    """{cell: dict(after_1, after_20, one_step_median, steps, calls, cell_shift)}."""
    torch.manual_seed(0)
    model = rp.make_reference_policy(POLICY_SEED, rp.demo_vocab())
    cal, cells = record(model, CALIBRATION, CELLS)
    ev, _ = record(model, EVALUATION, CELLS)
    out = {}
    for name in CELLS:
        q = calibrate(cells[name], cal[name])
        a1, an, med, n = agreement(cells[name], q, ev[name])
        out[name] = dict(after_1=a1, after_20=an, one_step_median=med, steps=n, calls=len(ev[name]),
                         cell_shift=q.cell_shift, input=q.input, hidden=q.hidden)
    return out


def main():
    for name, r in measure().items():
        print(f"{name} (I={r['input']}, H={r['hidden']}, cell_shift={r['cell_shift']}): relative L2 error "
              f"of h after 1 step {r['after_1']:.4f}, after {r['steps']} steps {r['after_20']:.4f}; "
              f"median one-step error over {r['calls']} calls {r['one_step_median']:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
