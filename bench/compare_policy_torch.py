#!/usr/bin/python3
"""Side-by-side speed of the C++ policy (bench_policy) and the PyTorch reference
(converters/lwit/reference_policy.py) on the same inputs: the policy fixtures' 'full' episode
(K views of N = 32 detections each), one run after the other, median of several repetitions.

    bench/compare_policy_torch.py [--build-dir build] [--repetitions 5] [--threads 1]

Needs the fixtures (ctest -R fixtures_policy in that build dir) and bench_policy built.
Prints per episode start and per policy timestep (a step = projecting the frame's detections
+ the timesteps it runs) the milliseconds of both and the ratio torch / C++; at 1 thread also
the timestep in CPU time (steadier on a shared machine). Bind OpenBLAS to the thread count:
OPENBLAS_NUM_THREADS=N bench/compare_policy_torch.py --threads N.
"""
import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "converters"))

import numpy as np  # noqa: E402
import torch  # noqa: E402

from lwit import reference_policy as rp  # noqa: E402
from lwit.sizes import VIEW_NAMES  # noqa: E402


def load_episode(d):
    ep = json.loads((d / "episode.json").read_text())
    frames = []
    for fr in ep["frames"]:
        views = []
        for name in VIEW_NAMES:
            prefix = d / fr["detections"][name]
            views.append({f: np.load(f"{prefix}.{f}.npy") for f in ("features", "scores")})
        frames.append(views)
    return ep["goal"], ep["instructions"], frames


def time_torch(model, vocab, goal, instructions, frames, repetitions):
    """Medians in ms: episode start, per timestep, per timestep in CPU time of the process."""
    begin, per_timestep, cpu_per_timestep = [], [], []
    for _ in range(repetitions):
        t0 = time.perf_counter()
        ep = rp.ReferenceEpisode(model, vocab, goal, instructions)
        begin.append(time.perf_counter() - t0)
        steps, t0, c0 = 0, time.perf_counter(), time.process_time()
        for frame in frames:
            records, done = ep.step(frame)
            steps += len(records)
            if done:
                break
        per_timestep.append((time.perf_counter() - t0) / steps)
        cpu_per_timestep.append((time.process_time() - c0) / steps)
    return (statistics.median(begin) * 1e3, statistics.median(per_timestep) * 1e3,
            statistics.median(cpu_per_timestep) * 1e3)


def time_cpp(binary, threads, repetitions):
    out = subprocess.run(
        [str(binary), f"--benchmark_filter=BM_Policy(BeginEpisode|Step)/{threads}/real_time$",
         f"--benchmark_repetitions={repetitions}", "--benchmark_format=json"],
        check=True, capture_output=True, text=True).stdout
    runs = [b for b in json.loads(out)["benchmarks"] if b.get("run_type") == "iteration"]

    def median_ms(name, per):
        vals = [per(b) for b in runs if b["run_name"].startswith(name)]
        return statistics.median(vals)

    scale = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}
    begin = median_ms("BM_PolicyBeginEpisode", lambda b: b["real_time"] * scale[b["time_unit"]])
    # real_time is per iteration (one step); timesteps / iterations is the timesteps per step.
    step = median_ms("BM_PolicyStep", lambda b: b["real_time"] * scale[b["time_unit"]]
                     * b["iterations"] / b["timesteps"])
    cpu_step = median_ms("BM_PolicyStep", lambda b: b["cpu_time"] * scale[b["time_unit"]]
                         * b["iterations"] / b["timesteps"])
    return begin, step, cpu_step


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build-dir", default=str(ROOT / "build"))
    ap.add_argument("--repetitions", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1, choices=[1, 2])
    args = ap.parse_args()
    build = Path(args.build_dir)
    fixtures = build / "fixtures" / "policy"
    binary = build / "bin" / "bench_policy"
    for p in (fixtures / "checkpoint.pth", binary):
        if not p.exists():
            raise SystemExit(f"{p} is missing: build bench_policy and run ctest -R fixtures_policy")

    torch.set_num_threads(args.threads)
    ckpt = torch.load(fixtures / "checkpoint.pth")
    vocab = rp.Vocabulary(ckpt["vocab"])
    model = rp.ReferencePolicy(len(ckpt["vocab"]))
    model.load_state_dict(ckpt["model"])
    model.eval()
    goal, instructions, frames = load_episode(fixtures / "episodes" / "full")

    cpp_begin, cpp_step, cpp_cpu = time_cpp(binary, args.threads, args.repetitions)
    torch_begin, torch_step, torch_cpu = time_torch(model, vocab, goal, instructions, frames,
                                                    args.repetitions)
    print(f"policy, {args.threads} thread(s), median of {args.repetitions}, 'full' episode "
          f"(K=5 views x 32 detections, {len(instructions)} instructions)")
    print(f"{'':24}{'C++ ms':>10}{'torch ms':>10}{'torch/C++':>11}")
    print(f"{'episode start':24}{cpp_begin:10.3f}{torch_begin:10.3f}{torch_begin / cpp_begin:11.2f}")
    print(f"{'per policy timestep':24}{cpp_step:10.3f}{torch_step:10.3f}{torch_step / cpp_step:11.2f}")
    if args.threads == 1:
        # CPU time: steadier than wall time on a shared machine (one thread on both sides).
        print(f"{'  same, CPU time':24}{cpp_cpu:10.3f}{torch_cpu:10.3f}{torch_cpu / cpp_cpu:11.2f}")


if __name__ == "__main__":
    main()
