"""lwit-convert end to end (fixture model_ref): the fixture's model.lwt read back against
its checkpoints, a conversion of the other checkpoint styles, and the CLI's refusals."""
import os
import resource
import subprocess
import tempfile
import unittest
from pathlib import Path

import numpy as np
import torch

from lwit import detector as det
from lwit import lwt_format, sizes
from test_convert_safety import MakesMarker

FIX = Path(os.environ["LWIT_FIXTURES_DIR"]) / "model"
TMP_ROOT = os.environ.get("LWIT_BUILD_DIR")
CONVERTER = Path(__file__).resolve().parents[2] / "converters" / "lwit-convert"


_CHECKPOINTS = {}


def fixture_checkpoints():
    """(detector state_dict, policy state_dict, vocab) of the model fixture, read once."""
    if not _CHECKPOINTS:
        _CHECKPOINTS["det"] = torch.load(FIX / "detector.pth", weights_only=True)
        _CHECKPOINTS["pol"] = torch.load(FIX / "policy.pth", weights_only=True)
        _CHECKPOINTS["vocab"] = (FIX / "vocab.txt").read_text(encoding="utf-8").splitlines()
    return _CHECKPOINTS["det"], _CHECKPOINTS["pol"], _CHECKPOINTS["vocab"]


def run(*args, preexec_fn=None):
    return subprocess.run([str(CONVERTER), *map(str, args)], capture_output=True, text=True,
                          preexec_fn=preexec_fn)


def strings(tensors, name):
    blob, offsets = tensors[f"meta.{name}"].tobytes(), tensors[f"meta.{name}.offsets"]
    return [blob[offsets[i]:offsets[i + 1]].decode("utf-8") for i in range(len(offsets) - 1)]


def fold_independently(sd, conv, bn, eps):
    """The folded conv, computed here in float64 with the BN formula spelled out."""
    w = sd[f"{conv}.weight"].double()
    gamma, beta = sd[f"{bn}.weight"].double(), sd[f"{bn}.bias"].double()
    mean, var = sd[f"{bn}.running_mean"].double(), sd[f"{bn}.running_var"].double()
    inv = gamma / torch.sqrt(var + eps)
    return (w * inv[:, None, None, None]).float().numpy(), (beta - mean * inv).float().numpy()


class FixtureModelTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.meta, cls.tensors, cls.layouts = lwt_format.read_lwt(FIX / "model.lwt")
        cls.det, cls.pol, cls.vocab = fixture_checkpoints()

    def test_meta(self):
        m = self.meta
        self.assertEqual((m["d"], m["N"], m["K"], m["F"], m["E"], m["C"], m["NA"], m["NO"]),
                         (512, 32, 5, 1024, 300, 119, 12, 119))
        self.assertEqual((m["H"], m["W"], m["pad"], m["L_max"], m["T_max"]), (300, 300, 320, 32, 96))
        self.assertEqual(m["V"], len(self.vocab))
        self.assertEqual(m["contents"], 3)
        self.assertEqual(m["quantization"], 0)
        self.assertAlmostEqual(m["bn_eps"], 1e-5, places=10)
        self.assertEqual((m["rpn_pre_nms_top_n"], m["rpn_post_nms_top_n"]), (1000, 1000))
        self.assertAlmostEqual(m["box_score_thresh"], 0.05, places=7)
        # The box head's FC weights in layout 1 (FC panels), the Winograd F(4,3) companions in
        # layout 2, everything else row-major.
        companions = [det.winograd_f4_name(c) for c in det.WINOGRAD_F4_CONVS]
        self.assertEqual(len(companions), 14)
        self.assertEqual(sorted(k for k, v in self.layouts.items() if v != 0),
                         sorted(list(det.FC_PANEL_TENSORS) + companions))
        self.assertTrue(all(self.layouts[k] == lwt_format.LAYOUT_FC_PANELS for k in det.FC_PANEL_TENSORS))
        self.assertTrue(all(self.layouts[k] == lwt_format.LAYOUT_WINOGRAD_F4 for k in companions))

    def test_winograd_companions(self):
        """Each companion is the transform of the conv's weight as the file holds it (the C++
        side checks it bit for bit against winograd_transform_weights: test_winograd_weights),
        with the conv's logical shape and zero padding; every name fits the table."""
        _, raw, _ = lwt_format.read_lwt(FIX / "model.lwt", unpack=False)
        for conv in det.WINOGRAD_F4_CONVS:
            name = det.winograd_f4_name(conv)
            self.assertLess(len(name), lwt_format.NAME_BYTES, name)
            w = self.tensors[f"{conv}.weight"]
            self.assertEqual(w.shape[2:], (3, 3), name)
            self.assertEqual(raw[name].tobytes(), lwt_format.pack_winograd_f4(w).tobytes(), name)
            np.testing.assert_array_equal(self.tensors[name], lwt_format.winograd_f4_planes(w), err_msg=name)

    def test_fc_panels_as_stored(self):
        """The stored bytes of each layout 1 weight against the checkpoint, through FORMAT.md's
        element formula (not through lwt_format's unpacking, which test_every_tensor uses)."""
        _, raw, _ = lwt_format.read_lwt(FIX / "model.lwt", unpack=False)
        for name in det.FC_PANEL_TENSORS:
            w = self.det[name[len("detector."):]].numpy()
            rows, cols = w.shape
            flat = raw[name]
            self.assertEqual(flat.size, -(-rows // 32) * 32 * cols, name)
            o, i = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
            index = ((o // 32) * cols + i) * 32 + o % 32
            self.assertTrue((flat[index] == w).all(), name)
            padding = np.ones(flat.size, dtype=bool)
            padding[index.reshape(-1)] = False
            self.assertTrue((flat[padding] == 0).all(), name)

    def test_string_lists(self):
        t = self.tensors
        self.assertEqual(strings(t, "class_names"), sizes.load_classes())
        actions = sizes.load_actions()
        self.assertEqual(strings(t, "action_names"), [a for a, _ in actions])
        self.assertEqual(list(t["meta.action_kinds"]), [sizes.ACTION_KIND_CODES[k] for _, k in actions])
        self.assertEqual(strings(t, "view_names"), sizes.VIEW_NAMES)
        self.assertEqual(strings(t, "vocab"), self.vocab)
        words = [w.encode("utf-8") for w in self.vocab]
        order = list(t["meta.vocab.sorted"])
        self.assertEqual([words[i] for i in order], sorted(words))

    def test_every_tensor(self):
        _, pairs = det.reference_layout()
        bn_of = dict(pairs)
        bns = set(bn_of.values())
        seen = set()
        for key, value in self.det.items():
            prefix, leaf = key.rsplit(".", 1)
            if prefix in bns:
                self.assertNotIn("detector." + key, self.tensors)
                continue
            name = "detector." + key
            got = self.tensors[name]
            if prefix in bn_of:
                w, b = fold_independently(self.det, prefix, bn_of[prefix], 1e-5)
                np.testing.assert_allclose(got, w, rtol=1e-6, atol=1e-7 * np.abs(w).max(), err_msg=name)
                np.testing.assert_allclose(self.tensors[name[:-len("weight")] + "bias"], b,
                                           rtol=1e-6, atol=1e-7 * np.abs(b).max(), err_msg=name)
                seen.add(name[:-len("weight")] + "bias")
            else:
                self.assertTrue((got == value.numpy()).all(), name)
            seen.add(name)
        for key, value in self.pol.items():
            name = "policy." + key
            self.assertTrue((self.tensors[name] == value.numpy()).all(), name)
            seen.add(name)
        companions = {det.winograd_f4_name(c) for c in det.WINOGRAD_F4_CONVS}
        self.assertEqual(sorted(k for k in self.tensors if not k.startswith("meta.") and k not in companions),
                         sorted(seen))
        for name, a in self.tensors.items():
            if not name.startswith("meta."):
                self.assertEqual(a.dtype.str, "<f4", name)


class CliTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(dir=TMP_ROOT)
        cls.dir = Path(cls.tmp.name)
        cls.det_sd, cls.pol_sd, cls.vocab = fixture_checkpoints()

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def save(self, name, obj):
        path = self.dir / name
        torch.save(obj, path)
        return path

    def refused(self, result, message, out=None):
        self.assertEqual(result.returncode, 1, result.stdout + result.stderr)
        self.assertIn(message, result.stderr)
        self.assertTrue(result.stderr.startswith("lwit-convert: error: "), result.stderr)
        if out is not None:
            self.assertFalse(out.exists(), "no file is written on an error")

    def test_other_styles_eps_zero(self):
        """Old key names, `module.`, a `model` wrapper, FrozenBatchNorm2d tensors, a policy
        under `state_dict` with its `vocab`, --bn-eps 0, and --no-winograd-weights (no
        layout 2 companions, everything else as usual)."""
        frozen = det.build_detector(frozen_bn=True)
        frozen.load_state_dict(self.det_sd)
        renames = {"backbone.fpn.inner_blocks.2.0.weight": "backbone.fpn.inner_blocks.2.weight",
                   "rpn.head.conv.0.0.bias": "rpn.head.conv.bias",
                   "roi_heads.mask_head.3.0.weight": "roi_heads.mask_head.mask_fcn4.weight"}
        det_sd = {"module." + renames.get(k, k): v for k, v in frozen.state_dict().items()}
        det_path = self.save("det_old.pth", {"model": det_sd, "epoch": 12})
        pol_path = self.save("pol_wrapped.pth", {"state_dict": self.pol_sd, "vocab": self.vocab})
        # -o is a symlink: it is replaced by the model, and the file it pointed at is untouched.
        victim = self.dir / "victim"
        victim.write_bytes(b"not ours")
        out = self.dir / "other.lwt"
        out.symlink_to(victim)
        r = run("--detector", det_path, "--policy", pol_path, "--bn-eps", "0", "--no-winograd-weights", "-o", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertFalse(out.is_symlink())
        self.assertEqual(victim.read_bytes(), b"not ours")
        self.assertEqual([p.name for p in self.dir.iterdir() if p.name.endswith(".tmp")], [])
        self.assertIn("no Winograd companions (--no-winograd-weights)", r.stdout)
        self.assertIn(f"vocabulary: {len(self.vocab)} words", r.stdout)
        self.assertIn("53 BatchNorms folded (eps 0)", r.stdout)
        self.assertIn(f"wrote {out}", r.stdout)
        meta, tensors, layouts = lwt_format.read_lwt(out)
        self.assertEqual(meta["bn_eps"], 0.0)
        self.assertEqual(sorted(k for k, v in layouts.items() if v != 0), sorted(det.FC_PANEL_TENSORS))
        self.assertFalse([k for k in tensors if k.endswith(lwt_format.WINOGRAD_F4_SUFFIX)])
        self.assertEqual(len(tensors), len(self.tensors_of_fixture()) - len(det.WINOGRAD_F4_CONVS))
        want = det.detector_tensors(self.det_sd, bn_eps=0.0)
        _, pairs = det.reference_layout()
        conv, bn = pairs[7]
        w, b = fold_independently(self.det_sd, conv, bn, 0.0)
        np.testing.assert_allclose(tensors[f"detector.{conv}.weight"], w, rtol=1e-6, atol=1e-7 * np.abs(w).max())
        np.testing.assert_allclose(tensors[f"detector.{conv}.bias"], b, rtol=1e-6, atol=1e-7 * np.abs(b).max())
        for name, a in want.items():
            self.assertTrue((tensors[name] == a).all(), name)
        for k, v in self.pol_sd.items():
            self.assertTrue((tensors["policy." + k] == v.numpy()).all(), k)
        self.assertEqual(strings(tensors, "vocab"), self.vocab)

    def test_failed_write_keeps_the_existing_file(self):
        """A write that fails (here: a 1 MiB file size limit, as a full disk would) is one
        line, exit 1, and leaves the file that was at -o as it was, with no temporary file."""
        out = self.dir / "limited" / "m.lwt"
        out.parent.mkdir()
        out.write_bytes(b"not ours")

        def limit_file_size():
            resource.setrlimit(resource.RLIMIT_FSIZE, (2**20, 2**20))
        r = run("--detector", FIX / "detector.pth", "--policy", FIX / "policy.pth",
                "--vocab", FIX / "vocab.txt", "-o", out, preexec_fn=limit_file_size)
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertEqual(r.stderr, f"lwit-convert: error: cannot write {out}: File too large\n")
        self.assertEqual(out.read_bytes(), b"not ours")
        self.assertEqual(sorted(p.name for p in out.parent.iterdir()), ["m.lwt"])

    def test_malicious_detector_not_run(self):
        """A detector checkpoint whose pickle calls os.system, read after the real policy:
        refused, and the command is not run (test_convert_safety has the policy case)."""
        marker = self.dir / "MARKER"
        det_path = self.save("det_evil.pth", {"model": {"w": torch.ones(1)}, "x": MakesMarker(marker)})
        out = self.dir / "evil.lwt"
        r = run("--detector", det_path, "--policy", FIX / "policy.pth", "--vocab", FIX / "vocab.txt", "-o", out)
        self.refused(r, f"{det_path}: refused: its pickle calls or builds posix.system", out)
        self.assertIn(f"read {FIX / 'policy.pth'}", r.stdout)
        self.assertFalse(marker.exists(), "the payload ran")

    def tensors_of_fixture(self):
        return lwt_format.read_lwt(FIX / "model.lwt", unpack=False)[1]

    def test_help(self):
        r = run("--help")
        self.assertEqual(r.returncode, 0)
        self.assertIn("--no-winograd-weights", r.stdout)
        self.assertIn("about 84 MB", " ".join(r.stdout.split()))
        self.assertIn("--calibration-rule", r.stdout)  # --quantize int8: test_convert_int8.py

    def test_missing_vocab(self):
        out = self.dir / "nv.lwt"
        r = run("--detector", FIX / "detector.pth", "--policy", FIX / "policy.pth", "-o", out)
        self.refused(r, "no vocabulary: give --vocab VOCAB.txt", out)

    def test_vocab_length_mismatch(self):
        short = self.dir / "short.txt"
        short.write_text("\n".join(self.vocab[:-1]) + "\n")
        out = self.dir / "vm.lwt"
        r = run("--detector", FIX / "detector.pth", "--policy", FIX / "policy.pth",
                "--vocab", short, "-o", out)
        self.refused(r, f"{len(self.vocab) - 1} words, but policy emb_word.weight has "
                     f"{len(self.vocab)} rows", out)

    def test_refuses_bad_tensors_by_name(self):
        pol = dict(self.pol_sd)
        pol["adec.out.weight"] = torch.zeros(12, 512)
        pol_path = self.save("pol_bad.pth", pol)
        out = self.dir / "bad.lwt"
        r = run("--detector", FIX / "detector.pth", "--policy", pol_path,
                "--vocab", FIX / "vocab.txt", "-o", out)
        self.refused(r, "policy: tensor adec.out.weight has shape (12, 512), expected (13, 512)", out)

        det_sd = dict(self.det_sd)
        det_sd["roi_heads.foo.weight"] = torch.zeros(1)
        det_path = self.save("det_bad.pth", det_sd)
        r = run("--detector", det_path, "--policy", FIX / "policy.pth",
                "--vocab", FIX / "vocab.txt", "-o", out)
        self.refused(r, "detector: unexpected tensor roi_heads.foo.weight", out)


if __name__ == "__main__":
    unittest.main()
