"""The calibration frames of `lwit-convert --quantize int8 --calibration EPISODE_DIR...`
(SPEC section 8): every view of every image frame of the episodes, checked as lwit-run
checks them (SPEC section 6: 300x300 RGB PNG or JPEG, paths relative to the episode
directory). Frames with bring-your-own detections are skipped; none left is an error."""
import json
import os
from pathlib import PurePosixPath

import numpy as np

from . import sizes

RULES = ("max", "percentile", "mse")  # calibration.choose_range's rules (torch-free, for the CLI)


def _relative_path(path, where):
    if not isinstance(path, str) or path == "" or "\0" in path:
        raise ValueError(f"{where}: not a non-empty path string")
    if path.startswith("/"):
        raise ValueError(f"{where}: {path!r} is an absolute path (paths are relative to the episode directory)")
    if ".." in PurePosixPath(path).parts:
        raise ValueError(f"{where}: {path!r} has a '..' component (paths stay inside the episode directory)")
    return path


def load_rgb(path):
    """A 300x300 RGB frame as H x W x 3 uint8; anything else is a one-line ValueError."""
    from PIL import Image, UnidentifiedImageError
    if not os.path.isfile(path):
        raise ValueError(f"{path}: not found" if not os.path.exists(path) else f"{path}: not a regular file")
    try:
        with Image.open(path) as img:
            if img.format not in ("PNG", "JPEG"):
                raise ValueError(f"{path}: a {img.format} image, expected PNG or JPEG")
            if img.mode != "RGB":
                raise ValueError(f"{path}: image mode {img.mode}, expected RGB (3 channels, 8 bits)")
            if img.size != (sizes.W, sizes.H):
                raise ValueError(f"{path}: image is {img.size[0]}x{img.size[1]}, expected {sizes.W}x{sizes.H}")
            return np.asarray(img.convert("RGB"), dtype=np.uint8).copy()
    except (OSError, UnidentifiedImageError, SyntaxError) as e:
        raise ValueError(f"{path}: cannot read the image ({str(e).splitlines()[0] if str(e) else type(e).__name__})")


def episode_views(episode_dir):
    """[(label, path)] of the views of the image frames of one episode, and the number of
    frames skipped for bring-your-own detections."""
    file = os.path.join(episode_dir, "episode.json")
    if not os.path.isdir(episode_dir):
        raise ValueError(f"calibration episode {episode_dir}: not a directory")
    try:
        with open(file, "rb") as f:
            doc = json.loads(f.read().decode("utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{file}: not found (an episode directory holds episode.json)")
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{file}: cannot read ({str(e).splitlines()[0]})")
    frames = doc.get("frames") if isinstance(doc, dict) else None
    if not isinstance(frames, list):
        raise ValueError(f"{file}: no \"frames\" list")
    views, skipped = [], 0
    for i, frame in enumerate(frames):
        if not isinstance(frame, dict):
            raise ValueError(f"{file}: frame {i} is not an object")
        if "detections" in frame:
            skipped += 1
            continue
        for view in sizes.VIEW_NAMES:
            if view not in frame:
                raise ValueError(f"{file}: frame {i} has no \"{view}\" view")
            rel = _relative_path(frame[view], f"{file}: frame {i} view {view}")
            views.append((f"{episode_dir} frame {i} {view}", os.path.join(episode_dir, rel)))
    return views, skipped


def calibration_views(episode_dirs, log=None):
    """[(label, H x W x 3 uint8)] of every view of every image frame of the episodes, all
    read and checked before any is used (a bad frame is reported before the long work)."""
    out, frames, skipped = [], 0, 0
    for d in episode_dirs:
        views, s = episode_views(d)
        skipped += s
        frames += len(views) // len(sizes.VIEW_NAMES)
        out += [(label, load_rgb(path)) for label, path in views]
    if not out:
        raise ValueError("--calibration: no image frames in " + " ".join(episode_dirs)
                         + (f" ({skipped} frames with bring-your-own detections skipped)" if skipped else ""))
    if log:
        log(f"calibration: {frames} image frames ({len(out)} views) from {len(episode_dirs)} episode(s)"
            + (f", {skipped} frames with bring-your-own detections skipped" if skipped else ""))
    return out
