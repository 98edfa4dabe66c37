"""Side-by-side timing of lwit's int8 trunk and PyTorch's int8 ResNet-50 body (the onednn
engine, what a user would pick instead), in one run on the same machine and thread count:

    env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE \
      python3 bench/compare_int8_torch.py [--build BUILD_DIR] [--threads 1 2] [--runs 5]

PyTorch: torchvision.models.quantization.resnet50's body (conv1 ... layer4, no pooling or
fc) at 1x3x320x320, BatchNorm fused, onednn's default qconfig, post-training static
quantisation calibrated on 4 seeded inputs; its fp32 twin beside it. Medians of --runs
forwards after a warm-up (real and process CPU time).
lwit: bench_trunk's BM_Int8Trunk and BM_Trunk (backbone + FPN on a preprocessed 320x320
view of the fixture model) at the same thread count, medians of --runs repetitions. Ours does
more work than the body (the FPN: the MAC counts are printed), so the ratio is conservative.
Needs the bench build (bench_trunk) and the fixtures it reads (ctest -R fixtures_model_int8).
Each thread count runs in a child process with OMP_NUM_THREADS / OPENBLAS_NUM_THREADS set."""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time
import warnings
from pathlib import Path

import torch
from torch import nn

HERE = Path(__file__).resolve().parent
SIDE = 320


class Body(nn.Module):
    """conv1 ... layer4 of a torchvision (quantizable) ResNet, between its quant stubs."""

    def __init__(self, net, quantized):
        super().__init__()
        self.net, self.quantized = net, quantized

    def forward(self, x):
        n = self.net
        if self.quantized:
            x = n.quant(x)
        x = n.maxpool(n.relu(n.bn1(n.conv1(x))))
        x = n.layer4(n.layer3(n.layer2(n.layer1(x))))
        return n.dequant(x) if self.quantized else x


def torch_bodies():
    from torchvision.models.quantization import resnet50
    torch.manual_seed(0)
    fp32 = resnet50(weights=None, quantize=False).eval()
    q = resnet50(weights=None, quantize=False).eval()
    q.load_state_dict(fp32.state_dict())
    torch.backends.quantized.engine = "onednn"
    q.fuse_model()
    q.qconfig = torch.ao.quantization.get_default_qconfig("onednn")
    torch.ao.quantization.prepare(q, inplace=True)
    body = Body(q, quantized=True)
    gen = torch.Generator().manual_seed(1)
    with torch.no_grad():
        for _ in range(4):
            body(torch.rand(1, 3, SIDE, SIDE, generator=gen))
    with warnings.catch_warnings():  # the unused fc's observers saw nothing: it is not in the body
        warnings.filterwarnings("ignore", "must run observer")
        torch.ao.quantization.convert(q, inplace=True)
    return Body(fp32, quantized=False), body


def body_macs(model):
    macs = []

    def hook(m, _, out):
        macs.append(out.numel() * m.in_channels // m.groups * m.kernel_size[0] * m.kernel_size[1])
    handles = [m.register_forward_hook(hook) for m in model.modules() if isinstance(m, nn.Conv2d)]
    with torch.no_grad():
        model(torch.zeros(1, 3, SIDE, SIDE))
    for h in handles:
        h.remove()
    return sum(macs)


def torch_time(model, runs):
    x = torch.rand(1, 3, SIDE, SIDE, generator=torch.Generator().manual_seed(2))
    with torch.no_grad():
        model(x)
        times = []
        for _ in range(runs):
            t, c = time.perf_counter(), time.process_time()
            model(x)
            times.append(((time.perf_counter() - t) * 1e3, (time.process_time() - c) * 1e3))
    return statistics.median(r for r, _ in times), statistics.median(c for _, c in times)


def ours(build, threads, runs):
    """{benchmark: (median real ms, median CPU ms, GMACs, body label)} of bench_trunk."""
    cmd = [str(build / "bin" / "bench_trunk"), f"--benchmark_filter=/threads:{threads}/",
           f"--benchmark_repetitions={runs}", "--benchmark_format=json", "--benchmark_min_time=0.01"]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    rows = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("run_type") == "iteration":
            if "error_message" in b:
                sys.exit(f"compare_int8_torch: {b['run_name']}: {b['error_message']}")
            rows.setdefault(b["run_name"].split("/")[0], []).append(b)
    return {k: (statistics.median(b["real_time"] for b in v), statistics.median(b["cpu_time"] for b in v),
                v[0]["GMACs"], v[0].get("label", "")) for k, v in rows.items()}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--build", default=str(HERE.parent / "build"))
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--runs", type=int, default=5)
    args = p.parse_args()
    if os.environ.get("LWIT_COMPARE_CHILD") != "1":
        for threads in args.threads:
            env = dict(os.environ, LWIT_COMPARE_CHILD="1", OPENBLAS_NUM_THREADS=str(threads),
                       OMP_NUM_THREADS=str(threads))
            subprocess.run([sys.executable, __file__, "--build", args.build, "--threads", str(threads),
                            "--runs", str(args.runs)], env=env, check=True)
        return
    threads = args.threads[0]
    torch.set_num_threads(threads)
    fp32, int8 = torch_bodies()
    macs = body_macs(fp32) / 1e9
    t_int8, t_fp32 = torch_time(int8, args.runs), torch_time(fp32, args.runs)
    o = ours(Path(args.build), threads, args.runs)
    mine8, mine32 = o["BM_Int8Trunk"], o["BM_Trunk"]

    def cell(t):
        return f"{t[0]:7.1f} ({t[1]:7.1f}) ms"
    print(f"threads {threads}: real time, median of {args.runs} (process CPU time in brackets)")
    print(f"  torch onednn int8 body ({macs:.2f} GMAC)   {cell(t_int8)}   fp32 body {cell(t_fp32)}")
    print(f"  lwit int8 trunk+FPN ({mine8[2]:.2f} GMAC, {mine8[3]}) {cell(mine8)}   fp32 trunk+FPN {cell(mine32)}")
    print(f"  lwit int8 / torch int8: {mine8[0] / t_int8[0]:.2f} (< 1: lwit faster); per MAC "
          f"{(mine8[0] / mine8[2]) / (t_int8[0] / macs):.2f}; lwit int8 / lwit fp32: {mine8[0] / mine32[0]:.2f}",
          flush=True)


if __name__ == "__main__":
    main()
