#!/usr/bin/env python3
"""lwit-run on bad input: every case must exit non-zero with exactly one line on stderr
that says what is wrong (and print nothing on stdout); good runs exit 0.

    check_lwit_run_errors.py LWIT_RUN POLICY_LWT FIXTURE_EPISODE_DIR WORK_DIR

POLICY_LWT: a policy-only weight file; FIXTURE_EPISODE_DIR: a BYO-detections episode
(from the policy fixtures) to derive broken episodes from.
"""
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

SOURCE = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(SOURCE / "examples"))
from make_episodes import png_bytes  # noqa: E402

VIEWS = ["center", "left", "right", "up", "down"]


def lwit_run(exe, *args):
    return subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True, timeout=300)


class Checker:
    def __init__(self, exe):
        self.exe, self.failures, self.count = exe, [], 0

    def expect_error(self, name, args, code, *needles, stdout_lines=0):
        """stdout_lines: the actions printed before the error (frames are checked when used)."""
        self.count += 1
        p = lwit_run(self.exe, *args)
        lines = p.stderr.splitlines()
        problems = []
        if p.returncode != code:
            problems.append(f"exit {p.returncode}, expected {code}")
        if len(lines) != 1:
            problems.append(f"{len(lines)} stderr lines, expected 1: {p.stderr!r}")
        for n in needles:
            if n not in p.stderr:
                problems.append(f"stderr lacks {n!r}")
        if len(p.stdout.splitlines()) != stdout_lines:
            problems.append(f"{len(p.stdout.splitlines())} stdout lines, expected {stdout_lines}: "
                            f"{p.stdout[:200]!r}")
        status = "FAIL" if problems else "ok"
        print(f"{status} {name}: exit {p.returncode}: {p.stderr.strip()}")
        for q in problems:
            print(f"  {q}")
        if problems:
            self.failures.append(name)

    def expect_ok(self, name, args):
        self.count += 1
        p = lwit_run(self.exe, *args)
        ok = p.returncode == 0
        print(f"{'ok' if ok else 'FAIL'} {name}: exit {p.returncode} {p.stderr.strip()}")
        if not ok:
            self.failures.append(name)
        return p


def episode_copy(src, dst, edit=None, frames=2):
    """A copy of a BYO episode with its first `frames` frames, optionally edited."""
    if dst.exists():
        shutil.rmtree(dst)
    dst.mkdir(parents=True)
    spec = json.loads((src / "episode.json").read_text())
    spec["frames"] = spec["frames"][:frames]
    for f in spec["frames"]:
        for view, prefix in f["detections"].items():
            for part in ("features", "scores", "labels", "boxes"):
                target = dst / f"{prefix}.{part}.npy"
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy(src / f"{prefix}.{part}.npy", target)
    if edit:
        edit(spec, dst)
    (dst / "episode.json").write_text(json.dumps(spec))
    return dst


def image_episode(dst, size=(300, 300)):
    if dst.exists():
        shutil.rmtree(dst)
    dst.mkdir(parents=True)
    img = np.full((size[1], size[0], 3), 120, np.uint8)
    frame = {}
    for v in VIEWS:
        (dst / f"{v}.png").write_bytes(png_bytes(img if v != "left" else np.full((300, 300, 3), 80, np.uint8)))
        frame[v] = f"{v}.png"
    (dst / "episode.json").write_text(json.dumps(
        {"goal": "Put the apple on the table.", "instructions": ["Walk to the table."], "frames": [frame]}))
    return dst


def main():
    if len(sys.argv) != 5:
        raise SystemExit(__doc__)
    exe, model, fixture, work = map(Path, sys.argv[1:])
    work.mkdir(parents=True, exist_ok=True)
    c = Checker(exe)
    good = episode_copy(fixture, work / "good")

    # Command line (exit 2).
    c.expect_error("no arguments", [], 2, "--model")
    c.expect_error("no episode", ["--model", model], 2, "--episode")
    c.expect_error("unknown argument", ["--model", model, "--episode", good, "--fast"], 2, "'--fast'")
    c.expect_error("missing value", ["--model", model, "--episode"], 2, "--episode needs a value")
    c.expect_error("bad thread count", ["--model", model, "--episode", good, "--threads", "two"], 2,
                   "--threads")

    # The weight file.
    c.expect_error("missing model", ["--model", work / "none.lwt", "--episode", good], 1,
                   "none.lwt", "cannot open")
    (work / "text.lwt").write_text("not a weight file\n")
    c.expect_error("not a model", ["--model", work / "text.lwt", "--episode", good], 1, "text.lwt")
    data = model.read_bytes()
    (work / "truncated.lwt").write_bytes(data[: len(data) // 2])
    c.expect_error("truncated model", ["--model", work / "truncated.lwt", "--episode", good], 1,
                   "truncated.lwt")
    corrupt = bytearray(data)
    corrupt[-1000] ^= 0xFF  # inside the last tensor: its CRC-32 no longer matches
    (work / "corrupt.lwt").write_bytes(bytes(corrupt))
    c.expect_error("corrupted model", ["--model", work / "corrupt.lwt", "--episode", good], 1,
                   "corrupt.lwt")

    # The episode.
    c.expect_error("missing episode dir", ["--model", model, "--episode", work / "nowhere"], 1,
                   "episode directory not found")
    bad = work / "malformed"
    bad.mkdir(exist_ok=True)
    (bad / "episode.json").write_text('{"goal": "x",\n "instructions": ["a" "b"]}')
    c.expect_error("malformed JSON", ["--model", model, "--episode", bad], 1, "episode.json:2:")

    def unknown_view(spec, d):
        spec["frames"][1]["detections"]["front"] = spec["frames"][1]["detections"].pop("left")
    ep = episode_copy(fixture, work / "unknown_view", unknown_view)
    c.expect_error("unknown view name", ["--model", model, "--episode", ep], 1, "unknown view name 'front'")

    def truncated_npy(spec, d):
        p = d / f"{spec['frames'][1]['detections']['up']}.features.npy"
        p.write_bytes(p.read_bytes()[:-100])
    ep = episode_copy(fixture, work / "bad_npy", truncated_npy)
    c.expect_error("truncated .npy in frame 1", ["--model", model, "--episode", ep], 1, "features.npy",
                   "truncated data", stdout_lines=1)

    def too_many(spec, d):
        prefix = d / spec["frames"][0]["detections"]["right"]
        n = 33
        np.save(f"{prefix}.features.npy", np.zeros((n, 1024), np.float32))
        np.save(f"{prefix}.scores.npy", np.full(n, 0.5, np.float32))
        np.save(f"{prefix}.labels.npy", np.ones(n, np.int64))
        np.save(f"{prefix}.boxes.npy", np.zeros((n, 4), np.float32))
    ep = episode_copy(fixture, work / "too_many", too_many)
    c.expect_error("more than N detections", ["--model", model, "--episode", ep], 1, "33 detections, at most 32")

    def bad_label(spec, d):
        prefix = d / spec["frames"][0]["detections"]["center"]
        labels = np.load(f"{prefix}.labels.npy")
        if labels.size:
            labels[0] = 0
        np.save(f"{prefix}.labels.npy", labels)
    ep = episode_copy(fixture, work / "bad_label", bad_label)
    c.expect_error("background label", ["--model", model, "--episode", ep], 1, "outside 1..118")

    def empty_goal(spec, d):
        spec["goal"] = "   "
    ep = episode_copy(fixture, work / "empty_goal", empty_goal)
    c.expect_error("empty goal", ["--model", model, "--episode", ep], 1, "goal")

    def too_many_instructions(spec, d):
        spec["instructions"] = ["Walk to the table."] * 33
    ep = episode_copy(fixture, work / "many_instructions", too_many_instructions)
    c.expect_error("33 instructions", ["--model", model, "--episode", ep], 1, "33")

    def not_a_string(spec, d):
        spec["instructions"][0] = 7
    ep = episode_copy(fixture, work / "instr_type", not_a_string)
    c.expect_error("instruction not a string", ["--model", model, "--episode", ep], 1,
                   "instructions[0] must be a string")

    ep = image_episode(work / "images")
    c.expect_error("images with a policy-only model", ["--model", model, "--episode", ep], 1,
                   "has no detector")
    # A detections frame may name a center image (for the overlay): it is checked too.
    def with_center(spec, d):
        spec["frames"][0]["center"] = "center.png"
        (d / "center.png").write_bytes(png_bytes(np.full((300, 200, 3), 120, np.uint8)))
    ep = episode_copy(fixture, work / "small_image", with_center)
    c.expect_error("wrong image size", ["--model", model, "--episode", ep], 1, "image is 200x300, expected 300x300")
    (ep / "center.png").write_bytes(b"garbage")
    c.expect_error("unreadable image", ["--model", model, "--episode", ep], 1, "center.png", "not a readable image")
    (ep / "center.png").unlink()
    c.expect_error("missing image", ["--model", model, "--episode", ep], 1, "center.png", "cannot open")

    (work / "a_file").write_text("x")
    c.expect_error("--out is a file", ["--model", model, "--episode", good, "--out", work / "a_file"], 1,
                   "a_file", "not a directory")

    # And the good episode runs (frames run out: exit 0).
    c.expect_ok("good episode", ["--model", model, "--episode", good, "--out", work / "good_out"])
    p = lwit_run(exe, "--help")
    if p.returncode != 0 or "usage: lwit-run" not in p.stdout:
        c.failures.append("--help")
    print(f"{c.count - len(c.failures)} of {c.count} cases ok")
    return 1 if c.failures else 0


if __name__ == "__main__":
    sys.exit(main())
