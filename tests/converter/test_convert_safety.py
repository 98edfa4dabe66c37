"""lwit-convert never runs code from a checkpoint (torch.load weights_only=True), refuses a
pickled nn.Module by saying how to save a state_dict, checks -o before any work and refuses
options given twice. No fixture needed: the checkpoints are made here."""
import os
import pickle
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

import torch

from lwit import checkpoints, convert

TMP_ROOT = os.environ.get("LWIT_BUILD_DIR")
CONVERTER = Path(__file__).resolve().parents[2] / "converters" / "lwit-convert"


class MakesMarker:
    """Unpickling this calls os.system (the attack): it creates the file `path`."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (os.system, (f"touch '{self.path}'",))


def run(*args):
    return subprocess.run([str(CONVERTER), *map(str, args)], capture_output=True, text=True)


class MaliciousCheckpointTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(dir=TMP_ROOT)
        self.dir = Path(self.tmp.name)
        self.marker = self.dir / "MARKER"

    def tearDown(self):
        self.tmp.cleanup()

    def malicious(self):
        """{name: path}: the payload in a zip checkpoint, in a legacy one, and as the whole
        file (a bare pickle: the legacy reader's first object)."""
        payload = {"weight": torch.ones(2), "x": MakesMarker(self.marker)}
        paths = {"zip": self.dir / "zip.pth", "legacy": self.dir / "legacy.pth",
                 "bare pickle": self.dir / "bare.pth"}
        torch.save(payload, paths["zip"])
        torch.save(payload, paths["legacy"], _use_new_zipfile_serialization=False)
        paths["bare pickle"].write_bytes(pickle.dumps(MakesMarker(self.marker), protocol=2))
        return paths

    def assert_payload_is_live(self, path):
        """The file really is an attack: an unsafe torch.load (in a child process) runs it."""
        self.assertFalse(self.marker.exists())
        code = ("import sys, torch\n"
                "try:\n    torch.load(sys.argv[1], weights_only=False)\n"
                "except Exception:\n    pass\n")
        subprocess.run([sys.executable, "-c", code, str(path)], check=True)
        self.assertTrue(self.marker.exists(), f"{path}: the payload did not run under an unsafe load")
        self.marker.unlink()

    def test_load_never_runs_the_payload(self):
        for kind, path in self.malicious().items():
            with self.subTest(kind):
                self.assert_payload_is_live(path)
                with self.assertRaises(ValueError) as cm:
                    checkpoints.load(path)
                message = str(cm.exception)
                self.assertFalse(self.marker.exists(), f"{kind}: the payload ran")
                self.assertNotIn("\n", message)
                self.assertIn("refused: its pickle calls or builds posix.system", message)
                self.assertIn("no code from the file was run", message)

    def test_converter_never_runs_the_payload(self):
        """As --policy (read first; test_convert_cli has the --detector case, after a real policy)."""
        out = self.dir / "m.lwt"
        for kind, path in self.malicious().items():
            with self.subTest(kind):
                r = run("--policy", path, "--detector", self.dir / "absent.pth", "-o", out)
                self.assertEqual(r.returncode, 1, r.stderr)
                self.assertFalse(self.marker.exists(), f"{kind}: the payload ran")
                lines = r.stderr.splitlines()
                self.assertEqual(len(lines), 1, r.stderr)
                self.assertTrue(lines[0].startswith(f"lwit-convert: error: {path}: refused: "), r.stderr)
                self.assertFalse(out.exists())
                self.assertEqual([p.name for p in self.dir.iterdir() if p.name.endswith(".tmp")], [])

    def test_pickled_module_refused_with_the_fix(self):
        for new_format in (True, False):
            with self.subTest(zip=new_format):
                path = self.dir / f"module_{new_format}.pth"
                torch.save(torch.nn.Linear(2, 3), path, _use_new_zipfile_serialization=new_format)
                with self.assertRaises(ValueError) as cm:
                    checkpoints.load(path)
                message = str(cm.exception)
                self.assertIn("holds a pickled nn.Module (torch.nn.modules.linear.Linear)", message)
                self.assertIn("torch.save(model.state_dict(), path)", message)
                self.assertNotIn("\n", message)
                # Its state_dict, saved as the message says, is read.
                torch.save(torch.nn.Linear(2, 3).state_dict(), path, _use_new_zipfile_serialization=new_format)
                sd, _ = checkpoints.load(path)
                self.assertEqual(sorted(sd), ["bias", "weight"])

    def test_torchscript_refused(self):
        path = self.dir / "scripted.pt"
        torch.jit.save(torch.jit.script(torch.nn.Linear(2, 3)), path)
        with self.assertRaisesRegex(ValueError, "a TorchScript archive, not a state_dict"):
            checkpoints.load(path)

    def test_special_files_refused(self):
        with self.assertRaisesRegex(ValueError, "not a regular file"):
            checkpoints.load(self.dir)
        fifo = self.dir / "fifo.pth"
        os.mkfifo(fifo)
        with self.assertRaisesRegex(ValueError, "fifo.pth: not a regular file"):
            checkpoints.load(fifo)  # would block in open() otherwise

    def test_plain_values_beside_the_state_dict(self):
        """Strings, integers and lists of them (a vocabulary, an epoch) are read; a float is
        refused with what it is (torch 1.13's weights-only reader has no floats)."""
        path = self.dir / "wrapped.pth"
        torch.save({"model": {"w": torch.ones(1)}, "vocab": ["a", "b"], "epoch": 3}, path)
        sd, extras = checkpoints.load(path)
        self.assertEqual(sorted(sd), ["w"])
        self.assertEqual(extras, {"vocab": ["a", "b"], "epoch": 3})
        torch.save({"model": {"w": torch.ones(1)}, "lr": 0.1}, path)
        with self.assertRaisesRegex(ValueError, r"refused: it holds a value \(pickle BINFLOAT, a float\)"):
            checkpoints.load(path)


class OutputTest(unittest.TestCase):
    """convert.Output, the -o handling (test_convert_cli runs it end to end on the fixture)."""

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(dir=TMP_ROOT)
        self.dir = Path(self.tmp.name)

    def tearDown(self):
        self.tmp.cleanup()

    def leftovers(self):
        return sorted(p.name for p in self.dir.iterdir() if p.name.endswith(".tmp"))

    def test_symlink_replaced_not_followed(self):
        victim = self.dir / "victim"
        victim.write_bytes(b"not ours")
        link = self.dir / "m.lwt"
        link.symlink_to(victim)
        out = convert.Output(link)
        Path(out.temp).write_bytes(b"model")
        out.commit()
        self.assertFalse(link.is_symlink())
        self.assertEqual(link.read_bytes(), b"model")
        self.assertEqual(victim.read_bytes(), b"not ours")
        self.assertEqual(self.leftovers(), [])

    def test_failure_keeps_the_existing_file(self):
        existing = self.dir / "m.lwt"
        existing.write_bytes(b"not ours")
        existing.chmod(0o640)
        out = convert.Output(existing)
        self.assertEqual(Path(out.temp).parent, self.dir)
        Path(out.temp).write_bytes(b"half a mod")
        out.discard()
        self.assertEqual(existing.read_bytes(), b"not ours")
        self.assertEqual(self.leftovers(), [])
        # On success it is replaced, with its permissions kept.
        out = convert.Output(existing)
        Path(out.temp).write_bytes(b"model")
        out.commit()
        self.assertEqual(existing.read_bytes(), b"model")
        self.assertEqual(existing.stat().st_mode & 0o777, 0o640)

    def test_new_file_mode_follows_the_umask(self):
        old = os.umask(0o027)
        try:
            out = convert.Output(self.dir / "new.lwt")
        finally:
            os.umask(old)
        out.commit()
        self.assertEqual((self.dir / "new.lwt").stat().st_mode & 0o777, 0o640)


class CliArgumentsTest(unittest.TestCase):
    def test_options_given_twice_refused(self):
        cases = [["--detector", "a", "--detector", "b", "--policy", "p", "-o", "x"],
                 ["--det", "a", "--detector", "b", "--policy", "p", "-o", "x"],
                 ["--detector", "a", "--policy", "p", "-o", "x", "--output", "y"],
                 ["--detector", "a", "--policy", "p", "-o", "x", "--bn-eps", "0", "--bn-eps", "0"],
                 ["--detector", "a", "--policy", "p", "-o", "x", "--vocab", "v", "--vocab", "v"],
                 ["--detector", "a", "--policy", "p", "-o", "x", "--no-winograd-weights",
                  "--no-winograd-weights"]]
        for args in cases:
            with self.subTest(args=args):
                r = run(*args)
                self.assertEqual(r.returncode, 2, r.stderr)
                self.assertIn("given twice", r.stderr.splitlines()[-1])

    def test_output_checked_before_any_work(self):
        """A missing or unusable -o is the first error, before any checkpoint is opened
        (absent checkpoints here: reading them would be the error otherwise)."""
        with tempfile.TemporaryDirectory(dir=TMP_ROOT) as d:
            for out, message in [(Path(d) / "missing" / "m.lwt", "directory {} does not exist".format(Path(d) / "missing")),
                                 (Path(d), "it is a directory"),
                                 ("/dev/null", "not a regular file")]:
                with self.subTest(out=str(out)):
                    r = run("--detector", Path(d) / "absent_det.pth", "--policy", Path(d) / "absent_pol.pth", "-o", out)
                    self.assertEqual(r.returncode, 1, r.stderr)
                    self.assertEqual(r.stderr.strip(), f"lwit-convert: error: cannot write {out}: {message}")
                    self.assertEqual(r.stdout, "")


if __name__ == "__main__":
    unittest.main()
