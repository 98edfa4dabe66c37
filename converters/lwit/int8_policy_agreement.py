"""Agreement of the int8 policy (lwit.int8_policy, the runtime's int8 reference) with the fp32
reference policy on bring-your-own-detection episodes (SPEC section 8):

    python3 -m lwit.int8_policy_agreement INT8.lwt POLICY.pth EPISODE_DIR...

INT8.lwt is an int8 file (lwit-convert --quantize int8) and POLICY.pth the checkpoint it was
converted from. Both policies run each episode's frames; timesteps are compared while both
runs are at the same frame and instruction (after a run takes another COMPLETE decision
the episodes differ and the rest is not compared; counted). Prints, over the compared
timesteps where fp32's top-two p_action margin is >= 0.1, the share where int8 takes the
same action, and the mean total variation 0.5 sum |p_int8 - p_fp32| of p_action over all
compared timesteps (with its median and maximum)."""
import json
import sys
from pathlib import Path

import numpy as np
import torch

from . import checkpoints, lwt_format
from . import int8_policy as ip
from . import reference_policy as rp
from .sizes import VIEW_NAMES

MARGIN = 0.1


def read_byo_episode(directory):
    """(goal, instructions, frames) of an episode whose frames give "detections" (SPEC
    section 6); frames: K views of {"features", "scores"}."""
    d = Path(directory)
    doc = json.loads((d / "episode.json").read_text())
    frames = []
    for i, f in enumerate(doc["frames"]):
        if "detections" not in f:
            raise ValueError(f"{d}: frame {i} has no bring-your-own detections")
        frames.append([{"features": np.load(d / f"{f['detections'][v]}.features.npy"),
                        "scores": np.load(d / f"{f['detections'][v]}.scores.npy")} for v in VIEW_NAMES])
    return doc["goal"], doc["instructions"], frames


def compare(fp32_records, int8_records):
    """[(margin, same action, total variation)] of the aligned timesteps, and whether the
    runs diverged."""
    out = []
    for a, b in zip(fp32_records, int8_records):
        if (a["frame"], a["instr"]) != (b["frame"], b["instr"]):
            return out, True
        p, q = np.asarray(a["p_action"]), np.asarray(b["p_action"])
        top = np.sort(p)[::-1]
        out.append((top[0] - top[1], a["action_index"] == b["action_index"], 0.5 * np.abs(p - q).sum()))
    return out, len(fp32_records) != len(int8_records)


def main(argv):
    if len(argv) < 4:
        sys.stderr.write(f"usage: {argv[0]} INT8.lwt POLICY.pth EPISODE_DIR...\n")
        return 2
    _, tensors, _ = lwt_format.read_lwt(argv[1])
    vocab = lwt_format.read_string_list(tensors, "vocab")
    sd, _ = checkpoints.load(argv[2])
    fp32 = rp.ReferencePolicy(len(vocab))
    fp32.load_state_dict(sd)
    fp32.eval()
    int8 = ip.Int8Policy(tensors, vocab)
    rows, diverged = [], 0
    for d in argv[3:]:
        goal, instructions, frames = read_byo_episode(d)
        ref, _, _ = rp.run_episode(fp32, rp.Vocabulary(vocab), goal, instructions, frames)
        got, _, _ = ip.run_episode(int8, goal, instructions, frames)
        r, div = compare(ref, got)
        rows += r
        diverged += div
        print(f"{d}: {len(r)} of {len(ref)} timesteps compared" + (" (then diverged)" if div else ""))
    margins = np.array([r[0] for r in rows])
    same = np.array([r[1] for r in rows])
    tv = np.array([r[2] for r in rows])
    sel = margins >= MARGIN
    print(f"timesteps compared: {len(rows)} ({diverged} episodes diverged); with fp32 margin >= {MARGIN}: "
          f"{sel.sum()}, int8 takes the same action at {same[sel].sum()} ({100 * same[sel].mean():.1f} %)")
    print(f"all compared timesteps: same action {100 * same.mean():.1f} %; total variation of p_action: "
          f"mean {tv.mean():.4f}, median {np.median(tv):.4f}, max {tv.max():.4f}")
    return 0


if __name__ == "__main__":
    torch.set_num_threads(1)
    sys.exit(main(sys.argv))
