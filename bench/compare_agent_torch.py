"""Side-by-side timing of one full agent step, lwit vs PyTorch, on the same frame, weights
and thread count, in one run:

    env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE \\
      python3 bench/compare_agent_torch.py [--build BUILD_DIR] [--threads 1 2] [--runs 5] \\
        [--episode heat_potato] [--frame 3]

One step = the detector over the K = 5 views, the policy (COMPLETE loop included) and the
selected center object's mask, at the start of an episode (the episode's language encoding
is not timed, on either side).
Ours: bench_agent (BM_AgentStep: the agent as lwit-run runs it, with
kAgentConcurrentWorkspaceBytes; BM_AgentStepSerialViews: the minimum workspace, views one at
a time), median of --runs repetitions.
PyTorch: torchvision's maskrcnn_resnet50_fpn with the same seeded checkpoint
(fixtures/model/detector.pth) called once per view (five calls; it computes the masks of all
detections, which include the selected one), the detections' box-head features recovered
from a forward hook (fixtures/detector_reference.run_view), then one step of the reference
policy (converters/lwit/reference_policy.py, fixtures/model/policy.pth); median of --runs.
Needs the fixtures (ctest -R fixtures_model) and the bench build (bench_agent).
torch.set_num_threads does not bind Debian's OpenBLAS (pthreads build), which reads
OPENBLAS_NUM_THREADS when torch loads: so each thread count runs in a child process with
OPENBLAS_NUM_THREADS and OMP_NUM_THREADS set to it. Unset OPENBLAS_CORETYPE and
OPENBLAS_L2_SIZE in the command alone for a fair baseline (see the README)."""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import torch

HERE = Path(__file__).resolve().parent
SOURCE = HERE.parent
sys.path.insert(0, str(SOURCE / "converters"))
from lwit import reference_policy as rp  # noqa: E402
from lwit import sizes  # noqa: E402
from lwit.detector import build_detector  # noqa: E402
from lwit.fixtures.detector_reference import Recorder, run_view  # noqa: E402


def ours(build, threads, runs, episode, frame):
    """{benchmark: (median real ms, median CPU ms of the main thread, mask, timesteps, best real ms)}."""
    env = dict(os.environ, LWIT_BENCH_EPISODE=episode, LWIT_BENCH_FRAME=str(frame))
    cmd = [str(build / "bin" / "bench_agent"), f"--benchmark_filter=BM_AgentStep(SerialViews)?/threads:{threads}/",
           f"--benchmark_repetitions={runs}", "--benchmark_format=json", "--benchmark_min_time=0.01",
           "--benchmark_enable_random_interleaving=true"]
    out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True).stdout
    times = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("run_type") == "iteration":
            times.setdefault(b["run_name"].split("/")[0], []).append(b)
    return {k: (statistics.median(b["real_time"] for b in v), statistics.median(b["cpu_time"] for b in v),
                int(v[0]["mask"]), int(v[0]["timesteps"]), min(b["real_time"] for b in v)) for k, v in times.items()}


def read_png(path):
    from torchvision.io import read_image
    return read_image(str(path)).permute(1, 2, 0).contiguous().numpy()


class TorchAgent:
    """The same step in PyTorch: torchvision on each view, then the reference policy."""

    def __init__(self, fixtures, spec):
        self.detector = build_detector()
        self.detector.load_state_dict(torch.load(fixtures / "detector.pth"))
        self.detector.eval()
        self.rec = Recorder(self.detector)
        words = (fixtures / "vocab.txt").read_text(encoding="utf-8").splitlines()
        sd = torch.load(fixtures / "policy.pth")
        for key in ("model", "state_dict"):
            if key in sd and isinstance(sd[key], dict):
                sd = sd[key]
        self.policy = rp.ReferencePolicy(len(words))
        self.policy.load_state_dict(sd)
        self.policy.eval()
        self.vocab = rp.Vocabulary(words)
        self.spec = spec

    def step(self, images):
        """(ms of the five detector calls, ms of the policy step, the policy's records)."""
        t0 = time.perf_counter()
        views = []
        for img in images:
            out, o, source = run_view(self.detector, self.rec, img)
            views.append({"features": o["box_head"][source], "scores": out["scores"], "labels": out["labels"],
                          "boxes": out["boxes"], "masks": out["masks"]})
        t1 = time.perf_counter()
        episode = rp.ReferenceEpisode(self.policy, self.vocab, self.spec["goal"], self.spec["instructions"])
        t2 = time.perf_counter()
        records, _ = episode.step(views)
        t3 = time.perf_counter()
        return (t1 - t0) * 1e3, (t3 - t2) * 1e3, records


def torch_times(agent, images, runs):
    """Medians of (detector ms, policy ms, step ms, step CPU ms of the process), the best step
    ms and the records."""
    agent.step(images)  # warm-up
    rows = []
    for _ in range(runs):
        c = time.process_time()
        det, pol, records = agent.step(images)
        rows.append((det, pol, det + pol, (time.process_time() - c) * 1e3))
    return [statistics.median(r[i] for r in rows) for i in range(4)] + [min(r[2] for r in rows)], records


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--build", default=str(SOURCE / "build"))
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--episode", default="heat_potato")
    p.add_argument("--frame", type=int, default=3)
    args = p.parse_args()
    if os.environ.get("LWIT_COMPARE_CHILD") != "1":
        print(f"one agent step: {args.episode} frame {args.frame}, 5 views + policy + the selected object's mask;"
              f" median of {args.runs}; real time (CPU time in brackets)")
        print(f"{'thr':>3} | {'lwit step':>16} {'lwit serial views':>18} | {'torch step':>16} {'(5 views':>8}"
              f" {'+ policy)':>9} | {'ratio':>5} | best of runs: lwit, serial views, torch, ratio")
        for threads in args.threads:  # one child per thread count, OpenBLAS bound to it
            env = dict(os.environ, LWIT_COMPARE_CHILD="1", OPENBLAS_NUM_THREADS=str(threads),
                       OMP_NUM_THREADS=str(threads))
            cmd = [sys.executable, __file__, "--build", args.build, "--threads", str(threads), "--runs",
                   str(args.runs), "--episode", args.episode, "--frame", str(args.frame)]
            subprocess.run(cmd, env=env, check=True)
        print("lwit step: BM_AgentStep (lwit-run's workspace: views in two one-thread lanes on >= 2 threads);"
              " lwit serial views: the minimum workspace, views one at a time (the agent before);"
              " ratio: lwit step / torch step real time (< 1: lwit faster); best: the fastest repetition"
              " (the least disturbed on a loaded machine)")
        return
    threads = args.threads[0]
    torch.set_num_threads(threads)
    build = Path(args.build)
    episode_dir = SOURCE / "examples" / "episodes" / args.episode
    spec = json.loads((episode_dir / "episode.json").read_text())
    frame = spec["frames"][args.frame]
    images = [read_png(episode_dir / frame[v]) for v in sizes.VIEW_NAMES]
    agent = TorchAgent(build / "fixtures" / "model", spec)

    o = ours(build, threads, args.runs, args.episode, args.frame)
    t, records = torch_times(agent, images, args.runs)
    step, serial = o["BM_AgentStep"], o["BM_AgentStepSerialViews"]
    if not step[2]:
        print(f"note: lwit's step made no mask (mask = {step[2]})")
    last = records[-1]
    if last["mask_det"] < 0:
        print(f"note: torch's step selected no object (action {last['action']})")

    def cell(real, cpu):
        return f"{real:6.0f} ({cpu:5.0f}) ms"
    print(f"{threads:>3} | {cell(step[0], step[1])} {cell(serial[0], serial[1]):>18} | {cell(t[2], t[3])}"
          f" {t[0]:8.0f} {t[1]:9.1f} | {step[0] / t[2]:5.2f} | {step[4]:6.0f} {serial[4]:6.0f} {t[4]:6.0f} ms"
          f" {step[4] / t[4]:5.2f}", flush=True)


if __name__ == "__main__":
    main()
