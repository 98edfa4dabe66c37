#!/usr/bin/env python3
"""lwit-run says once on stderr which detector precision and kernel body it runs, the
precision read from the file (issue 14): an int8 file ("int8 detector (<body> body), int8
policy") and an fp32 file ("fp32 detector (<body> body), fp32 policy"), each run end to end
on the first frame of an example episode (exit 0, one action line).

    check_lwit_run_precision.py LWIT_RUN INT8_MODEL FP32_MODEL EPISODE_DIR WORK_DIR"""
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path


def one_frame_episode(src, dst):
    spec = json.loads((src / "episode.json").read_text())
    spec["frames"] = spec["frames"][:1]
    if dst.exists():
        shutil.rmtree(dst)
    dst.mkdir(parents=True)
    for name in spec["frames"][0].values():
        if str(name).endswith(".png"):
            shutil.copy(src / name, dst / name)
    (dst / "episode.json").write_text(json.dumps(spec) + "\n")


def check(exe, model, episode, precision):
    p = subprocess.run([exe, "--model", model, "--episode", episode, "--threads", "2"], capture_output=True,
                       text=True, timeout=900)
    problems = []
    if p.returncode != 0:
        problems.append(f"exit {p.returncode}")
    pattern = rf"lwit-run: {precision} detector \(([a-z0-9]+) body\), {precision} policy"
    lines = p.stderr.splitlines()
    if len(lines) != 1 or not re.fullmatch(pattern, lines[0]):
        problems.append(f"stderr {p.stderr!r}, expected one line matching {pattern!r}")
    if len(p.stdout.splitlines()) != 1:
        problems.append(f"stdout {p.stdout!r}, expected one action line")
    print(f"{'FAIL' if problems else 'ok'} {precision}: {p.stderr.strip()} | {p.stdout.strip()}")
    for q in problems:
        print(f"  {q}")
    return not problems


def main(argv):
    if len(argv) != 6:
        sys.stderr.write(__doc__)
        return 2
    exe, int8, fp32, src, work = argv[1], argv[2], argv[3], Path(argv[4]), Path(argv[5])
    episode = work / "one_frame"
    one_frame_episode(src, episode)
    ok = check(exe, int8, str(episode), "int8")
    ok = check(exe, fp32, str(episode), "fp32") and ok
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
