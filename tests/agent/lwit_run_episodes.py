#!/usr/bin/env python3
"""lwit-run on every example episode cut to its first N frames, once per test run, for the
checks that compare its outputs (ctest setup test lwit_run_frames, fixture lwit_run_frames:
check_pipeline.py against torchvision + the reference policy, and
python/tests/check_python_agent.py frames against the Python module).

    lwit_run_episodes.py LWIT_RUN MODEL.lwt OUT_DIR [--frames N] [--threads T]

For each episode of examples/episodes: OUT_DIR/episodes/<name>/ (its episode.json cut to the
first N frames (default 2), and those frames' images), OUT_DIR/out/<name>/ (lwit-run
--threads T's outputs, default 2) and OUT_DIR/out/<name>.stdout. OUT_DIR/run.json names the
model, frames and threads; read_runs() refuses outputs made with others. Imports nothing of
lwit (check_python_agent.py's `lwit` is the Python module, not converters/lwit)."""
import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

SOURCE = Path(__file__).resolve().parents[2]
VIEWS = ("center", "left", "right", "up", "down")  # lwit.sizes.VIEW_NAMES


def example_episodes():
    return sorted(p.name for p in (SOURCE / "examples" / "episodes").iterdir() if (p / "episode.json").exists())


def cut_episode(name, frames, dst):
    """examples/episodes/<name> cut to its first `frames` frames, into dst."""
    src = SOURCE / "examples" / "episodes" / name
    dst.mkdir(parents=True)
    spec = json.loads((src / "episode.json").read_text())
    spec["frames"] = spec["frames"][:frames]
    for f in spec["frames"]:
        for v in VIEWS:
            shutil.copy(src / f[v], dst / f[v])
    (dst / "episode.json").write_text(json.dumps(spec, indent=1))


def read_runs(runs, model, frames, threads):
    """{name: (episode dir, spec, lwit-run's output dir)} of lwit_run_episodes' OUT_DIR `runs`,
    which must have been made with this model file, frame count and thread count."""
    want = {"model": str(Path(model).resolve()), "frames": frames, "threads": threads}
    made = json.loads((Path(runs) / "run.json").read_text())
    if {k: made.get(k) for k in want} != want:
        raise SystemExit(f"FAIL {runs}: made with {made}, this check needs {want}")
    return {name: (Path(runs) / "episodes" / name,
                   json.loads((Path(runs) / "episodes" / name / "episode.json").read_text()),
                   Path(runs) / "out" / name) for name in made["episodes"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("lwit_run", type=Path)
    ap.add_argument("model", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--frames", type=int, default=2)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    if a.out.exists():
        shutil.rmtree(a.out)
    names = example_episodes()
    for name in names:
        episode, out = a.out / "episodes" / name, a.out / "out" / name
        cut_episode(name, a.frames, episode)
        cmd = [str(a.lwit_run), "--model", str(a.model), "--episode", str(episode), "--out", str(out),
               "--threads", str(a.threads)]
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=1200)
        if p.returncode != 0:
            print(f"FAIL {' '.join(cmd)}: exit {p.returncode}: {p.stderr.strip()}")
            return 1
        out.with_suffix(".stdout").write_text(p.stdout)
        print(f"{name}: {len(json.loads((episode / 'episode.json').read_text())['frames'])} frames through lwit-run")
    (a.out / "run.json").write_text(json.dumps({"model": str(a.model.resolve()), "frames": a.frames,
                                                "threads": a.threads, "episodes": names}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
