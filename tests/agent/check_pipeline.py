#!/usr/bin/env python3
"""The whole pipeline: lwit-run on example episodes (frames -> C++ detector -> C++ policy)
vs torchvision's Mask R-CNN + the PyTorch reference policy run on the same frames.

    check_pipeline.py RUNS_DIR MODEL_FIXTURE_DIR [--episodes A,B] [--frames N] [--threads T]

MODEL_FIXTURE_DIR: converters/lwit/fixtures/model.py's output (detector.pth, policy.pth,
vocab.txt and model.lwt = lwit-convert of those two). RUNS_DIR: lwit_run_episodes.py's output
(lwit-run --threads T with that model.lwt on the example episodes cut to their first N frames;
the torchvision reference costs seconds per view), ctest's setup test lwit_run_frames, whose
outputs python/tests/check_python_agent.py frames reads too. Each episode is checked:
- detections.jsonl: per frame and view the same number of detections as torchvision, each
  matched to one of torchvision's candidates (after NMS, before the top-N cut) by label and
  box IoU >= 0.99 (SPEC section 7), scores within 1e-3. Matching is not by position: near-tied
  scores may swap places, and at the cut a candidate tied with torchvision's N-th may be kept
  instead of it (allowed only when the two scores are within 1e-4);
- trace.jsonl vs the reference policy run on the SAME detections (SPEC section 7: "policy
  probabilities ... on the same detections"): torchvision's candidates that lwit kept, in
  lwit's order, with torchvision's features. The same timesteps, instruction indices, actions
  and selected center detection (mask_det); probabilities within 1e-3 absolute (the features
  differ by the detector's rounding, so 1e-3, not the policy-only 1e-4);
- per manipulation: the mask PNG agrees with torchvision's mask of that detection (> 0.5)
  with IoU >= 0.98 (the detector test's bound: the 28x28 map pasted into a box that differs
  by rounding), and the overlay PNG exists and is RGB 300x300.
"""
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

SOURCE = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(SOURCE / "converters"))
from lwit import reference_policy as rp  # noqa: E402
from lwit import sizes  # noqa: E402
from lwit.detector import build_detector  # noqa: E402
from lwit.fixtures.detector_reference import Recorder, run_view  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from lwit_run_episodes import read_runs  # noqa: E402

TOL_P = 1e-3
TOL_SCORE = 1e-3
MIN_IOU = 0.99
MIN_MASK_IOU = 0.98
VIEWS = sizes.VIEW_NAMES


def read_png(path):
    from torchvision.io import read_image
    return read_image(str(path)).permute(1, 2, 0).contiguous().numpy()


def iou(a, b):
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 1.0


def candidates(detector, o):
    """torchvision's detections before the top-N cut: postprocess_detections (as in
    fixtures/detector_reference.postprocess_with_source) without keep[:N]."""
    import torch.nn.functional as F
    from torchvision.ops import boxes as box_ops
    rh = detector.roi_heads
    proposals = o["rpn"][0][0]
    class_logits, box_regression = o["box_predictor"]
    boxes = rh.box_coder.decode(box_regression, [proposals])
    scores = F.softmax(class_logits, -1)
    boxes = box_ops.clip_boxes_to_image(boxes, (sizes.H, sizes.W))
    labels = torch.arange(class_logits.shape[-1]).view(1, -1).expand_as(scores)
    source = torch.arange(scores.shape[0]).view(-1, 1).expand_as(scores)
    boxes, scores, labels, source = (boxes[:, 1:].reshape(-1, 4), scores[:, 1:].reshape(-1),
                                     labels[:, 1:].reshape(-1), source[:, 1:].reshape(-1))
    inds = torch.where(scores > rh.score_thresh)[0]
    boxes, scores, labels, source = boxes[inds], scores[inds], labels[inds], source[inds]
    keep = box_ops.remove_small_boxes(boxes, min_size=1e-2)
    boxes, scores, labels, source = boxes[keep], scores[keep], labels[keep], source[keep]
    keep = box_ops.batched_nms(boxes, scores, labels, rh.nms_thresh)
    return {"boxes": boxes[keep].numpy(), "scores": scores[keep].numpy(),
            "labels": labels[keep].numpy(), "features": o["box_head"][source[keep]].numpy()}


def match(got, cand):
    """m[j] = the candidate lwit's detection j is (same label, best box IoU >= MIN_IOU, each
    used once), or -1."""
    taken, out = set(), []
    for g in got:
        best, best_iou = -1, MIN_IOU
        for i in range(len(cand["labels"])):
            if i in taken or int(cand["labels"][i]) != g["label"]:
                continue
            u = iou(g["box"], cand["boxes"][i].tolist())
            if u >= best_iou:
                best, best_iou = i, u
        if best >= 0:
            taken.add(best)
        out.append(best)
    return out


def check_detections(name, episode_dir, spec, out, detector, rec, errors, worst):
    """Runs torchvision on every view used, checks detections.jsonl against it, and returns
    the reference policy's input (torchvision's candidates lwit kept, in lwit's order) and,
    per frame, torchvision's center masks by lwit's index (None where not available)."""
    dets = [json.loads(l) for l in (out / "detections.jsonl").read_text().splitlines()]
    by_view = {(d["frame"], d["view"]): d["detections"] for d in dets}
    frames_used = len(dets) // len(VIEWS)
    if len(dets) != frames_used * len(VIEWS) or frames_used == 0:
        errors.append(f"{name}: detections.jsonl has {len(dets)} lines")
    policy_frames, center_masks = [], []
    for fi in range(frames_used):
        views = []
        for v in VIEWS:
            where = f"{name} frame {fi} {v}"
            img = read_png(episode_dir / spec["frames"][fi][v])
            tv, o, _ = run_view(detector, rec, img)
            cand = candidates(detector, o)
            n_tv = len(tv["labels"])
            assert np.array_equal(cand["labels"][:n_tv], tv["labels"].numpy()), "candidates != torchvision"
            got = by_view.get((fi, v), [])
            if len(got) != n_tv:
                errors.append(f"{where}: {len(got)} detections, torchvision {n_tv}")
            m = match(got, cand)
            cut = float(tv["scores"][-1]) if n_tv else 0.0
            for j, (g, i) in enumerate(zip(got, m)):
                if i < 0:
                    errors.append(f"{where}: detection {j} (label {g['label']}, box {g['box']}) matches "
                                  f"no torchvision candidate by label and IoU >= {MIN_IOU}")
                    continue
                if i >= n_tv:
                    worst["at_cut"] += 1
                    if abs(float(cand["scores"][i]) - cut) > 1e-4:
                        errors.append(f"{where}: detection {j} is torchvision's candidate {i} (score "
                                      f"{cand['scores'][i]:.6f}), beyond its top {n_tv} (cut {cut:.6f})")
                worst["swapped"] += i != j
                worst["iou"] = min(worst["iou"], iou(g["box"], cand["boxes"][i].tolist()))
                ds = abs(g["score"] - float(cand["scores"][i]))
                worst["score"] = max(worst["score"], ds)
                if ds > TOL_SCORE:
                    errors.append(f"{where}: detection {j}: score differs by {ds:.2e}")
            keep = [i for i in m if i >= 0]
            views.append({k: cand[k][keep] for k in ("features", "scores", "labels", "boxes")})
            if v == "center":
                tv_masks = tv["masks"][:, 0].numpy()
                center_masks.append([tv_masks[i] if 0 <= i < n_tv else None for i in m])
        policy_frames.append(views)
    return policy_frames, center_masks


def compare_trace(name, out, records, center_masks, errors, worst):
    trace = [json.loads(l) for l in (out / "trace.jsonl").read_text().splitlines()]
    if len(trace) != len(records):
        errors.append(f"{name}: {len(trace)} timesteps, reference {len(records)}")
    pictures = 0
    for t, r in zip(trace, records):
        where = f"{name} t={r['t']}"
        for f in ("t", "frame", "instr", "action", "mask_det"):
            if t[f] != r[f]:
                errors.append(f"{where}: {f} = {t[f]!r}, reference {r[f]!r}")
        for f in ("p_action", "p_instr_action", "p_instr_object", "view_gate", "p_mask"):
            a, b = np.asarray(t[f], np.float64), np.asarray(r[f], np.float64)
            if a.shape != b.shape:
                errors.append(f"{where}: {f} has {a.size} values, reference {b.size}")
            elif a.size:
                dp = float(np.max(np.abs(a - b)))
                worst["p"] = max(worst["p"], dp)
                if dp > TOL_P:
                    errors.append(f"{where}: {f} differs by {dp:.2e} (> {TOL_P})")
        if r["mask_det"] >= 0 and r["action"] != "COMPLETE" and r["mask_det"] == t["mask_det"]:
            if not t["mask_png"]:
                errors.append(f"{where}: manipulation without mask_png")
                continue
            overlay = out / t["mask_png"].replace("_mask.png", "_overlay.png")
            if not overlay.exists() or read_png(overlay).shape != (sizes.H, sizes.W, 3):
                errors.append(f"{where}: overlay {overlay.name} missing or not 300x300 RGB")
            want = center_masks[r["frame"]][r["mask_det"]]
            if want is None:
                worst["mask_skipped"] += 1  # a candidate beyond torchvision's top N: no mask there
                continue
            got = read_png(out / t["mask_png"])[..., 0] > 127
            want = want > 0.5
            union = np.logical_or(got, want).sum()
            m_iou = np.logical_and(got, want).sum() / union if union else 1.0
            worst["mask_iou"] = min(worst["mask_iou"], m_iou)
            if m_iou < MIN_MASK_IOU:
                errors.append(f"{where}: mask IoU with torchvision's {m_iou:.4f} < {MIN_MASK_IOU}")
            pictures += 1
    return pictures, len(trace)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", type=Path)
    ap.add_argument("model_dir", type=Path)
    ap.add_argument("--episodes", default="heat_potato,look_at_book_in_light")
    ap.add_argument("--frames", type=int, default=2)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    runs = read_runs(args.runs, args.model_dir / "model.lwt", args.frames, args.threads)

    detector = build_detector()
    detector.load_state_dict(torch.load(args.model_dir / "detector.pth"))
    detector.eval()
    rec = Recorder(detector)
    words = (args.model_dir / "vocab.txt").read_text(encoding="utf-8").splitlines()
    sd = torch.load(args.model_dir / "policy.pth")
    for key in ("model", "state_dict"):  # a bare state_dict, or one wrapped (SPEC section 3)
        if key in sd and isinstance(sd[key], dict):
            sd = sd[key]
    policy = rp.ReferencePolicy(len(words))
    policy.load_state_dict(sd)
    policy.eval()
    vocab = rp.Vocabulary(words)

    errors, covered = [], {"manip_with_mask": 0, "timesteps": 0}
    for name in args.episodes.split(","):
        if name not in runs:
            errors.append(f"{name}: not among {args.runs}'s episodes")
            continue
        episode_dir, spec, out = runs[name]
        start = time.time()
        worst = {"p": 0.0, "score": 0.0, "iou": 1.0, "mask_iou": 1.0, "swapped": 0, "at_cut": 0,
                 "mask_skipped": 0}
        frames, center_masks = check_detections(name, episode_dir, spec, out, detector, rec, errors, worst)
        records, done, _ = rp.run_episode(policy, vocab, spec["goal"], spec["instructions"], frames)
        t_ref = time.time() - start
        pictures, steps = compare_trace(name, out, records, center_masks, errors, worst)
        covered["manip_with_mask"] += pictures
        covered["timesteps"] += steps
        print(f"{name}: {len(frames)} frames, {steps} timesteps, {pictures} masks compared; max |dp| "
              f"{worst['p']:.2e}, max |dscore| {worst['score']:.2e}, min box IoU {worst['iou']:.4f}, "
              f"{worst['swapped']} detections at other positions, {worst['at_cut']} exchanged at the "
              f"top-N cut, min mask IoU {worst['mask_iou']:.4f}; torch reference {t_ref:.1f} s")
        print("  lwit-run: " + "\n  lwit-run: ".join(out.with_suffix(".stdout").read_text().splitlines()))
    if covered["timesteps"] == 0:
        errors.append("no timestep was compared")
    for e in errors[:40]:
        print(f"FAIL {e}")
    if covered["manip_with_mask"] == 0:
        print("note: no manipulation with a mask in these frames (masks not compared)")
    print("ok" if not errors else f"FAIL: {len(errors)} differences")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
