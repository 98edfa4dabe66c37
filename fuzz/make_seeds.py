"""Seed corpora of the fuzz targets (fuzz/README.md), made at run time into the build tree
from the example episodes (examples/episodes/) and the generated fixtures (weights/, policy/):

  make_seeds.py FIXTURES_DIR OUT_DIR

OUT_DIR/<target>/ holds one directory of seeds per target; OUT_DIR/episode_files/ the frame
images and .npy detections that the episode seeds name (fuzz_episode copies it next to the
episode.json it writes). Everything is small: the weight-file seeds leave out policy.lwt."""
import io
import json
import shutil
import struct
import sys
from pathlib import Path

import numpy as np
from PIL import Image

SOURCE = Path(__file__).resolve().parent.parent
EXAMPLES = SOURCE / "examples" / "episodes"
VIEWS = ["center", "left", "right", "up", "down"]
N, F, H, W = 32, 1024, 300, 300
FRAMES_WITH_FILES = 2  # fuzz_episode loads the first two frames of an episode


def put(directory, name, data):
    directory.mkdir(parents=True, exist_ok=True)
    (directory / name).write_bytes(data if isinstance(data, bytes) else data.encode())


def npy_bytes(array, fortran=False):
    buf = io.BytesIO()
    np.save(buf, np.asfortranarray(array) if fortran else array)
    return buf.getvalue()


def image_bytes(img, fmt, **kw):
    buf = io.BytesIO()
    img.save(buf, fmt, **kw)
    return buf.getvalue()


def fixture_episodes(fixtures):
    root = fixtures / "policy" / "episodes"
    return sorted(p for p in root.iterdir() if (p / "episode.json").exists())


def model_file_seeds(fixtures, out):
    for path in sorted((fixtures / "weights").glob("*.lwt")):
        put(out, path.name, path.read_bytes())
    for name in ["vocab_nounk.lwt", "bad_policy_missing.lwt"]:
        put(out, name, (fixtures / "policy" / name).read_bytes())


def json_seeds(fixtures, out):
    for ep in sorted(EXAMPLES.iterdir()):
        put(out, f"example_{ep.name}.json", (ep / "episode.json").read_bytes())
    for ep in fixture_episodes(fixtures):
        put(out, f"fixture_{ep.name}.json", (ep / "episode.json").read_bytes())
        put(out, f"fixture_{ep.name}_summary.json", (ep / "summary.json").read_bytes())
        first = (ep / "reference.jsonl").read_text().splitlines()[0]
        put(out, f"fixture_{ep.name}_reference_line.json", first)
    for name in ["tokenizer_cases.json", "episodes.json"]:
        put(out, name, (fixtures / "policy" / name).read_bytes())
    put(out, "scalars.json", '[0, -0, 1e308, -1.5E-7, 3.4028235e38, true, false, null, ""]')
    put(out, "escapes.json", '{"a\\u00e9\\ud83d\\ude00": "\\"\\\\\\/\\b\\f\\n\\r\\t", "b": [[], {}]}')


def npy_seeds(fixtures, out):
    ep = fixture_episodes(fixtures)[0]
    for path in sorted((ep / "det").glob("f000_*.npy")):
        put(out, path.name, path.read_bytes())
    put(out, "f32_0d.npy", npy_bytes(np.array(1.5, dtype=np.float32)))
    put(out, "f32_empty.npy", npy_bytes(np.zeros((0, 4), dtype=np.float32)))
    put(out, "f32_fortran.npy", npy_bytes(np.arange(6, dtype=np.float32).reshape(2, 3), fortran=True))
    put(out, "i64.npy", npy_bytes(np.array([-1, 0, 2 ** 62], dtype=np.int64)))
    put(out, "i32.npy", npy_bytes(np.array([[1, -2]], dtype=np.int32)))
    put(out, "u8.npy", npy_bytes(np.arange(24, dtype=np.uint8).reshape(2, 3, 4)))
    put(out, "f64.npy", npy_bytes(np.array([1.0], dtype=np.float64)))  # refused dtype
    put(out, "f32_be.npy", npy_bytes(np.array([1.0], dtype=">f4")))  # refused byte order


def test_images():
    """Small synthetic images in the formats and modes the loader sees (PNG and JPEG)."""
    yy, xx = np.mgrid[0:H, 0:W]
    rgb = np.stack([xx % 256, yy % 256, (xx + yy) % 256], axis=-1).astype(np.uint8)
    img = Image.fromarray(rgb, "RGB")
    return {
        "rgb.png": image_bytes(img, "PNG", optimize=True),
        "rgb.jpg": image_bytes(img, "JPEG", quality=30),
        "rgb_progressive.jpg": image_bytes(img, "JPEG", quality=30, progressive=True),
        "rgb_small.png": image_bytes(img.resize((16, 16)), "PNG"),
        "gray.png": image_bytes(img.convert("L"), "PNG"),
        "rgba.png": image_bytes(img.convert("RGBA").resize((32, 32)), "PNG"),
        "palette.png": image_bytes(img.convert("P").resize((32, 32)), "PNG"),
        "gray.jpg": image_bytes(img.convert("L").resize((32, 32)), "JPEG"),
    }


def image_seeds(out):
    for name, data in test_images().items():
        put(out, name, data)
    for ep in sorted(EXAMPLES.iterdir()):
        put(out, f"{ep.name}_00_center.png", (ep / "00_center.png").read_bytes())


def episode_seeds(fixtures, out, files):
    """Episode seeds and the files they name, in one flat directory (files)."""
    for ep in sorted(EXAMPLES.iterdir()):
        put(out, f"example_{ep.name}.json", (ep / "episode.json").read_bytes())
        for frame in json.loads((ep / "episode.json").read_text())["frames"][:FRAMES_WITH_FILES]:
            for view in VIEWS:
                if not (files / frame[view]).exists():
                    put(files, frame[view], (ep / frame[view]).read_bytes())
    for ep in fixture_episodes(fixtures):
        doc = json.loads((ep / "episode.json").read_text())
        for i, frame in enumerate(doc["frames"]):
            for view, prefix in frame["detections"].items():
                flat = f"{ep.name}_{Path(prefix).name}"
                frame["detections"][view] = flat
                if i < FRAMES_WITH_FILES:
                    for path in (ep / "det").glob(Path(prefix).name + ".*.npy"):
                        put(files, flat + path.name[len(Path(prefix).name):], path.read_bytes())
        put(out, f"fixture_{ep.name}.json", json.dumps(doc, indent=1))
    # One detection frame with center masks (prefix.masks.npy, count x H x W).
    rng = np.random.default_rng(0)
    for view in VIEWS:
        n = 1 if view == "center" else 0
        put(files, f"masked_{view}.features.npy", npy_bytes(rng.standard_normal((n, F)).astype(np.float32)))
        put(files, f"masked_{view}.scores.npy", npy_bytes(np.full(n, 0.9, dtype=np.float32)))
        put(files, f"masked_{view}.labels.npy", npy_bytes(np.full(n, 5, dtype=np.int64)))
        put(files, f"masked_{view}.boxes.npy", npy_bytes(np.tile(np.float32([10, 20, 110, 220]), (n, 1))))
    put(files, "masked_center.masks.npy", npy_bytes((rng.random((1, H, W)) > 0.5).astype(np.float32)))
    masked = {"goal": "Put a mug in the sink.", "instructions": ["Pick up the mug."],
              "frames": [{"detections": {v: f"masked_{v}" for v in VIEWS}, "center": "rgb.png",
                          "expert_action": "RotateRight_90"}]}
    put(out, "masked.json", json.dumps(masked))
    put(files, "rgb.png", test_images()["rgb.png"])


def text_seeds(fixtures, out, cases=4):
    """Goal and instructions, one a line (fuzz_begin_episode's and fuzz_tokenizer's input);
    the first `cases` of the tokenizer fixture's cases (None: all)."""
    docs = [json.loads((ep / "episode.json").read_text()) for ep in sorted(EXAMPLES.iterdir())]
    docs += [json.loads((ep / "episode.json").read_text()) for ep in fixture_episodes(fixtures)]
    for i, doc in enumerate(docs):
        put(out, f"episode_{i}.txt", "\n".join([doc["goal"]] + doc["instructions"]))
    for i, case in enumerate(json.loads((fixtures / "policy" / "tokenizer_cases.json").read_text())[:cases]):
        put(out, f"tokenizer_{i}.txt", case["text"] + "\n" + case["text"])


def detection_seeds(fixtures, out):
    """fuzz_step_detections' binary layout (fuzz/fuzz_step_detections.cpp) from the fixture
    episodes' first frames: flags, counts, rows (box, label, score), then the feature pool."""
    # Few seeds: each step is seconds under the sanitizers. One step with one instruction per
    # episode; masks, four steps and three instructions on the first one only.
    for n, ep in enumerate(fixture_episodes(fixtures)):
        doc = json.loads((ep / "episode.json").read_text())
        frame = doc["frames"][0]["detections"]
        views = []
        for view in VIEWS:
            prefix = ep / frame[view]
            load = lambda field: np.load(f"{prefix}.{field}.npy")
            views.append((load("boxes"), load("labels"), load("scores"), load("features")))
        for flags in (0b0000, 0b1111) if n == 0 else (0b0000,):
            data = bytearray([flags] + [len(v[2]) for v in views])
            for boxes, labels, scores, _ in views:
                for i in range(len(scores)):
                    data += struct.pack("<4fif", *boxes[i].tolist(), int(labels[i]), float(scores[i]))
            for *_, features in views:
                data += features.astype("<f4").tobytes()
            put(out, f"{ep.name}_{flags:02x}.bin", bytes(data))
    put(out, "empty_views.bin", bytes([0, 0, 0, 0, 0, 0]))
    put(out, "bad_counts.bin", bytes([0, 0xFC, 0xFD, 0xFE, 0xFF, 33]))


def main(fixtures, out):
    fixtures, out = Path(fixtures), Path(out)
    if out.exists():
        shutil.rmtree(out)
    model_file_seeds(fixtures, out / "fuzz_model_file")
    json_seeds(fixtures, out / "fuzz_json")
    npy_seeds(fixtures, out / "fuzz_npy")
    image_seeds(out / "fuzz_image")
    episode_seeds(fixtures, out / "fuzz_episode", out / "episode_files")
    text_seeds(fixtures, out / "fuzz_begin_episode")  # few cases: each input is seconds under the sanitizers
    text_seeds(fixtures, out / "fuzz_tokenizer", cases=None)
    detection_seeds(fixtures, out / "fuzz_step_detections")
    print(f"seed corpora written to {out}")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: make_seeds.py FIXTURES_DIR OUT_DIR")
    main(sys.argv[1], sys.argv[2])
