"""The converter's policy side, vocabulary handling and checkpoint unwrapping (no fixture:
random state dicts with the SPEC section 3 names)."""
import tempfile
import unittest
from pathlib import Path

import torch

from lwit import checkpoints, convert
from lwit.policy import policy_tensors
from lwit.policy_names import policy_shapes

V = 7


def random_policy(vocab_size=V, seed=0):
    g = torch.Generator().manual_seed(seed)
    return {k: torch.randn(s, generator=g) for k, s in policy_shapes(vocab_size).items()}


class PolicyTest(unittest.TestCase):
    def refusal(self, sd):
        with self.assertRaises(ValueError) as cm:
            policy_tensors(sd)
        return str(cm.exception)

    def test_tensors_are_copied_exactly(self):
        sd = random_policy()
        out = policy_tensors(sd)
        self.assertEqual(set(out), {"policy." + k for k in sd})
        for k, t in sd.items():
            self.assertEqual(out["policy." + k].dtype.str, "<f4")
            self.assertTrue((out["policy." + k] == t.numpy()).all(), k)

    def test_float64_is_stored_as_float32(self):
        sd = {k: t.double() for k, t in random_policy().items()}
        out = policy_tensors(sd)
        self.assertTrue((out["policy.hatt.gate_weight"] == sd["hatt.gate_weight"].float().numpy()).all())

    def test_refuses_misshaped(self):
        sd = random_policy()
        sd["adec.out.weight"] = torch.zeros(12, 512)
        self.assertEqual(self.refusal(sd),
                         "policy: tensor adec.out.weight has shape (12, 512), expected (13, 512)")

    def test_refuses_unknown(self):
        sd = random_policy()
        sd["adec.extra.weight"] = torch.zeros(2)
        self.assertEqual(self.refusal(sd), "policy: unexpected tensor adec.extra.weight")

    def test_refuses_missing(self):
        sd = random_policy()
        del sd["mdec.bilinear"]
        self.assertEqual(self.refusal(sd), "policy: missing tensor mdec.bilinear")
        del sd["emb_word.weight"]
        self.assertEqual(self.refusal(sd), "policy: missing tensor emb_word.weight")

    def test_vocabulary_size_follows_the_embedding(self):
        sd = random_policy(vocab_size=11)
        self.assertEqual(policy_tensors(sd)["policy.emb_word.weight"].shape, (11, 300))


class VocabTest(unittest.TestCase):
    def test_file_one_word_per_line(self):
        with tempfile.TemporaryDirectory() as d:
            p = Path(d) / "vocab.txt"
            p.write_bytes("<<pad>>\nthe\r\ncafé\nmug\n".encode("utf-8"))
            self.assertEqual(convert.read_vocab_file(p), ["<<pad>>", "the", "café", "mug"])
            p.write_bytes(b"a\nb")  # no final newline
            self.assertEqual(convert.read_vocab_file(p), ["a", "b"])
            p.write_bytes(b"a\n\xff\n")
            with self.assertRaisesRegex(ValueError, "not UTF-8"):
                convert.read_vocab_file(p)

    def test_checks(self):
        convert.check_vocab(["a", "b"], "v", 2)
        with self.assertRaisesRegex(ValueError, r"v: 2 words, but policy emb_word.weight has 3 rows"):
            convert.check_vocab(["a", "b"], "v", 3)
        with self.assertRaisesRegex(ValueError, "word 1 is empty"):
            convert.check_vocab(["a", ""], "v", 2)
        with self.assertRaisesRegex(ValueError, r"word 'a' appears twice \(indices 0 and 2\)"):
            convert.check_vocab(["a", "b", "a"], "v", 3)


class CheckpointTest(unittest.TestCase):
    def roundtrip(self, obj):
        with tempfile.TemporaryDirectory() as d:
            torch.save(obj, Path(d) / "c.pth")
            return checkpoints.load(Path(d) / "c.pth")

    def test_wrappers_and_prefix(self):
        t = {"a.weight": torch.ones(2), "b": torch.zeros(1)}
        for obj, extras in [(t, {}), ({"model": t, "vocab": ["x"]}, {"vocab": ["x"]}),
                            ({"state_dict": t, "epoch": 1}, {"epoch": 1}),
                            ({"module." + k: v for k, v in t.items()}, {})]:
            sd, ex = self.roundtrip(obj)
            self.assertEqual(sorted(sd), ["a.weight", "b"])
            self.assertEqual(ex, extras)

    def test_module_refused(self):
        """A pickled nn.Module would need its classes' code run: refused (test_convert_safety)."""
        with self.assertRaisesRegex(ValueError, r"holds a pickled nn.Module .* save its state_dict instead"):
            self.roundtrip(torch.nn.Linear(2, 3))

    def test_refusals(self):
        with self.assertRaisesRegex(ValueError, "holds no state_dict"):
            self.roundtrip([1, 2])
        with self.assertRaisesRegex(ValueError, "entry step is a int, not a tensor"):
            self.roundtrip({"w": torch.ones(1), "step": 3})
        with self.assertRaisesRegex(ValueError, "no such file"):
            checkpoints.load("/nonexistent/x.pth")
        with tempfile.TemporaryDirectory() as d:
            (Path(d) / "bad.pth").write_text("not a checkpoint")
            with self.assertRaisesRegex(ValueError, "not a PyTorch checkpoint"):
                checkpoints.load(Path(d) / "bad.pth")


if __name__ == "__main__":
    unittest.main()
