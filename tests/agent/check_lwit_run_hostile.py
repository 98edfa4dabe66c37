#!/usr/bin/env python3
"""lwit-run on hostile input and faults (issue 11): special files, unbounded or huge inputs,
image bombs, bad texts and numbers, paths out of the episode, output symlinks, failed writes,
interrupts. Every case must end quickly with the expected exit code and exactly one line on
stderr.

    check_lwit_run_hostile.py LWIT_RUN POLICY_LWT FIXTURE_EPISODE_DIR WORK_DIR [--sanitized]

--sanitized: an ASan build (its shadow memory needs no address-space cap: the memory caps
are left out, the cases still run).
"""
import json
import os
import resource
import signal
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from check_lwit_run_errors import episode_copy, png_bytes  # noqa: E402

MEMORY_CAP = 1 << 30  # address space: far more than a good run needs, less than the old bugs


class Checker:
    def __init__(self, exe, sanitized):
        self.exe, self.sanitized, self.failures, self.count = exe, sanitized, [], 0

    def limits(self, memory, fsize):
        def apply():
            if memory and not self.sanitized:
                resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
            if fsize is not None:
                signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # writes then fail with EFBIG
                resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))
        return apply

    def run(self, args, timeout=60, memory=MEMORY_CAP, fsize=None):
        try:
            return subprocess.run([str(self.exe), *map(str, args)], capture_output=True, text=True,
                                  timeout=timeout, preexec_fn=self.limits(memory, fsize))
        except subprocess.TimeoutExpired:
            return None

    def report(self, name, problems, detail):
        self.count += 1
        print(f"{'FAIL' if problems else 'ok'} {name}: {detail}")
        for q in problems:
            print(f"  {q}")
        if problems:
            self.failures.append(name)

    def expect_error(self, name, args, code, *needles, stdout_lines=0, timeout=60, **kw):
        start = time.monotonic()
        p = self.run(args, timeout=timeout, **kw)
        if p is None:
            self.report(name, [f"no answer within {timeout} s"], "timeout")
            return None
        problems = []
        if p.returncode != code:
            problems.append(f"exit {p.returncode}, expected {code}")
        lines = p.stderr.splitlines()
        if len(lines) != 1:
            problems.append(f"{len(lines)} stderr lines, expected 1: {p.stderr[:300]!r}")
        for n in needles:
            if n not in p.stderr:
                problems.append(f"stderr lacks {n!r}")
        if stdout_lines is not None and len(p.stdout.splitlines()) != stdout_lines:
            problems.append(f"{len(p.stdout.splitlines())} stdout lines, expected {stdout_lines}")
        self.report(name, problems, f"exit {p.returncode} in {time.monotonic() - start:.1f} s: "
                    f"{p.stderr.strip()[:300]}")
        return p


def png_chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def png_with_idat(width, height, idat):
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)  # 8-bit RGB
    return (b"\x89PNG\r\n\x1a\n" + png_chunk(b"IHDR", ihdr) + png_chunk(b"IDAT", idat) +
            png_chunk(b"IEND", b""))


def zeros_zlib(total, row):
    """zlib data of `total` zero bytes, compressed row by row (never all in memory)."""
    z = zlib.compressobj(1)
    out = [z.compress(b"\0" * row) for _ in range(total // row)]
    return b"".join(out) + z.compress(b"\0" * (total % row)) + z.flush()


def view_with_detections(spec, d):
    """The prefix of a view of frame 0 with at least one detection."""
    for prefix in spec["frames"][0]["detections"].values():
        if np.load(d / f"{prefix}.scores.npy").shape[0] > 0:
            return prefix
    raise SystemExit("the fixture's frame 0 has no detections")


def set_center(name, data):
    def edit(spec, d):
        spec["frames"][0]["center"] = name
        (d / name).write_bytes(data)
    return edit


def main():
    if len(sys.argv) not in (5, 6):
        raise SystemExit(__doc__)
    exe, model, fixture, work = map(Path, sys.argv[1:5])
    c = Checker(exe, len(sys.argv) == 6 and sys.argv[5] == "--sanitized")
    work.mkdir(parents=True, exist_ok=True)
    good = episode_copy(fixture, work / "good")
    run = ["--model", model, "--episode"]
    prefix0 = json.loads((good / "episode.json").read_text())["frames"][0]["detections"]

    # Command line: a flag given twice.
    c.expect_error("--model twice", ["--model", model, "--model", model, "--episode", good], 2,
                   "--model is given twice")
    c.expect_error("--out twice", [*run, good, "--out", work / "o1", "--out", work / "o2"], 2,
                   "--out is given twice")

    # Special files: FIFOs must not block, /dev/zero must not be read without end.
    fifo = work / "fifo"
    if not fifo.exists():
        os.mkfifo(fifo)
    c.expect_error("FIFO as the model", ["--model", fifo, "--episode", good], 1, "a FIFO", timeout=20)
    ep = episode_copy(fixture, work / "fifo_json")
    (ep / "episode.json").unlink()
    os.mkfifo(ep / "episode.json")
    c.expect_error("FIFO as episode.json", [*run, ep], 1, "a FIFO", timeout=20)
    ep = episode_copy(fixture, work / "zero_json")
    (ep / "episode.json").unlink()
    (ep / "episode.json").symlink_to("/dev/zero")
    c.expect_error("/dev/zero as episode.json", [*run, ep], 1, "a character device", timeout=20)

    def special_npy(target):
        def edit(spec, d):
            p = d / f"{spec['frames'][0]['detections']['left']}.features.npy"
            p.unlink()
            if target is None:
                os.mkfifo(p)
            else:
                p.symlink_to(target)
        return edit
    ep = episode_copy(fixture, work / "fifo_npy", special_npy(None))
    c.expect_error("FIFO as a .npy", [*run, ep], 1, "features.npy", "a FIFO", timeout=20)
    ep = episode_copy(fixture, work / "zero_npy", special_npy("/dev/zero"))
    c.expect_error("/dev/zero as a .npy", [*run, ep], 1, "a character device", timeout=20)

    def special_image(target):
        def edit(spec, d):
            spec["frames"][0]["center"] = "center.png"
            if target is None:
                os.mkfifo(d / "center.png")
            else:
                (d / "center.png").symlink_to(target)
        return edit
    ep = episode_copy(fixture, work / "fifo_image", special_image(None))
    c.expect_error("FIFO as an image", [*run, ep], 1, "center.png", "a FIFO", timeout=20)
    ep = episode_copy(fixture, work / "zero_image", special_image("/dev/zero"))
    c.expect_error("/dev/zero as an image", [*run, ep], 1, "a character device", timeout=20)

    # Memory and time bounded by the input: 20 MB of [0,0,...], 200,000 keys.
    big = work / "zeros_json"
    big.mkdir(exist_ok=True)
    (big / "episode.json").write_text("[" + "0," * (10 << 20) + "0]")
    c.expect_error("20 MB [0,0,...] episode.json", [*run, big], 1, "top level must be an object",
                   timeout=60)
    keys = work / "many_keys"
    keys.mkdir(exist_ok=True)
    (keys / "episode.json").write_text(
        "{" + ",".join(f'"k{i}": 0' for i in range(200000)) + "}")
    c.expect_error("200,000 keys", [*run, keys], 1, "unknown key 'k0'", timeout=30)

    # Texts: NUL, invalid UTF-8, keys that would break the line or drive the terminal.
    def goal_nul(spec, d):
        spec["goal"] = "Put the apple\u0000 in the sink."
    ep = episode_copy(fixture, work / "goal_nul", goal_nul)
    c.expect_error("\\u0000 in the goal", [*run, ep], 1, "(NUL) in a string")
    ep = episode_copy(fixture, work / "bad_utf8")
    text = (ep / "episode.json").read_bytes().replace(b'"instructions": ["', b'"instructions": ["\xff\xfe', 1)
    (ep / "episode.json").write_bytes(text)
    c.expect_error("invalid UTF-8 in an instruction", [*run, ep], 1, "invalid UTF-8 in a string")

    def odd_key(spec, d):
        spec["frames"][0]["front\n\u001b[31mred"] = "x.png"
    ep = episode_copy(fixture, work / "odd_key", odd_key)
    c.expect_error("key with a newline and ESC", [*run, ep], 1, "unknown view name 'front\\n\\x1b[31mred'")

    # Numbers: absurd features, huge boxes.
    def features(value):
        def edit(spec, d):
            p = d / f"{view_with_detections(spec, d)}.features.npy"
            a = np.load(p)
            a[:] = value
            np.save(p, a)
        return edit
    ep = episode_copy(fixture, work / "features_3e38", features(3e38))
    c.expect_error("features of 3e38", [*run, ep], 1, "feature 0 is 3e+38")

    def boxes(spec, d):
        p = d / f"{view_with_detections(spec, d)}.boxes.npy"
        a = np.load(p)
        a[:] = [-1e30, -1e30, 1e30, 1e30]
        np.save(p, a)
    ep = episode_copy(fixture, work / "huge_boxes", boxes)
    c.expect_error("boxes of 1e30", [*run, ep], 1, "box coordinate -1e+30")

    # Paths: relative to the episode directory only.
    def path_edit(view_path, prefix=None):
        def edit(spec, d):
            if prefix is not None:
                spec["frames"][1]["detections"]["up"] = prefix
            else:
                spec["frames"][1]["center"] = view_path
        return edit
    ep = episode_copy(fixture, work / "abs_path", path_edit(str((work / "good" / "x.png").resolve())))
    c.expect_error("absolute image path", [*run, ep], 1, "frames[1].center", "is an absolute path")
    ep = episode_copy(fixture, work / "dotdot_path", path_edit(None, "../good/" + prefix0["up"]))
    c.expect_error("'..' detections prefix", [*run, ep], 1, "frames[1].detections.up", "'..' component")

    # Image bombs: a huge declared size, data after the end, data that inflates too much.
    side = 18000
    bomb_file = work / "bomb_18000.png"  # made once: 1 GB of zeros to compress
    if not bomb_file.exists():
        bomb_file.write_bytes(png_with_idat(side, side, zeros_zlib(side * (1 + side * 3), 1 + side * 3)))
    bomb = bomb_file.read_bytes()
    ep = episode_copy(fixture, work / "bomb_size", set_center("center.png", bomb))
    c.expect_error("18000x18000 PNG", [*run, ep], 1, "image is 18000x18000, expected 300x300",
                   timeout=20)
    frame = png_bytes(np.full((300, 300, 3), 120, np.uint8))
    ep = episode_copy(fixture, work / "trailing", set_center("center.png", frame + b"\0" * 100000))
    c.expect_error("PNG with data after IEND", [*run, ep], 1, "after the PNG's end")
    inflating = png_with_idat(300, 300, zeros_zlib(50 << 20, 1 << 20))
    ep = episode_copy(fixture, work / "inflating", set_center("center.png", inflating))
    c.expect_error("PNG whose data inflates to 50 MB", [*run, ep], 1, "inflates beyond 300x300")

    check_outputs(c, run, fixture, work)
    check_long_episode(c, run, fixture, work)

    print(f"{c.count - len(c.failures)} of {c.count} cases ok")
    return 1 if c.failures else 0


def with_masks(spec, d):
    """Every frame's center view gets masks (so that manipulations write mask PNGs)."""
    for f in spec["frames"]:
        prefix = d / f["detections"]["center"]
        n = np.load(f"{prefix}.scores.npy").shape[0]
        np.save(f"{prefix}.masks.npy", np.full((n, 300, 300), 0.9, np.float32))


def check_outputs(c, run, fixture, work):
    # Find the pictures a good run writes, then make their paths directories.
    ep = episode_copy(fixture, work / "masks", with_masks, frames=4)
    out = work / "masks_out"
    p = c.run([*run, ep, "--out", out])
    pngs = sorted(x.name for x in out.glob("*_mask.png")) if p and p.returncode == 0 else []
    c.report("a run that writes mask PNGs", [] if pngs else ["no mask PNG written"], f"{len(pngs)} masks")
    if pngs:
        blocked = work / "masks_blocked"
        blocked.mkdir(exist_ok=True)
        (blocked / pngs[0]).mkdir(exist_ok=True)
        c.expect_error("mask PNG path is a directory", [*run, ep, "--out", blocked], 1, pngs[0],
                       "is a directory", stdout_lines=int(pngs[0][11:14]))
        q = blocked / "trace.jsonl"
        c.report("no trace.jsonl after a failed write", [f"{q} exists"] if q.exists() else [], "")

    # An output file that is a symbolic link is refused; its target is untouched.
    linked = work / "linked_out"
    linked.mkdir(exist_ok=True)
    target = work / "precious.txt"
    target.write_text("keep me\n")
    if (linked / "trace.jsonl").is_symlink() or (linked / "trace.jsonl").exists():
        (linked / "trace.jsonl").unlink()
    (linked / "trace.jsonl").symlink_to(target)
    c.expect_error("trace.jsonl is a symlink", [*run, ep, "--out", linked], 1, "symbolic link")
    c.report("the symlink's target is untouched",
             [] if target.read_text() == "keep me\n" else ["target was written"], "")

    # stdout on a full device: an error, not a silent exit 0.
    with open("/dev/full", "w") as full_device:
        q = subprocess.run([str(c.exe), *map(str, run), ep], stdout=full_device, stderr=subprocess.PIPE,
                           text=True, timeout=120)
    c.report("stdout on /dev/full", [] if q.returncode == 1 and len(q.stderr.splitlines()) == 1 and
             "stdout: write error" in q.stderr else [f"exit {q.returncode}: {q.stderr!r}"], q.stderr.strip())

    # A full disk (RLIMIT_FSIZE: writes fail with EFBIG): one line, exit 1, no complete-looking file.
    full = work / "full_out"
    for name in ("trace.jsonl", "detections.jsonl"):
        if (full / name).exists():
            (full / name).unlink()
    p = c.expect_error("writes fail (file size limit)", [*run, ep, "--out", full], 1, "write error",
                       fsize=4096, stdout_lines=None)
    left = [n for n in ("trace.jsonl", "detections.jsonl") if (full / n).exists()]
    c.report("no complete-looking .jsonl after failed writes", [f"left {left}"] if left else [], "")


def check_long_episode(c, run, fixture, work):
    # 100,000 frames: the first action comes at once; SIGINT then stops the run cleanly.
    def long_episode(spec, d):
        spec["frames"] = [spec["frames"][0]] * 100000
    ep = episode_copy(fixture, work / "long", long_episode, frames=1)
    out = work / "long_out"
    start = time.monotonic()
    proc = subprocess.Popen([str(c.exe), *map(str, run), ep, "--out", out], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    first = proc.stdout.readline()
    latency = time.monotonic() - start
    c.report("100,000 frames: first action quickly", [] if first and latency < 30 else
             [f"first line after {latency:.1f} s: {first!r}"], f"{latency:.1f} s")
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
    problems = []
    if proc.returncode != 130:
        problems.append(f"exit {proc.returncode}, expected 130")
    if len(err.splitlines()) != 1 or "interrupted by SIGINT" not in err:
        problems.append(f"stderr {err!r}")
    partial = out / "trace.jsonl.partial"
    if not partial.exists() or (out / "trace.jsonl").exists():
        problems.append("expected trace.jsonl.partial and no trace.jsonl")
    else:
        text = partial.read_text()
        if not text.endswith("\n"):
            problems.append("trace.jsonl.partial ends inside a line")
        for line in text.splitlines():
            json.loads(line)
    c.report("SIGINT: exit 130, one line, whole lines", problems, err.strip())


if __name__ == "__main__":
    sys.exit(main())
