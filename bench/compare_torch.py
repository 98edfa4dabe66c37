"""Side-by-side timing of the lwit detector and torchvision on the same frames and thread
count, in one run:

    env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE \
      python3 bench/compare_torch.py [--build BUILD_DIR] [--threads 1 2] [--runs 5] [--views view12 ...] \
        [--masks-view view12]

Ours: bench_detector (BM_Detect: a whole view, no mask; BM_DetectAndOneMask: plus the mask
of one detection, what the agent needs) on each view, median of --runs repetitions.
torchvision: the same seeded detector (fixtures/model/detector.pth) in eval mode, median of
--runs per-view times, both as torchvision returns it (masks of all detections) and with
the mask branch switched off (the like-for-like comparison with BM_Detect).
"Single view with 32 masks" (issue 6's target: >= 2x faster than PyTorch on 1 thread,
>= 2.5x on 2): BM_DetectAllMasks (detect() + all_masks(), every detection's pasted mask
probabilities) against torchvision's model(images) full output, on --masks-view (view12
"busy0" has 32 detections in both), medians of --runs.
Needs the fixtures (ctest -R fixtures_model) and the bench build (bench_detector).
torch.set_num_threads does not bind Debian's OpenBLAS (pthreads build), which reads
OPENBLAS_NUM_THREADS when torch loads: so each thread count runs in a child process with
OPENBLAS_NUM_THREADS and OMP_NUM_THREADS set to it. Unset OPENBLAS_CORETYPE and
OPENBLAS_L2_SIZE in the command for a fair baseline (see the README)."""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "converters"))
from lwit.detector import build_detector  # noqa: E402


def ours(build, view, threads, runs, names="BM_Detect(AndOneMask)?"):
    """Median (real ms, CPU ms) of the bench_detector benchmarks `names` (a regex) on one view."""
    env = dict(os.environ, LWIT_BENCH_VIEW=view)
    cmd = [str(build / "bin" / "bench_detector"),
           f"--benchmark_filter=^({names})/threads:{threads}/",
           f"--benchmark_repetitions={runs}", "--benchmark_format=json", "--benchmark_min_time=0.01"]
    out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True).stdout
    times = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("run_type") == "iteration":
            name = b["run_name"].split("/")[0]
            times.setdefault(name, []).append((b["real_time"], b["cpu_time"]))
            if "masks" in b:
                times.setdefault(name + ".masks", []).append((b["masks"], b["masks"]))
    return {k: (statistics.median(r for r, _ in v), statistics.median(c for _, c in v)) for k, v in times.items()}


def torch_time(model, img, runs, out=None):
    """Median (real ms, CPU ms of the process) of one forward; out["masks"]: how many masks it returned."""
    x = torch.from_numpy(img).permute(2, 0, 1).float().div(255.0)
    with torch.no_grad():
        result = model([x])  # warm-up
        if out is not None:
            out["masks"] = int(result[0]["masks"].shape[0]) if "masks" in result[0] else 0
        times = []
        for _ in range(runs):
            t, c = time.perf_counter(), time.process_time()
            model([x])
            times.append(((time.perf_counter() - t) * 1e3, (time.process_time() - c) * 1e3))
    return statistics.median(r for r, _ in times), statistics.median(c for _, c in times)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--build", default=str(HERE.parent / "build"))
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--views", nargs="+", default=["view12", "view18", "view06"])
    p.add_argument("--masks-view", default="view12", help="the single-view-with-all-masks row's view")
    args = p.parse_args()
    if os.environ.get("LWIT_COMPARE_CHILD") != "1":
        for threads in args.threads:  # one child per thread count, OpenBLAS bound to it
            env = dict(os.environ, LWIT_COMPARE_CHILD="1", OPENBLAS_NUM_THREADS=str(threads),
                       OMP_NUM_THREADS=str(threads))
            cmd = [sys.executable, __file__, "--build", args.build, "--threads", str(threads),
                   "--runs", str(args.runs), "--views", *args.views, "--masks-view", args.masks_view]
            subprocess.run(cmd, env=env, check=True)
        return
    build = Path(args.build)
    fixtures = build / "fixtures"

    model = build_detector()
    model.load_state_dict(torch.load(fixtures / "model" / "detector.pth"))
    model.eval()
    no_mask = build_detector()
    no_mask.load_state_dict(torch.load(fixtures / "model" / "detector.pth"))
    no_mask.roi_heads.mask_roi_pool = None  # has_mask() is False: no mask branch
    no_mask.roi_heads.mask_head = None
    no_mask.roi_heads.mask_predictor = None
    no_mask.eval()

    print("real time, median of runs (CPU time in brackets: on a loaded machine the 1-thread CPU"
          " times are the steadier comparison)")
    print(f"{'view':8} {'thr':>3} | {'lwit detect':>16} {'lwit +1 mask':>16} | {'tv no mask':>16} {'tv full':>16} |"
          f" {'ratio':>5} {'ratio':>5}")
    rows = []
    for threads in args.threads:
        torch.set_num_threads(threads)
        for view in args.views:
            img = np.load(fixtures / "detector" / view / "frame.npy")
            o = ours(build, view, threads, args.runs)
            t_full = torch_time(model, img, args.runs)
            t_nomask = torch_time(no_mask, img, args.runs)
            det, det_mask = o["BM_Detect"], o["BM_DetectAndOneMask"]
            rows.append((threads, det[0] / t_nomask[0], det_mask[0] / t_full[0], det[1] / t_nomask[1]))

            def cell(t):
                return f"{t[0]:6.0f} ({t[1]:5.0f}) ms"
            print(f"{view:8} {threads:>3} | {cell(det)} {cell(det_mask)} | {cell(t_nomask)} {cell(t_full)} |"
                  f" {det[0] / t_nomask[0]:5.2f} {det_mask[0] / t_full[0]:5.2f}")
    print("ratio 1: lwit detect / torchvision without masks; ratio 2: lwit detect + one mask / torchvision"
          " as it runs (all masks); < 1: lwit faster")
    for threads in args.threads:
        r = [x for x in rows if x[0] == threads]
        line = (f"threads {threads}: median ratio (real time) detection {statistics.median(x[1] for x in r):.2f},"
                f" with masks {statistics.median(x[2] for x in r):.2f}")
        if threads == 1:
            line += f"; CPU-time ratio detection {statistics.median(x[3] for x in r):.2f}"
        print(line)
    masks_row(model, build, fixtures, args)


def masks_row(model, build, fixtures, args):
    """Issue 6's "single view with 32 masks": lwit detect + all masks vs torchvision's full output."""
    view = args.masks_view
    img = np.load(fixtures / "detector" / view / "frame.npy")
    print(f"single view with all masks ({view}): lwit BM_DetectAllMasks vs torchvision model(images),"
          f" median of {args.runs}")
    print(f"{'thr':>3} | {'lwit':>16} {'masks':>5} | {'torchvision':>16} {'masks':>5} | {'speed-up':>8} {'(CPU)':>6}")
    for threads in args.threads:
        torch.set_num_threads(threads)
        o = ours(build, view, threads, args.runs, "BM_DetectAllMasks")
        info = {}
        t = torch_time(model, img, args.runs, info)
        ms = o["BM_DetectAllMasks"]
        n = int(o.get("BM_DetectAllMasks.masks", (0, 0))[0])
        print(f"{threads:>3} | {ms[0]:6.0f} ({ms[1]:5.0f}) ms {n:>5} | {t[0]:6.0f} ({t[1]:5.0f}) ms {info['masks']:>5} |"
              f" {t[0] / ms[0]:7.2f}x {t[1] / ms[1]:5.2f}x")
    print("speed-up: torchvision real time / lwit real time (CPU: the processes' CPU times); target >= 2x on"
          " 1 thread, >= 2.5x on 2")


if __name__ == "__main__":
    main()
