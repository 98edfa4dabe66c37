#!/usr/bin/env python3
"""The Python module (`import lwit`) against lwit-run on the same episodes and weights.

    check_python_agent.py byo    LWIT_RUN POLICY_FIXTURE_DIR WORK_DIR
    check_python_agent.py frames RUNS_DIR MODEL.lwt [--frames N]

byo: every "bring your own perception" episode of the policy fixtures (their .npy detections,
through Agent.step_detections), and one of them with seeded center-view mask probabilities.
frames: the example episodes (examples/episodes) cut to their first N frames (default 2),
through Agent.step, with the frames handed over in four layouts: a list of C-contiguous
arrays, one (5, 300, 300, 3) array, crops of larger images (these three read in place), and
BGR views with negative strides (format "BGR8", packed by the module first). Their lwit-run
outputs are RUNS_DIR, tests/agent/lwit_run_episodes.py's (ctest's setup test lwit_run_frames,
whose outputs tests/agent/check_pipeline.py checks against torchvision).

Both compare lwit-run --threads 2 with lwit.Agent(model, threads=2) and require the same results,
exactly: per policy timestep t, frame, instr, action, mask_det and every probability vector of
trace.jsonl (printed with 9 significant digits: float32 round-trips); the step's action and
done; for a manipulation the object, score and box (lwit-run's stdout line and trace) and the
mask (lwit-run's mask PNG, pixel for pixel); in frames mode every view's detections
(detections.jsonl). byo also checks begin_episode's unknown-word count against the fixture's
summary. Both check the module's errors on bad input.
"""
import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

import lwit

SOURCE = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(SOURCE / "tests" / "agent"))
from lwit_run_episodes import read_runs  # noqa: E402

THREADS = 2
TRACE_EXACT = ["t", "instr", "action", "mask_det"]
TRACE_FLOATS = ["p_action", "p_instr_action", "p_instr_object", "view_gate", "p_mask"]


def read_jsonl(path):
    return [json.loads(line) for line in Path(path).read_text().splitlines()]


def read_png(path):
    from torchvision.io import read_image
    return read_image(str(path)).permute(1, 2, 0).contiguous().numpy()


def run_lwit_run(lwit_run, model, episode, out):
    if out.exists():
        shutil.rmtree(out)
    cmd = [str(lwit_run), "--model", str(model), "--episode", str(episode), "--out", str(out),
           "--threads", str(THREADS)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=1200)
    if p.returncode != 0:
        raise SystemExit(f"FAIL {' '.join(cmd)}: exit {p.returncode}: {p.stderr.strip()}")


class Checker:
    def __init__(self, name):
        self.name, self.errors = name, []

    def expect(self, ok, what):
        if not ok:
            self.errors.append(what)

    def report(self, summary):
        print(f"{'ok' if not self.errors else 'FAIL'} {self.name}: {summary}")
        for e in self.errors[:20]:
            print(f"  {e}")
        return not self.errors


def same_floats(got, want):
    return np.array_equal(np.asarray(got, np.float32), np.asarray(want, np.float32))


def compare_step(c, agent, frame, result, trace, out_dir):
    """One Agent step against its records in lwit-run's trace (consumed from `trace`)."""
    n = len(result.timesteps)
    records, trace[:] = trace[:n], trace[n:]
    c.expect(len(records) == n, f"frame {frame}: {n} timesteps, lwit-run has {len(records)}")
    for ts, rec in zip(result.timesteps, records):
        c.expect(rec["frame"] == frame, f"t={ts.t}: lwit-run's record is of frame {rec['frame']}")
        for f in TRACE_EXACT:
            c.expect(getattr(ts, f) == rec[f], f"t={ts.t}: {f} = {getattr(ts, f)!r}, lwit-run {rec[f]!r}")
        for f in TRACE_FLOATS:
            c.expect(same_floats(getattr(ts, f), rec[f]), f"t={ts.t}: {f} differs from lwit-run")
    if not records:
        return 0
    last = records[-1]
    c.expect(result.done == (last["action"] == "COMPLETE"), f"frame {frame}: done = {result.done}")
    if not result.done:
        c.expect(result.action == last["action"], f"frame {frame}: action {result.action!r}, "
                 f"lwit-run {last['action']!r}")
        c.expect(same_floats(result.p_action, last["p_action"]), f"frame {frame}: p_action differs")
    # A manipulation's object and mask: lwit-run writes the mask PNG exactly when it has one.
    if result.object is not None:
        c.expect(result.detection == last["mask_det"], f"frame {frame}: detection {result.detection}, "
                 f"lwit-run's mask_det {last['mask_det']}")
        center = result.detections[0]
        c.expect(same_floats(result.box, center["boxes"][result.detection])
                 and np.float32(result.score) == center["scores"][result.detection],
                 f"frame {frame}: box/score are not those of center detection {result.detection}")
        c.expect(agent.class_names[result.label] == result.object, f"frame {frame}: object name")
    png = last.get("mask_png")
    c.expect((png is None) == (result.mask is None), f"frame {frame}: mask {result.mask is not None}, "
             f"lwit-run's mask_png {png!r}")
    if png is not None and result.mask is not None:
        want = read_png(out_dir / png)[:, :, 0] > 127
        c.expect(result.mask.dtype == np.bool_ and result.mask.shape == (lwit.H, lwit.W),
                 f"frame {frame}: mask is {result.mask.dtype} {result.mask.shape}")
        c.expect(np.array_equal(result.mask, want), f"frame {frame}: mask differs from {png} in "
                 f"{int(np.sum(result.mask != want))} pixels")
        return 1
    return 0


def compare_detections(c, frame, result, lines):
    for k, view in enumerate(lwit.VIEWS):
        line = next((d for d in lines if d["frame"] == frame and d["view"] == view), None)
        if line is None:
            c.errors.append(f"frame {frame} {view}: not in detections.jsonl")
            continue
        got, want = result.detections[k], line["detections"]
        c.expect(got["labels"].tolist() == [d["label"] for d in want]
                 and same_floats(got["boxes"], np.asarray([d["box"] for d in want]).reshape(-1, 4))
                 and same_floats(got["scores"], [d["score"] for d in want]),
                 f"frame {frame} {view}: detections differ from detections.jsonl")


def run_episode(c, agent, spec, trace, detections, out_dir, step):
    """step(frame_index, frame_spec) -> StepResult, for each frame until done."""
    masks = steps = 0
    for i, f in enumerate(spec["frames"]):
        r = step(i, f)
        steps += 1
        masks += compare_step(c, agent, i, r, trace, out_dir)
        if detections is not None:
            compare_detections(c, i, r, detections)
        if r.done:
            break
    c.expect(not trace, f"lwit-run has {len(trace)} more timesteps")
    return steps, masks


def byo_views(episode, f):
    views = []
    for view in lwit.VIEWS:
        prefix = episode / f["detections"][view]
        views.append({part: np.load(f"{prefix}.{part}.npy")
                      for part in ("features", "boxes", "scores", "labels")})
    masks_file = episode / f"{f['detections']['center']}.masks.npy"
    return views, (np.load(masks_file) if masks_file.exists() else None)


def with_seeded_masks(episode, dst, frames=6):
    """A copy of the episode's first frames with smooth random center-view mask probabilities."""
    if dst.exists():
        shutil.rmtree(dst)
    spec = json.loads((episode / "episode.json").read_text())
    spec["frames"] = spec["frames"][:frames]
    rng = np.random.default_rng(5)
    for f in spec["frames"]:
        for view, prefix in f["detections"].items():
            (dst / prefix).parent.mkdir(parents=True, exist_ok=True)
            for part in ("features", "scores", "labels", "boxes"):
                shutil.copy(episode / f"{prefix}.{part}.npy", dst / f"{prefix}.{part}.npy")
            if view == "center":
                n = np.load(episode / f"{prefix}.scores.npy").shape[0]
                low = rng.random((n, 10, 10), dtype=np.float32)
                np.save(dst / f"{prefix}.masks.npy", np.repeat(np.repeat(low, 30, axis=1), 30, axis=2))
    (dst / "episode.json").write_text(json.dumps(spec))
    return dst


def check_episodes(runs, model, mode):
    """Each episode folder, with lwit-run's outputs on it, through the module (runs: [(episode
    dir, lwit-run's output dir)]; mode "byo": their .npy detections, Agent.step_detections;
    "frames": their images, Agent.step)."""
    ok, total_masks = True, 0
    with lwit.Agent(model, threads=THREADS) as agent:
        if mode == "frames" and not agent.has_detector:
            raise SystemExit(f"{model}: no detector in this weight file")
        for e, (episode, out) in enumerate(runs):
            c = Checker(f"{mode} {episode.name}")
            spec = json.loads((episode / "episode.json").read_text())
            trace, detections = read_jsonl(out / "trace.jsonl"), read_jsonl(out / "detections.jsonl")
            unknown = agent.begin_episode(spec["goal"], spec["instructions"])
            c.expect(all(isinstance(w, str) and w for w in unknown), f"unknown words {unknown!r}")
            summary = episode / "summary.json"
            if summary.exists():
                want = json.loads(summary.read_text())["unknown_words"]
                c.expect(len(unknown) == want, f"begin_episode: {unknown!r}, the fixture has {want} unknown")

            def step(i, f, episode=episode, e=e):
                if mode == "byo":
                    return agent.step_detections(*byo_views(episode, f))
                images = [read_png(episode / f[v]) for v in lwit.VIEWS]
                frames, fmt = frames_in_layout(images, (e + i) % 4)  # every layout is used
                return agent.step(frames, fmt)

            steps, masks = run_episode(c, agent, spec, trace, detections if mode == "frames" else None,
                                       out, step)
            total_masks += masks
            ok = c.report(f"{steps} steps, {masks} masks identical to lwit-run"
                          + (", detections too" if mode == "frames" else "")) and ok
        ok = check_errors(agent, byo=mode == "byo") and ok
    if total_masks == 0:
        print(f"FAIL {mode}: no mask compared: the check covers nothing")
        ok = False
    return ok


def check_byo(lwit_run, fixtures, work):
    episodes = sorted(p for p in (fixtures / "episodes").iterdir() if (p / "episode.json").exists())
    if not episodes:
        raise SystemExit(f"no episodes under {fixtures / 'episodes'}")
    episodes.append(with_seeded_masks(fixtures / "episodes" / "mixed", work / "mixed_masks"))
    model = fixtures / "policy.lwt"
    runs = []
    for episode in episodes:
        out = work / f"{episode.name}_out"
        run_lwit_run(lwit_run, model, episode, out)
        runs.append((episode, out))
    return check_episodes(runs, model, "byo")


def frames_in_layout(images, layout):
    """The five frames as the caller may hold them, and their format."""
    if layout == 0:
        return images, "RGB8"                      # C-contiguous arrays: read in place
    if layout == 1:
        return np.stack(images), "RGB8"            # one (5, H, W, 3) array
    if layout == 2:                                # crops of larger images: read in place
        padded = np.zeros((lwit.K, lwit.H + 7, lwit.W + 13, 3), np.uint8)
        padded[:, 3:3 + lwit.H, 5:5 + lwit.W] = np.stack(images)
        return [padded[k, 3:3 + lwit.H, 5:5 + lwit.W] for k in range(lwit.K)], "RGB8"
    return [im[:, :, ::-1] for im in images], "BGR8"  # BGR views (negative strides): packed


def check_frames(runs_dir, model, frames):
    names = sorted(p.name for p in (SOURCE / "examples" / "episodes").iterdir()
                   if (p / "episode.json").exists())
    runs = read_runs(runs_dir, model, frames, THREADS)
    missing = [n for n in names if n not in runs]
    if missing:
        raise SystemExit(f"FAIL {runs_dir}: no lwit-run outputs of {missing}")
    return check_episodes([(runs[n][0], runs[n][2]) for n in names], model, "frames")


def expect_error(c, kind, text, call):
    try:
        call()
    except kind as e:
        c.expect(text in str(e), f"{kind.__name__} {str(e)!r} does not say {text!r}")
        return
    except Exception as e:  # noqa: BLE001 (any other exception is the failure reported)
        c.errors.append(f"{type(e).__name__} {e!r}, {kind.__name__} expected ({text})")
        return
    c.errors.append(f"no {kind.__name__} ({text})")


def check_errors(agent, byo):
    c = Checker("errors")
    frame = np.zeros((lwit.H, lwit.W, 3), np.uint8)
    agent.begin_episode("put a mug in the sink", ["go to the sink"])
    expect_error(c, ValueError, "5 views expected", lambda: agent.step([frame] * 4))
    expect_error(c, ValueError, "expected uint8", lambda: agent.step([frame.astype(np.float32)] * 5))
    expect_error(c, ValueError, "300x300", lambda: agent.step([np.zeros((240, 320, 3), np.uint8)] * 5))
    expect_error(c, TypeError, "numpy array expected", lambda: agent.step([[0]] * 5))
    view = {"features": np.zeros((1, lwit.F), np.float32), "boxes": np.zeros((1, 4), np.float32),
            "scores": np.ones(1, np.float32), "labels": np.array([999])}
    expect_error(c, ValueError, "outside 1..", lambda: agent.step_detections([view] * 5))
    if byo:
        expect_error(c, ValueError, "detector", lambda: agent.step([frame] * 5))
    expect_error(c, OSError, "no_such.lwt", lambda: lwit.Agent("/nonexistent/no_such.lwt"))
    expect_error(c, ValueError, "threads", lambda: lwit.Agent("/nonexistent/no_such.lwt", threads=-1))
    fresh = lwit.Agent(agent.model_path, threads=1)
    good = dict(view, labels=np.array([1]))
    expect_error(c, RuntimeError, "", lambda: fresh.step_detections([good] * 5))  # no episode
    fresh.close()
    closed = fresh
    expect_error(c, RuntimeError, "closed", lambda: closed.begin_episode("a", ["b"]))
    return c.report("bad frames, detections, paths and a closed agent raise one-line errors")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=["byo", "frames"])
    ap.add_argument("lwit_run", type=Path, help="byo: lwit-run; frames: lwit_run_episodes.py's RUNS_DIR")
    ap.add_argument("model", type=Path, help="byo: the policy fixture folder; frames: a .lwt")
    ap.add_argument("work", type=Path, nargs="?", help="byo: a work folder")
    ap.add_argument("--frames", type=int, default=2)
    a = ap.parse_args()
    if a.mode == "byo":
        if a.work is None:
            ap.error("byo needs WORK_DIR")
        a.work.mkdir(parents=True, exist_ok=True)
        ok = check_byo(a.lwit_run, a.model, a.work)
    else:
        ok = check_frames(a.lwit_run, a.model, a.frames)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
