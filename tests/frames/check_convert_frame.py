"""convert_frame() (lwit/frame.h) against torch.nn.functional.interpolate(mode="bilinear",
align_corners=False, antialias=True) computed in float64 on the same crop, RGB order,
rounded to nearest: every output byte must equal the rounded reference, except where the
reference lies within 1e-6 of a rounding tie (either neighbour is accepted there; counted).

usage: check_convert_frame.py FRAME_CONVERT_CLI WORK_DIR
"""
import os
import subprocess
import sys

import numpy as np
import torch
import torch.nn.functional as F

BPP = {0: 3, 1: 3, 2: 4, 3: 4}
NAMES = {0: "RGB8", 1: "BGR8", 2: "RGBA8", 3: "BGRA8"}


def reference(rgb, crop, out_w, out_h):
    x, y, w, h = crop
    region = rgb[y:y + h, x:x + w, :].astype(np.float64)
    t = torch.from_numpy(region).permute(2, 0, 1).unsqueeze(0)
    r = F.interpolate(t, size=(out_h, out_w), mode="bilinear", align_corners=False, antialias=True)
    return r[0].permute(1, 2, 0).numpy()


def run(cli, work, rgb, fmt, pad, crop, out_w, out_h):
    h, w, _ = rgb.shape
    bpp = BPP[fmt]
    pix = rgb[:, :, ::-1] if fmt in (1, 3) else rgb
    if bpp == 4:
        alpha = np.random.default_rng(w * h).integers(0, 256, (h, w, 1), dtype=np.uint8)
        pix = np.concatenate([pix, alpha], axis=2)
    stride = w * bpp + pad
    buf = np.full((h, stride), 0xA5, dtype=np.uint8)  # padding bytes must never be read into the output
    buf[:, :w * bpp] = pix.reshape(h, w * bpp)
    src = os.path.join(work, "in.raw")
    dst = os.path.join(work, "out.raw")
    buf.tofile(src)
    cx, cy, cw, ch = crop if crop else (0, 0, 0, 0)
    subprocess.run([cli, src, str(w), str(h), str(stride), str(fmt), str(cx), str(cy), str(cw), str(ch),
                    str(out_w), str(out_h), dst], check=True)
    return np.fromfile(dst, dtype=np.uint8).reshape(out_h, out_w, 3)


def main():
    cli, work = sys.argv[1], sys.argv[2]
    os.makedirs(work, exist_ok=True)
    rng = np.random.default_rng(12)
    cases = [
        # (width, height, format, row padding, crop or None, out_w, out_h)
        (300, 300, 0, 0, None, 300, 300),        # the identity
        (640, 480, 3, 0, (80, 0, 480, 480), 300, 300),   # a camera's centre square, BGRA
        (640, 480, 1, 12, None, 300, 300),       # BGR, padded rows, aspect changed
        (1920, 1080, 2, 64, (420, 0, 1080, 1080), 300, 300),  # large downscale, RGBA
        (1280, 720, 0, 0, None, 300, 300),
        (160, 120, 0, 4, None, 300, 300),        # enlarging: plain bilinear
        (97, 301, 1, 3, None, 300, 300),         # one axis shrinks, the other grows
        (300, 300, 3, 16, (10, 20, 150, 100), 300, 300),
        (37, 23, 2, 0, None, 5, 41),
        (8, 8, 0, 0, (3, 2, 1, 1), 7, 9),        # a one-pixel crop
        (1000, 3, 0, 0, None, 13, 2),
    ]
    ties = 0
    for (w, h, fmt, pad, crop, ow, oh) in cases:
        # Smooth content plus noise: both the filter's shape and each tap's weight matter.
        yy, xx = np.mgrid[0:h, 0:w]
        smooth = np.stack([(xx * 255.0 / max(w - 1, 1)), (yy * 255.0 / max(h - 1, 1)),
                           127 + 120 * np.sin(xx / 7.0 + yy / 5.0)], axis=2)
        noise = rng.integers(-40, 41, (h, w, 3))
        rgb = np.clip(smooth + noise, 0, 255).astype(np.uint8)
        got = run(cli, work, rgb, fmt, pad, crop, ow, oh)
        ref = reference(rgb, crop if crop else (0, 0, w, h), ow, oh)
        want = np.clip(np.floor(ref + 0.5), 0, 255)
        near_tie = np.abs(ref - np.floor(ref) - 0.5) < 1e-6
        bad = (got != want) & ~(near_tie & (np.abs(got - ref) <= 0.5 + 1e-6))
        ties += int(near_tie.sum())
        label = f"{w}x{h} {NAMES[fmt]} pad {pad} crop {crop} -> {ow}x{oh}"
        cw, ch = (crop[2], crop[3]) if crop else (w, h)
        if ow >= cw and oh >= ch:
            # Enlarging: the documented plain bilinear (torch's antialias=False) is the same filter.
            x, y = (crop[0], crop[1]) if crop else (0, 0)
            t = torch.from_numpy(rgb[y:y + ch, x:x + cw, :].astype(np.float64)).permute(2, 0, 1).unsqueeze(0)
            plain = F.interpolate(t, size=(oh, ow), mode="bilinear", align_corners=False)[0].permute(1, 2, 0).numpy()
            if np.abs(plain - ref).max() > 1e-9:
                print(f"FAIL {label}: antialias=True and plain bilinear differ by {np.abs(plain - ref).max()}")
                return 1
        if bad.any():
            i = tuple(np.argwhere(bad)[0])
            print(f"FAIL {label}: {int(bad.sum())} bytes differ, first at {i}: got {got[i]}, torch {ref[i]!r}")
            return 1
        print(f"ok   {label}: max |out - torch| = {np.abs(got - ref).max():.4f}")
    print(f"all {len(cases)} cases equal torch's rounded result ({ties} near-tie bytes)")
    # A crop outside the source is refused.
    r = subprocess.run([cli, os.path.join(work, "in.raw"), "8", "8", "24", "0", "4", "4", "5", "1", "3", "3",
                        os.path.join(work, "x.raw")], capture_output=True, text=True)
    if r.returncode != 1 or "crop" not in r.stderr:
        print("FAIL: a crop outside the source was not refused:", r.returncode, r.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
