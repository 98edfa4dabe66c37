"""lwit-convert: a detector checkpoint + a policy checkpoint → one .lwt weight file
(weights/FORMAT.md). SPEC section 6."""
import argparse
import os
import signal
import stat
import sys
import tempfile
import time

DESCRIPTION = """Convert a Mask R-CNN R50-FPN detector checkpoint (torchvision, either key-name
style, BatchNorm2d or FrozenBatchNorm2d) and an LWIT policy checkpoint into one lwit weight
file. Unknown, missing or mis-shaped tensors are refused by name."""

EPILOG = """By default the file also holds, for each 3x3 conv the runtime runs as Winograd F(4,3)
(14 of them: the stride-1 ResNet conv2s up to 256 wide and the three finest FPN layer
convs), its transformed weights (`<conv>.weight_wf4`, layout 2 of weights/FORMAT.md), so that
the runtime does not transform them on every call; they add about 84 MB (80.5 MiB) to the file.
--no-winograd-weights leaves them out: a smaller file, on which the runtime transforms those
weights per call (same results, bit for bit; ~17 ms more CPU per view, measured at 1 thread).
--quantize int8 --calibration EPISODE_DIR... writes the int8 detector (SPEC section 8;
weights/FORMAT.md "Quantisation"): every conv of the backbone, FPN, RPN 3x3 and mask head,
the mask deconvolution and box-head fc6/fc7 in s8 per output channel with u8 activations,
their scales chosen by running the fp32 model over every view of every image frame of the
episodes (--calibration-rule: percentile, the default, = 99.99th percentiles; max =
observed extremes; mse = least squared quantisation error), after an activation
equalisation that rescales the channels between consecutive layers (the fp32 function is
unchanged; converters/README.md), and the policy's vis_proj and seven LSTM cells (integer
cells, int16 state; weights/FORMAT.md "The int8 policy"), calibrated by running the fp32
policy over the episodes' texts on those views' detections."""


class _Once(argparse.Action):
    """Stores like "store" (nargs given) or "store_const" (nargs=0), and refuses an option
    given twice (under any of its spellings or abbreviations) instead of keeping the last."""

    def __call__(self, parser, namespace, values, option_string=None):
        given = getattr(namespace, "_given", None)
        if given is None:
            given = set()
            setattr(namespace, "_given", given)
        if self.dest in given:
            parser.error(f"{'/'.join(self.option_strings)} given twice")
        given.add(self.dest)
        setattr(namespace, self.dest, self.const if self.nargs == 0 else values)


def parse_args(argv):
    p = argparse.ArgumentParser(prog="lwit-convert", description=DESCRIPTION, epilog=EPILOG)
    p.register("action", "once", _Once)
    p.add_argument("--detector", action="once", required=True, metavar="DET.pth",
                   help="torchvision maskrcnn_resnet50_fpn checkpoint (num_classes=119)")
    p.add_argument("--policy", action="once", required=True, metavar="POLICY.pth",
                   help="LWIT policy state_dict (SPEC section 3 names), may hold 'vocab'")
    p.add_argument("--vocab", action="once", metavar="VOCAB.txt",
                   help="vocabulary, one word per line (default: the policy checkpoint's 'vocab')")
    p.add_argument("--bn-eps", action="once", type=float, default=1e-5, metavar="X",
                   help="BatchNorm eps used when folding (default 1e-5; 0 for checkpoints "
                        "trained with torchvision <= 0.7, e.g. the public ALFRED/MOCA detectors)")
    p.add_argument("--no-winograd-weights", dest="winograd_weights", action="once", nargs=0,
                   const=False, default=True,
                   help="leave out the pre-transformed Winograd weights (~84 MB smaller file; "
                        "the runtime then transforms them per call, same results)")
    p.add_argument("--quantize", action="once", metavar="int8",
                   help="int8 detector (needs --calibration; see below)")
    p.add_argument("--calibration", action="once", nargs="+", metavar="EPISODE_DIR",
                   help="episodes whose image frames calibrate the int8 activation scales")
    p.add_argument("--calibration-rule", action="once", metavar="RULE",
                   help="how activation ranges are chosen: percentile (default), max or mse")
    p.add_argument("-o", "--output", action="once", required=True, metavar="MODEL.lwt", help="the file to write")
    return p.parse_args(argv)


def read_vocab_file(path):
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except OSError as e:
        raise ValueError(f"vocab {path}: {e.strerror}")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ValueError(f"vocab {path}: not UTF-8 (byte {e.start})")
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    words = [l[:-1] if l.endswith("\r") else l for l in lines]
    return words


def check_vocab(words, what, rows):
    if not isinstance(words, (list, tuple)) or not all(isinstance(w, str) for w in words):
        raise ValueError(f"{what}: the vocabulary must be a list of strings")
    seen = {}
    for i, w in enumerate(words):
        if w == "":
            raise ValueError(f"{what}: word {i} is empty")
        if w in seen:
            raise ValueError(f"{what}: word {w!r} appears twice (indices {seen[w]} and {i})")
        seen[w] = i
    if len(words) != rows:
        raise ValueError(f"{what}: {len(words)} words, but policy emb_word.weight has {rows} rows")


class Output:
    """The file -o names, written as a temporary file in its directory and renamed over it
    once complete: a failed or interrupted conversion leaves whatever was at -o (which may
    not be ours) as it was, and never a partial model under that name."""

    def __init__(self, path):
        self.path = str(path)
        self.temp = None
        if not self.path or self.path.endswith(os.sep):
            raise ValueError(f"-o {self.path!r}: not a file name")
        directory = os.path.dirname(self.path) or "."
        if not os.path.isdir(directory):
            raise ValueError(f"cannot write {self.path}: directory {directory} does not exist")
        self.mode = 0o666 & ~_umask()
        try:
            st = os.lstat(self.path)
        except FileNotFoundError:
            st = None
        except OSError as e:
            raise ValueError(f"cannot write {self.path}: {e.strerror}")
        if st is not None:
            if stat.S_ISDIR(st.st_mode):
                raise ValueError(f"cannot write {self.path}: it is a directory")
            if not (stat.S_ISREG(st.st_mode) or stat.S_ISLNK(st.st_mode)):
                raise ValueError(f"cannot write {self.path}: not a regular file")
            if stat.S_ISREG(st.st_mode):
                if not os.access(self.path, os.W_OK):
                    raise ValueError(f"cannot write {self.path}: permission denied")
                self.mode = stat.S_IMODE(st.st_mode)
        try:
            fd, self.temp = tempfile.mkstemp(dir=directory, prefix=f".{os.path.basename(self.path)}.",
                                             suffix=".tmp")
            os.close(fd)
        except OSError as e:
            raise ValueError(f"cannot write {self.path}: {e.strerror}")

    def commit(self):
        try:
            with open(self.temp, "rb+") as f:
                os.fsync(f.fileno())  # the data is on disk before the name points at it
            os.chmod(self.temp, self.mode)
            os.replace(self.temp, self.path)  # a symlink at -o is replaced, not followed
        except OSError as e:
            raise ValueError(f"cannot write {self.path}: {e.strerror}")
        self.temp = None

    def discard(self):
        if self.temp is not None:
            try:
                os.remove(self.temp)
            except OSError:
                pass
            self.temp = None


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_quantize_args(args):
    """The --quantize / --calibration / --calibration-rule combinations (one-line errors)."""
    from .calibration_frames import RULES
    if args.quantize is not None and args.quantize != "int8":
        raise ValueError(f"--quantize {args.quantize!r}: unknown precision (the only one is int8)")
    if args.quantize and not args.calibration:
        raise ValueError("--quantize int8 needs --calibration EPISODE_DIR... (frames to choose the "
                         "activation scales)")
    if args.calibration and not args.quantize:
        raise ValueError("--calibration is only used with --quantize int8")
    if args.calibration_rule is not None:
        if not args.quantize:
            raise ValueError("--calibration-rule is only used with --quantize int8")
        if args.calibration_rule not in RULES:
            raise ValueError(f"--calibration-rule {args.calibration_rule!r}: unknown (one of "
                             f"{', '.join(RULES)})")


def convert(args, log):
    check_quantize_args(args)

    if not args.bn_eps >= 0.0:
        raise ValueError(f"--bn-eps {args.bn_eps}: must be >= 0")

    # The output first: a missing or unwritable place is reported before any work, by
    # creating the temporary file the model is written to (renamed over -o on success).
    output = Output(args.output)
    try:
        convert_into(args, output, log)
    except BaseException:
        output.discard()
        raise


def convert_into(args, output, log):
    t0 = time.time()
    views = None
    if args.quantize:  # every calibration frame is read and checked before the long work
        from .calibration_frames import calibration_views
        views = calibration_views(args.calibration, log=log)

    # Imported here, not at the top: torch takes seconds to import, and usage, -o and
    # calibration frame errors come before that.
    from . import checkpoints, lwt_format
    from .detector import detector_layouts, detector_tensors, winograd_f4_tensors
    from .policy import policy_tensors, vocab_size

    # The policy first: it is the smaller file, and the vocabulary errors are found early.
    pol_sd, pol_extras = checkpoints.load(args.policy)
    log(f"read {args.policy}: {len(pol_sd)} tensors"
        + (f", extra entries {sorted(pol_extras)}" if pol_extras else ""))
    rows = vocab_size(pol_sd)
    if args.vocab:
        vocab = read_vocab_file(args.vocab)
        what = f"vocab {args.vocab}"
        if "vocab" in pol_extras:
            log(f"using {args.vocab}, not the policy checkpoint's vocab")
    elif "vocab" in pol_extras:
        vocab, what = pol_extras["vocab"], f"{args.policy} 'vocab'"
    else:
        raise ValueError(f"no vocabulary: give --vocab VOCAB.txt ({args.policy} holds no 'vocab')")
    check_vocab(vocab, what, rows)
    log(f"vocabulary: {len(vocab)} words from {what}")
    tensors = policy_tensors(pol_sd, log=log)

    det_sd, _ = checkpoints.load(args.detector)
    log(f"read {args.detector}: {len(det_sd)} tensors")
    log(f"detector: checking names and shapes, folding BatchNorm (eps {args.bn_eps:g})")
    tensors.update(detector_tensors(det_sd, bn_eps=args.bn_eps, log=log))
    layouts = detector_layouts(winograd_weights=args.winograd_weights and not args.quantize)
    if args.quantize:
        tensors, int8_layouts = quantize(tensors, views, args.calibration_rule or "percentile", vocab, log)
        layouts = {k: v for k, v in layouts.items() if k not in int8_layouts}
        layouts.update(int8_layouts)
    elif args.winograd_weights:
        tensors.update(winograd_f4_tensors(tensors))
    tensors.update(lwt_format.metadata_tensors(vocab))

    meta = lwt_format.default_meta(len(vocab), bn_eps=args.bn_eps, contents=3,
                                   quantization=1 if args.quantize else 0)
    step = max(1, len(tensors) // 10)

    def progress(i, n, name):
        if i % step == 0 or i == n:
            log(f"  wrote {i}/{n} tensors")
    panels = sum(v == lwt_format.LAYOUT_FC_PANELS for v in layouts.values())
    winograd = sum(v == lwt_format.LAYOUT_WINOGRAD_F4 for v in layouts.values())
    int8 = sum(v == lwt_format.LAYOUT_INT8_ROWS4 for v in layouts.values())
    log(f"writing {args.output}: {len(tensors)} tensors, {panels} FC weights as "
        f"layout {lwt_format.LAYOUT_FC_PANELS} (32-row panels for the packed GEMM), "
        + (f"{winograd} Winograd F(4,3) companions as layout {lwt_format.LAYOUT_WINOGRAD_F4}"
           if winograd else "no Winograd companions" + ("" if args.quantize else " (--no-winograd-weights)"))
        + (f", {int8} int8 weights as layout {lwt_format.LAYOUT_INT8_ROWS4}" if int8 else ""))
    try:
        nbytes = lwt_format.write_lwt(output.temp, meta, tensors, layouts=layouts, progress=progress)
    except OSError as e:
        raise ValueError(f"cannot write {args.output}: {e.strerror}")
    output.commit()
    log(f"wrote {args.output}: {nbytes} bytes ({nbytes / 2**20:.1f} MiB), {len(tensors)} tensors, "
        f"V={len(vocab)}, bn_eps={args.bn_eps:g}, "
        f"{'int8 detector (' + (args.calibration_rule or 'percentile') + ' calibration) and policy' if args.quantize else 'fp32'}, "
        f"in {time.time() - t0:.1f} s")


def quantize(tensors, views, rule, vocab, log):
    """The int8 file's tensors from the fp32 ones: the int8 detector (quantize_detector) and
    the int8 policy's vis_proj and LSTM cells (quantize_policy), the activation scales
    calibrated on `views` by `rule` (the policy on the calibration episodes' texts and the
    fp32 detector's detections on those views); and {name: layout} of the int8 weights."""
    from . import quantize_detector as qd, quantize_policy as qp
    detections = []
    out, layouts = qd.calibrate_and_quantize(tensors, views, rule, log, detections=detections)
    log(f"int8: {len(layouts)} detector layers quantised (s8 weights per output channel, u8 activations)")
    episodes = calibration_episodes(views, detections)
    log(f"calibration: running the fp32 policy over {len(episodes)} episodes")
    cell_stats, vis, timesteps = qp.calibrate(qp.reference_model(tensors, vocab), vocab, episodes, log=log)
    log(f"calibration: {timesteps} policy timesteps observed")
    out, policy_layouts = qp.quantized_tensors(out, cell_stats, vis, qp.POLICY_RULE)
    layouts.update(policy_layouts)
    log(f"int8: policy vis_proj and {len(qp.cells())} LSTM cells quantised (s8 weights, u8 x and h, "
        f"int16 cell state; ranges by the {qp.POLICY_RULE} rule)")
    return out, layouts


def calibration_episodes(views, detections):
    """[(episode dir, goal, instructions, frames)] of the calibration views (labelled
    "<dir> frame <i> <view>", a frame's K views adjacent, calibration_frames' order) with
    each view's fp32 detections: the policy's calibration input."""
    import json
    from .sizes import K
    episodes = {}
    for i in range(0, len(views), K):
        directory = views[i][0].rsplit(" ", 3)[0]
        if directory not in episodes:
            with open(os.path.join(directory, "episode.json"), "rb") as f:
                doc = json.loads(f.read().decode("utf-8"))
            goal, instructions = doc.get("goal"), doc.get("instructions")
            if not isinstance(goal, str) or not isinstance(instructions, list) or \
                    not all(isinstance(t, str) for t in instructions):
                raise ValueError(f"{directory}/episode.json: no \"goal\" string and \"instructions\" "
                                 "list of strings (the policy's calibration needs them)")
            episodes[directory] = (directory, goal, instructions, [])
        episodes[directory][3].append(detections[i:i + K])
    return list(episodes.values())


class _Terminated(Exception):
    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


def _terminate(signum, frame):
    raise _Terminated(signum)


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)

    def log(msg):
        print(msg, flush=True)
    # SIGTERM unwinds like SIGINT, so that the temporary output is removed.
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        convert(args, log)
    except ValueError as e:
        print(f"lwit-convert: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("lwit-convert: interrupted: no model written", file=sys.stderr)
        return 128 + signal.SIGINT
    except _Terminated as e:
        print("lwit-convert: terminated: no model written", file=sys.stderr)
        return 128 + e.signum
    finally:
        signal.signal(signal.SIGTERM, previous)
    return 0
