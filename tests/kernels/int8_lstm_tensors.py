"""An integer LSTM cell's file tensors (lwit.int8_lstm.Int8LstmCell.tensors, FORMAT.md
"Integer LSTM") survive a weight file (lwt_format.write_lwt / read_lwt, the weights in
layout 4) and give back a cell whose steps equal the original's code for code; a cell
shift outside [8, 15] in a file is refused by name."""
import sys
import tempfile
from pathlib import Path

import numpy as np

from lwit import lwt_format
from lwit.int8_layers import Activation
from lwit.int8_lstm import Int8LstmCell

NAMES = ("adec.lstm", "adec.lstm.weight_ih", "adec.lstm.weight_hh", "adec.lstm.bias_hh")


def main():
    rng = np.random.default_rng(5)
    I, H = 37, 19
    w = [rng.uniform(-0.4, 0.4, s).astype(np.float32) for s in ((4 * H, I), (4 * H, H), 4 * H, 4 * H)]
    q = Int8LstmCell(*w, Activation.from_range(-1.0, 3.0), Activation.from_range(-0.8, 0.9), 13)
    tensors, layouts = q.tensors(*NAMES)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "cell.lwt"
        lwt_format.write_lwt(path, lwt_format.default_meta(1, contents=2, quantization=1), tensors, layouts)
        _, back, back_layouts = lwt_format.read_lwt(path)
    assert back_layouts[NAMES[1]] == lwt_format.LAYOUT_INT8_ROWS4, back_layouts[NAMES[1]]
    assert set(back) == set(tensors), sorted(set(back) ^ set(tensors))
    r = Int8LstmCell.from_tensors(back, *NAMES)
    xs = rng.integers(0, 256, (5, I)).astype(np.uint8)
    h0, c0 = rng.integers(0, 256, H).astype(np.uint8), rng.integers(-30000, 30000, H)
    for a, b in zip(q.sequence(xs, h0, c0), r.sequence(xs, h0, c0)):
        assert np.array_equal(a, b)
    assert np.array_equal(q.step(None, h0, c0)[0], r.step(None, h0, c0)[0])
    back["adec.lstm.cell.shift"] = np.array([16], np.int32)
    try:
        Int8LstmCell.from_tensors(back, *NAMES)
        raise AssertionError("a cell shift of 16 was accepted")
    except ValueError as e:
        assert "adec.lstm.cell.shift" in str(e), e
    print(f"int8 LSTM cell tensors: {len(tensors)} tensors round-trip through a weight file; steps equal")
    return 0


if __name__ == "__main__":
    sys.exit(main())
