"""Writer and reader of the lwit weight file. The byte layout is weights/FORMAT.md;
this module is its Python side (the C++ reader is weights/model_file.cpp)."""
import struct
import zlib

import numpy as np

from . import sizes
from .int8_scheme import pack_int8_rows4

MAGIC = b"LWITMODL"
VERSION = 1
HEADER_BYTES = 128
META_BYTES = 256
ENTRY_BYTES = 128
ALIGN = 64
NAME_BYTES = 64

DTYPES = {  # code: numpy dtype
    0: np.dtype("<f4"),
    1: np.dtype("i1"),
    2: np.dtype("u1"),
    3: np.dtype("<i4"),
    4: np.dtype("<u4"),
    5: np.dtype("<i2"),
}
DTYPE_CODES = {v: k for k, v in DTYPES.items()}

# Tensor layouts (FORMAT.md "Layouts"): the shape in the table is always the logical one.
LAYOUT_ROW_MAJOR = 0
LAYOUT_FC_PANELS = 1  # [out, in] as ceil(out/32) panels of [in][32], zero-padded rows
FC_PANEL_ROWS = 32
# [out, in, 3, 3] f32 stored as its Winograd F(4x4, 3x3) transform (36 padded planes): the
# companion `<conv>.weight_wf4` of a row-major conv weight.
LAYOUT_WINOGRAD_F4 = 2
WINOGRAD_F4_POINTS = 36
WINOGRAD_F4_POINT_PAD = 16  # winograd_detail::kPointPad
WINOGRAD_F4_SUFFIX = "_wf4"
# An i8 weight [out, ...] stored as `out` rows of K bytes, each zero-padded to a multiple of
# 4 (int8-rows4): the int8 GEMM's W operand (int8_scheme.pack_int8_rows4).
LAYOUT_INT8_ROWS4 = 4


def pack_fc_panels(w):
    """A 2-D [out, in] array in layout 1: shape (panels, in, 32), element (o, i) at
    [o // 32, i, o % 32], the rows of the last panel past out zero."""
    if w.ndim != 2:
        raise ValueError(f"layout {LAYOUT_FC_PANELS} (FC panels) needs a 2-D array, not {w.ndim}-D")
    rows, cols = w.shape
    panels = -(-rows // FC_PANEL_ROWS)
    padded = np.zeros((panels * FC_PANEL_ROWS, cols), dtype=w.dtype)
    padded[:rows] = w
    return np.ascontiguousarray(padded.reshape(panels, FC_PANEL_ROWS, cols).transpose(0, 2, 1))


def unpack_fc_panels(stored, shape, name="tensor"):
    """The [out, in] array back from its layout 1 storage (1-D or (panels, in, 32)); the
    padding rows must be zero."""
    rows, cols = shape
    panels = -(-rows // FC_PANEL_ROWS)
    if stored.size != panels * FC_PANEL_ROWS * cols:
        raise ValueError(f"{name}: {stored.size} elements stored, layout 1 of {list(shape)} needs "
                         f"{panels * FC_PANEL_ROWS * cols}")
    full = stored.reshape(panels, cols, FC_PANEL_ROWS).transpose(0, 2, 1).reshape(-1, cols)
    if np.any(full[rows:] != 0):
        raise ValueError(f"{name}: layout 1 padding rows are not zero")
    return np.ascontiguousarray(full[:rows])

def unpack_int8_rows4(stored, shape, name="tensor"):
    """The i8 array of logical shape `shape` back from its layout 4 storage; the row
    padding must be zero."""
    out = shape[0]
    k = int(np.prod(shape[1:], dtype=np.int64))
    row = (k + 3) // 4 * 4
    if stored.size != out * row:
        raise ValueError(f"{name}: {stored.size} bytes stored, layout 4 of {list(shape)} needs {out} x {row}")
    rows = stored.reshape(out, row)
    if np.any(rows[:, k:] != 0):
        raise ValueError(f"{name}: layout 4 row padding is not zero")
    return np.ascontiguousarray(rows[:, :k]).reshape(shape)


def _f32(x):
    return np.float32(x)


# The constants of Transforms<4>::filter (runtime/kernels/winograd_conv3x3.cpp), each a
# float expression evaluated in float there: -1.0f / 6.0f, 1.0f / 24.0f, ...
_QUARTER = _f32(0.25)
_MINUS_SIXTH = _f32(-1.0) / _f32(6.0)
_TWENTYFOURTH = _f32(1.0) / _f32(24.0)
_TWELFTH = _f32(1.0) / _f32(12.0)
_SIXTH = _f32(1.0) / _f32(6.0)


def _filter_f4(g0, g1, g2):
    """G applied to (g0, g1, g2) (float32 arrays): the 6 outputs, with the operations and
    their order of Transforms<4>::filter, every one rounded to float32 (no fused
    multiply-add: the C++ is compiled with -ffp-contract=off)."""
    s = g0 + g2
    return (_QUARTER * g0,
            _MINUS_SIXTH * (s + g1),
            _MINUS_SIXTH * (s - g1),
            (_TWENTYFOURTH * g0 + _TWELFTH * g1) + _SIXTH * g2,
            (_TWENTYFOURTH * g0 - _TWELFTH * g1) + _SIXTH * g2,
            g2)


def winograd_f4_planes(w):
    """U = G g G^T of every filter of a float32 [out, in, 3, 3]: (36, out, in), point
    xi = 6 r + c. Columns first (G g, over ky), then rows ((G g) G^T, over kx), as
    weight_filters<4> does, so the result is bit for bit the C++ one."""
    w = np.asarray(w)
    if w.dtype != np.float32 or w.ndim != 4 or w.shape[2:] != (3, 3):
        raise ValueError(f"layout {LAYOUT_WINOGRAD_F4} (winograd-f4) needs a float32 [out, in, 3, 3], "
                         f"not {w.dtype} {list(w.shape)}")
    g = [[np.ascontiguousarray(w[:, :, ky, kx]) for kx in range(3)] for ky in range(3)]
    # gt[r][kx] = (G g)[r, kx]: G over ky for each column kx.
    cols = [_filter_f4(g[0][kx], g[1][kx], g[2][kx]) for kx in range(3)]
    gt = [[cols[kx][r] for kx in range(3)] for r in range(6)]
    planes = []
    for r in range(6):
        planes.extend(_filter_f4(gt[r][0], gt[r][1], gt[r][2]))  # G over kx: points 6r .. 6r+5
    out = np.stack(planes)
    assert out.dtype == np.float32
    return out


def pack_winograd_f4(w):
    """A float32 [out, in, 3, 3] in layout 2, 1-D: the 36 planes [out][in] of
    winograd_f4_planes, each followed by WINOGRAD_F4_POINT_PAD zeros (what
    winograd_transform_weights(kWinogradTileF4, in, out, w, u) writes, padding zeroed)."""
    planes = winograd_f4_planes(w)
    stored = np.zeros((WINOGRAD_F4_POINTS, planes[0].size + WINOGRAD_F4_POINT_PAD), dtype=np.float32)
    stored[:, :planes[0].size] = planes.reshape(WINOGRAD_F4_POINTS, -1)
    return stored.reshape(-1)


def unpack_winograd_f4(stored, shape, name="tensor"):
    """The (36, out, in) planes of a layout 2 tensor of logical shape [out, in, 3, 3]; the
    padding must be zero."""
    if len(shape) != 4 or tuple(shape[2:]) != (3, 3):
        raise ValueError(f"{name}: layout 2 needs a logical shape [out, in, 3, 3], not {list(shape)}")
    out, inp = shape[0], shape[1]
    plane = out * inp + WINOGRAD_F4_POINT_PAD
    if stored.size != WINOGRAD_F4_POINTS * plane:
        raise ValueError(f"{name}: {stored.size} elements stored, layout 2 of {list(shape)} needs "
                         f"{WINOGRAD_F4_POINTS} x ({out} x {inp} + {WINOGRAD_F4_POINT_PAD})")
    rows = stored.reshape(WINOGRAD_F4_POINTS, plane)
    if np.any(rows[:, out * inp:] != 0):
        raise ValueError(f"{name}: layout 2 padding is not zero")
    return np.ascontiguousarray(rows[:, :out * inp].reshape(WINOGRAD_F4_POINTS, out, inp))


# Meta fields in file order: (name, struct code, count).
META_FIELDS = [
    ("d", "I", 1), ("N", "I", 1), ("K", "I", 1), ("F", "I", 1), ("E", "I", 1),
    ("H", "I", 1), ("W", "I", 1), ("C", "I", 1), ("NA", "I", 1), ("NO", "I", 1),
    ("L_max", "I", 1), ("T_max", "I", 1), ("V", "I", 1), ("pad", "I", 1),
    ("rpn_pre_nms_top_n", "I", 1), ("rpn_post_nms_top_n", "I", 1),
    ("rpn_nms_thresh", "f", 1), ("rpn_score_thresh", "f", 1),
    ("box_score_thresh", "f", 1), ("box_nms_thresh", "f", 1), ("mask_thresh", "f", 1),
    ("bn_eps", "f", 1), ("image_mean", "f", 3), ("image_std", "f", 3),
    ("quantization", "I", 1), ("contents", "I", 1),
]


def default_meta(vocab_size, bn_eps=1e-5, contents=3, quantization=0):
    """The meta block of SPEC's sizes and torchvision's default detector settings."""
    return {
        "d": sizes.D, "N": sizes.N, "K": sizes.K, "F": sizes.F, "E": sizes.E,
        "H": sizes.H, "W": sizes.W, "C": sizes.C, "NA": sizes.NA, "NO": sizes.NO,
        "L_max": sizes.L_MAX, "T_max": sizes.T_MAX, "V": vocab_size, "pad": sizes.PAD,
        "rpn_pre_nms_top_n": 1000, "rpn_post_nms_top_n": 1000,
        "rpn_nms_thresh": 0.7, "rpn_score_thresh": 0.0,
        "box_score_thresh": 0.05, "box_nms_thresh": 0.5, "mask_thresh": 0.5,
        "bn_eps": bn_eps, "image_mean": (0.485, 0.456, 0.406), "image_std": (0.229, 0.224, 0.225),
        "quantization": quantization, "contents": contents,
    }


def pack_meta(meta):
    out = b""
    for name, code, count in META_FIELDS:
        value = meta[name]
        values = list(value) if count > 1 else [value]
        assert len(values) == count, name
        out += struct.pack("<" + code * count, *values)
    assert len(out) <= META_BYTES
    return out + b"\0" * (META_BYTES - len(out))


def unpack_meta(raw):
    meta, pos = {}, 0
    for name, code, count in META_FIELDS:
        values = struct.unpack_from("<" + code * count, raw, pos)
        pos += 4 * count
        meta[name] = values if count > 1 else values[0]
    return meta


def string_list(name, strings):
    """The two tensors of a string list: meta.<name> (u8) and meta.<name>.offsets (u32)."""
    encoded = [s.encode("utf-8") for s in strings]
    offsets = np.zeros(len(encoded) + 1, dtype="<u4")
    offsets[1:] = np.cumsum([len(b) for b in encoded], dtype=np.int64)
    blob = np.frombuffer(b"".join(encoded), dtype=np.uint8).copy()
    return {f"meta.{name}": blob, f"meta.{name}.offsets": offsets}


def read_string_list(tensors, name):
    """The strings of meta.<name> (string_list's inverse), from read_lwt's tensors."""
    blob, offsets = bytes(tensors[f"meta.{name}"]), tensors[f"meta.{name}.offsets"]
    return [blob[offsets[i]:offsets[i + 1]].decode("utf-8") for i in range(len(offsets) - 1)]


def vocab_tensors(words):
    """meta.vocab, its offsets, and meta.vocab.sorted (indices sorted by the words' bytes)."""
    out = string_list("vocab", words)
    encoded = [w.encode("utf-8") for w in words]
    order = sorted(range(len(words)), key=lambda i: encoded[i])
    out["meta.vocab.sorted"] = np.asarray(order, dtype="<u4")
    return out


def _align(n):
    return (n + ALIGN - 1) // ALIGN * ALIGN


def write_lwt(path, meta, tensors, layouts=None, progress=None):
    """Write tensors ({name: numpy array}) and meta (dict as default_meta) to path.
    layouts: optional {name: layout code}; a tensor in LAYOUT_FC_PANELS is given logical
    (row-major [out, in]) and stored packed, one in LAYOUT_WINOGRAD_F4 is given as the conv
    weight [out, in, 3, 3] and stored as its transform, one in LAYOUT_INT8_ROWS4 is given as
    the i8 weight in its logical shape and stored as padded rows; other codes store the
    array as given.
    progress(i, n, name) is called per tensor."""
    layouts = layouts or {}
    unknown = sorted(set(layouts) - set(tensors))
    if unknown:
        raise ValueError("layouts given for absent tensors: " + ", ".join(unknown))
    names = sorted(tensors, key=lambda n: n.encode("ascii"))
    arrays, stored = [], []
    for name in names:
        raw = name.encode("ascii")
        if not 1 <= len(raw) < NAME_BYTES:
            raise ValueError(f"tensor name {name!r}: must be 1..{NAME_BYTES - 1} ASCII characters")
        a = np.asarray(tensors[name])
        dt = a.dtype.newbyteorder("<") if a.dtype.byteorder == ">" else a.dtype
        if a.dtype == np.float64:
            raise ValueError(f"tensor {name}: float64 is not a file dtype; convert to float32")
        if dt not in DTYPE_CODES:
            raise ValueError(f"tensor {name}: dtype {a.dtype} is not a file dtype")
        if a.ndim > 4:
            raise ValueError(f"tensor {name}: {a.ndim} dimensions, at most 4")
        arrays.append(np.asarray(a, dtype=dt, order="C"))  # keeps ndim 0 (ascontiguousarray would not)
        pack = {LAYOUT_FC_PANELS: pack_fc_panels,
                LAYOUT_WINOGRAD_F4: pack_winograd_f4,
                LAYOUT_INT8_ROWS4: pack_int8_rows4}.get(layouts.get(name, LAYOUT_ROW_MAJOR))
        if pack:
            try:
                stored.append(pack(arrays[-1]))
            except ValueError as e:
                raise ValueError(f"tensor {name}: {e}")
        else:
            stored.append(arrays[-1])

    meta_raw = pack_meta(meta)
    table_offset = _align(HEADER_BYTES + META_BYTES)
    data_offset = _align(table_offset + ENTRY_BYTES * len(names))
    offsets, pos = [], data_offset
    for data in stored:
        offsets.append(pos)
        pos = _align(pos + data.nbytes)
    file_bytes = pos

    table = bytearray()
    for name, a, data, off in zip(names, arrays, stored, offsets):
        shape = list(a.shape) + [0] * (4 - a.ndim)  # the logical shape, whatever the layout
        entry = struct.pack("<64sII4IQQII", name.encode("ascii"), DTYPE_CODES[a.dtype], a.ndim,
                            *shape, off, data.nbytes, zlib.crc32(data.tobytes()),
                            layouts.get(name, LAYOUT_ROW_MAJOR))
        table += entry + b"\0" * (ENTRY_BYTES - len(entry))

    header = struct.pack("<8sIIQQIIQIIQQI", MAGIC, VERSION, HEADER_BYTES, file_bytes,
                         HEADER_BYTES, META_BYTES, len(names), table_offset, ENTRY_BYTES,
                         zlib.crc32(meta_raw), data_offset, file_bytes - data_offset,
                         zlib.crc32(bytes(table)))
    header += b"\0" * (HEADER_BYTES - 4 - len(header))
    header += struct.pack("<I", zlib.crc32(header))
    assert len(header) == HEADER_BYTES

    with open(path, "wb") as f:
        f.write(header)
        f.write(meta_raw)
        f.write(b"\0" * (table_offset - HEADER_BYTES - META_BYTES))
        f.write(table)
        f.write(b"\0" * (data_offset - table_offset - len(table)))
        for i, (name, data, off) in enumerate(zip(names, stored, offsets)):
            assert f.tell() == off
            f.write(data.tobytes())
            f.write(b"\0" * (_align(off + data.nbytes) - off - data.nbytes))
            if progress:
                progress(i + 1, len(names), name)
    return file_bytes


def read_lwt(path, unpack=True):
    """Read a file written by write_lwt: (meta dict, {name: array}, {name: layout}).
    Layout 1 and 4 tensors come back row-major in their logical shape, layout 2 ones as
    their (36, out, in) transform planes (unpack=False: all three as stored, 1-D). Checks the structure and the checksums (the C++ reader is the thorough one)."""
    raw = open(path, "rb").read()
    (magic, version, header_bytes, file_bytes, meta_offset, meta_bytes, count, table_offset,
     entry_bytes, meta_crc, data_offset, data_bytes, table_crc) = struct.unpack_from(
        "<8sIIQQIIQIIQQI", raw, 0)
    if magic != MAGIC or version != VERSION:
        raise ValueError(f"{path}: not an lwit v{VERSION} file")
    if struct.unpack_from("<I", raw, 124)[0] != zlib.crc32(raw[:124]):
        raise ValueError(f"{path}: header checksum mismatch")
    if file_bytes != len(raw):
        raise ValueError(f"{path}: file_bytes {file_bytes} but the file has {len(raw)}")
    meta_raw = raw[meta_offset:meta_offset + meta_bytes]
    if zlib.crc32(meta_raw) != meta_crc:
        raise ValueError(f"{path}: meta checksum mismatch")
    table = raw[table_offset:table_offset + count * entry_bytes]
    if zlib.crc32(table) != table_crc:
        raise ValueError(f"{path}: table checksum mismatch")
    tensors, layouts = {}, {}
    for i in range(count):
        fields = struct.unpack_from("<64sII4IQQII", table, i * entry_bytes)
        name = fields[0].rstrip(b"\0").decode("ascii")
        dtype, ndim, shape, off, nbytes, crc, layout = (
            fields[1], fields[2], fields[3:3 + fields[2]], fields[7], fields[8], fields[9], fields[10])
        data = raw[off:off + nbytes]
        if zlib.crc32(data) != crc:
            raise ValueError(f"{path}: tensor {name} checksum mismatch")
        array = np.frombuffer(data, dtype=DTYPES[dtype])
        if layout == LAYOUT_FC_PANELS:
            if ndim != 2:
                raise ValueError(f"{path}: tensor {name}: layout 1 needs 2 dims, has {ndim}")
            tensors[name] = unpack_fc_panels(array, shape, f"{path}: tensor {name}") if unpack else array
        elif layout == LAYOUT_WINOGRAD_F4:
            tensors[name] = unpack_winograd_f4(array, shape, f"{path}: tensor {name}") if unpack else array
        elif layout == LAYOUT_INT8_ROWS4:
            tensors[name] = unpack_int8_rows4(array, shape, f"{path}: tensor {name}") if unpack else array
        else:
            tensors[name] = array.reshape(shape)
        layouts[name] = layout
    return unpack_meta(meta_raw), tensors, layouts


def metadata_tensors(vocab_words, class_names=None, actions=None, view_names=None):
    """The meta.* tensors every file holds (FORMAT.md "Names"), which the C++ reader
    validates at open: class, action and view names, action kinds, the vocabulary and
    its sorted index. Defaults: alfred/object_classes.txt, alfred/actions.txt, SPEC views."""
    classes = sizes.load_classes() if class_names is None else class_names
    acts = sizes.load_actions() if actions is None else actions
    views = sizes.VIEW_NAMES if view_names is None else view_names
    out = {}
    out.update(string_list("class_names", classes))
    out.update(string_list("action_names", [name for name, _ in acts]))
    out["meta.action_kinds"] = np.asarray([sizes.ACTION_KIND_CODES[k] for _, k in acts], dtype=np.uint8)
    out.update(string_list("view_names", views))
    out.update(vocab_tensors(vocab_words))
    return out
