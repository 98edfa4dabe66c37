"""Writes the small weight files of the reader tests into $LWIT_FIXTURES_DIR/weights/
with the Python writer (converters/lwit/lwt_format.py), the other side of the C++ reader.

small.lwt is a valid file with every dtype and rank and the standard meta lists; the
bad_*.lwt files are valid containers (the writer computes every checksum) whose
content breaks one reader rule each, named in the file name. The C++ tests mutate
small.lwt in memory for everything the writer cannot produce (truncation, bit flips,
bad offsets)."""
import os
import sys
from pathlib import Path

import numpy as np

from lwit import int8_layers, lwt_format, sizes

VOCAB = ["<<pad>>", "<<seg>>", "<<goal>>", "<<unk>>", "the", "apple", "put", "knife",
         "a", "tomato", "\u00fcber", "a1"]


def small_tensors(vocab=VOCAB):
    """Tensors of small.lwt: values are simple functions of the index, so the C++ test
    can check that it reads what was written."""
    t = lwt_format.metadata_tensors(vocab)
    t["detector.backbone.body.conv1.weight"] = np.arange(4 * 3 * 2 * 2, dtype=np.float32).reshape(4, 3, 2, 2) * 0.5
    t["detector.backbone.body.conv1.bias"] = np.array([1.0, -2.0, 3.5, 0.25], dtype=np.float32)
    t["policy.adec.out.weight"] = np.ones((12, 8), dtype=np.float32)  # deliberately not [13,512]
    t["policy.scalar"] = np.array(7.0, dtype=np.float32)  # ndim 0
    t["test.i8"] = (np.arange(15, dtype=np.int64) - 7).astype(np.int8).reshape(3, 5)
    t["test.i16"] = (np.arange(7, dtype=np.int64) * -1000).astype(np.int16)
    t["test.i32"] = np.array([[1, -1], [2 ** 31 - 1, -2 ** 31]], dtype=np.int32)
    t["test.u32"] = np.array([0, 1, 2 ** 32 - 1], dtype=np.uint32)
    t["test.packed"] = np.zeros((2, 2), dtype=np.float32)  # written with layout 3
    # Layout 1 (FC panels): element (o, i) = 10 o + i, stored as one zero-padded panel.
    t["test.fc_panels"] = (10 * np.arange(5)[:, None] + np.arange(3)[None, :]).astype(np.float32)
    t["test.u8_4d"] = (np.arange(2 * 3 * 4 * 5) % 251).astype(np.uint8).reshape(2, 3, 4, 5)
    # Layout 2 (Winograd F(4,3)): a 3x3 conv weight [2, 3, 3, 3] row-major and its companion,
    # stored transformed as 36 planes of 2 x 3 + 16 floats.
    w = ((np.arange(2 * 3 * 9) % 7) - 3).astype(np.float32).reshape(2, 3, 3, 3) * np.float32(0.375)
    t["test.conv3x3.weight"] = w
    t["test.conv3x3.weight_wf4"] = w
    t.update(quantized_layer())
    return t


def quantized_layer(**changes):
    """An int8 layer's tensors (FORMAT.md "Quantisation"): an i8 weight [2, 3, 2, 2] in layout
    4 (K = 12, so its rows need no padding and the writer stores it as is), its per-channel
    scales, multipliers and shifts, and the input's and output's scale and zero point;
    `changes` replaces some by name suffix (the bad_*.lwt files)."""
    q = {
        "test.q.weight": ((np.arange(24) % 255) - 127).astype(np.int8).reshape(2, 3, 2, 2),
        "test.q.weight.scale": np.array([0.01, 0.02], dtype=np.float32),
        "test.q.weight.multiplier": np.array([1 << 30, 2 ** 31 - 1], dtype=np.int32),
        "test.q.weight.shift": np.array([1, 62], dtype=np.int32),
        "test.q.input_scale": np.array([0.05], dtype=np.float32),
        "test.q.input_zero_point": np.array([0], dtype=np.int32),
        "test.q.output_scale": np.array([0.1], dtype=np.float32),
        "test.q.output_zero_point": np.array([255], dtype=np.int32),
    }
    for suffix, value in changes.items():
        q["test.q." + suffix.replace("__", ".")] = value
    return q


def int8_code(o, k):
    """The s8 code of element (o, k) of int8_layer.lwt's weight: each row reaches 127."""
    return 127 if k == 0 else (o * 27 + k) * 37 % 255 - 127


def int8_layer_file(out_dir):
    """int8_layer.lwt: a file of the converter's int8 writer (int8_layers.layer_tensors, meta
    quantization 1): a conv [5, 3, 3, 3] (K = 27, rows padded to 28 in layout 4) whose
    weights are exactly code(o, k) x 0.01 (o + 1), with a residual input."""
    codes = np.array([[int8_code(o, k) for k in range(27)] for o in range(5)], np.float64)
    w = (codes * (0.01 * (np.arange(5)[:, None] + 1))).astype(np.float32).reshape(5, 3, 3, 3)
    b = np.array([0.5, -0.25, 0.0, 1.0, -2.0], np.float32)
    t, layouts = int8_layers.layer_tensors("detector.test.conv", w, b, int8_layers.Activation(0.02, 3),
                                           int8_layers.Activation(0.05, 0),
                                           residual=int8_layers.Activation(0.1, 7))
    t.update(lwt_format.metadata_tensors(VOCAB))
    path = out_dir / "int8_layer.lwt"
    lwt_format.write_lwt(path, lwt_format.default_meta(len(VOCAB), quantization=1), t, layouts=layouts)
    lwt_format.read_lwt(path)
    return path


def write(out_dir, name, tensors, meta=None):
    meta = meta or lwt_format.default_meta(len(VOCAB))
    path = out_dir / name
    lwt_format.write_lwt(path, meta, tensors, layouts={"test.packed": 3, "test.fc_panels": 1,
                                                         "test.conv3x3.weight_wf4": 2,
                                                         "test.q.weight": 4})
    # The Python reader checks the writer's checksums: both sides agree on them.
    lwt_format.read_lwt(path)
    return path


def bad_files():
    """{file name: tensors} of files that break one rule of the string lists each."""
    out = {}
    t = small_tensors()
    t.update(lwt_format.string_list("class_names", sizes.load_classes()[:-1]))
    out["bad_class_count.lwt"] = t

    t = small_tensors()
    t["meta.action_kinds"] = t["meta.action_kinds"].copy()
    t["meta.action_kinds"][3] = 3
    out["bad_action_kind.lwt"] = t

    t = small_tensors()
    t["meta.action_kinds"] = t["meta.action_kinds"].copy()
    t["meta.action_kinds"][12] = 1
    out["bad_complete_kind.lwt"] = t

    t = small_tensors()
    t["meta.action_kinds"] = t["meta.action_kinds"].astype(np.uint32)
    out["bad_action_kinds_dtype.lwt"] = t

    acts = sizes.load_actions()
    t = small_tensors()
    t.update(lwt_format.string_list("action_names", [acts[12][0]] + [n for n, _ in acts[1:12]] + [acts[0][0]]))
    out["bad_complete_not_last.lwt"] = t

    t = small_tensors()
    t.update(lwt_format.string_list("view_names", ["center", "right", "left", "up", "down"]))
    out["bad_view_order.lwt"] = t

    # A name with a newline and a non-ASCII byte: the message stays one line.
    t = small_tensors()
    t.update(lwt_format.string_list("view_names", ["center", "le\nft\u00e9", "right", "up", "down"]))
    out["bad_view_control_bytes.lwt"] = t

    t = small_tensors()
    del t["meta.view_names.offsets"]
    out["bad_missing_view_offsets.lwt"] = t

    t = small_tensors()
    s = t["meta.vocab.sorted"].copy()
    s[[2, 3]] = s[[3, 2]]
    t["meta.vocab.sorted"] = s
    out["bad_vocab_unsorted.lwt"] = t

    t = small_tensors()
    s = t["meta.vocab.sorted"].copy()
    s[5] = len(VOCAB)
    t["meta.vocab.sorted"] = s
    out["bad_vocab_index.lwt"] = t

    t = small_tensors()
    s = t["meta.vocab.sorted"].copy()
    s[5] = s[4]
    t["meta.vocab.sorted"] = s
    out["bad_vocab_repeat.lwt"] = t

    t = small_tensors(VOCAB[:-1] + ["knife"])  # a word twice
    out["bad_vocab_duplicate.lwt"] = t

    t = small_tensors()
    t["meta.vocab.sorted"] = t["meta.vocab.sorted"][:-1].copy()
    out["bad_vocab_sorted_count.lwt"] = t

    t = small_tensors()
    o = t["meta.class_names.offsets"].copy()
    o[5], o[6] = o[6], o[5]
    t["meta.class_names.offsets"] = o
    out["bad_offsets_decreasing.lwt"] = t

    t = small_tensors()
    o = t["meta.class_names.offsets"].copy()
    o[-1] += 1
    t["meta.class_names.offsets"] = o
    out["bad_offsets_end.lwt"] = t

    t = small_tensors()
    o = t["meta.view_names.offsets"].copy()
    o[0] = 1
    t["meta.view_names.offsets"] = o
    out["bad_offsets_start.lwt"] = t

    t = small_tensors()
    t["meta.view_names.offsets"] = t["meta.view_names.offsets"].astype(np.int32)
    out["bad_offsets_dtype.lwt"] = t

    # Quantisation parameters outside their rules (FORMAT.md "Quantisation").
    f32, i32 = np.float32, np.int32
    for name, change in {
        "bad_scale_zero.lwt": {"weight__scale": np.array([0.01, 0.0], dtype=f32)},
        "bad_scale_negative.lwt": {"weight__scale": np.array([-0.01, 0.02], dtype=f32)},
        "bad_scale_nan.lwt": {"input_scale": np.array([np.nan], dtype=f32)},
        "bad_scale_inf.lwt": {"output_scale": np.array([np.inf], dtype=f32)},
        "bad_scale_dtype.lwt": {"input_scale": np.array([1], dtype=i32)},
        "bad_multiplier.lwt": {"weight__multiplier": np.array([-1, 5], dtype=i32)},
        "bad_shift.lwt": {"weight__shift": np.array([1, 63], dtype=i32)},
        "bad_zero_point.lwt": {"input_zero_point": np.array([256], dtype=i32)},
    }.items():
        t = small_tensors()
        t.update(quantized_layer(**change))
        out[name] = t
    return out


def main():
    out_dir = Path(os.environ["LWIT_FIXTURES_DIR"]) / "weights"
    out_dir.mkdir(parents=True, exist_ok=True)
    write(out_dir, "small.lwt", small_tensors())
    # Same tensors, V in meta not matching the vocabulary.
    write(out_dir, "bad_meta_v.lwt", small_tensors(), lwt_format.default_meta(len(VOCAB) + 1))
    # A size of another build (the writer computes a valid meta checksum).
    meta = lwt_format.default_meta(len(VOCAB))
    meta["d"] = 256
    write(out_dir, "bad_size_d.lwt", small_tensors(), meta)
    for name, tensors in bad_files().items():
        write(out_dir, name, tensors)
    int8_layer_file(out_dir)
    print(f"wrote {len(bad_files()) + 4} files to {out_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
