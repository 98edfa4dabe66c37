"""Reading PyTorch checkpoints: a state_dict, or a dict holding one under `model` or
`state_dict` (possibly beside other entries such as `vocab`).

A checkpoint is a pickle, and unpickling may call any Python function the file names
(os.system included). So checkpoints, zip or legacy format, are read with
torch.load(weights_only=True), which only rebuilds tensors, dicts, lists, tuples, strings,
integers, booleans and None and refuses any other class or function before calling it:
converting never runs code from the file. There is no unsafe mode. A pickled
nn.Module (or any other object) is refused with the way to save its state_dict."""
import os
import pickle
import pickletools
import re
import stat
import zipfile

import torch

SAVE_STATE_DICT = "torch.save(model.state_dict(), path)"

# What torch 1.13's weights-only reader refuses, as it words it (after "WeightsUnpickler error: ").
_UNSUPPORTED_CLASS = re.compile(r"Unsupported class (\S+)")
_UNSUPPORTED_OPERAND = re.compile(r"Unsupported operand (\d+)")


def _one_line(text):
    return " ".join(str(text).split())


def _check_regular_file(path):
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file")
    except OSError as e:
        raise ValueError(f"{path}: {e.strerror}")
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"{path}: not a regular file")


def _container(path):
    """'zip' (torch >= 1.6 format), 'torchscript' (a zip holding constants.pkl), 'legacy'
    (a pickle: torch.save(..., _use_new_zipfile_serialization=False)) or None."""
    with open(path, "rb") as f:
        head = f.read(4)
    if head == b"PK\x03\x04":
        try:
            with zipfile.ZipFile(path) as z:
                names = z.namelist()
        except (zipfile.BadZipFile, OSError, ValueError):
            return "zip"  # damaged: torch.load says how
        return "torchscript" if any(n.split("/", 1)[-1] == "constants.pkl" for n in names) else "zip"
    return "legacy" if head[:1] == pickle.PROTO else None


def _refusal(path, error):
    """The one-line reason for a checkpoint the weights-only reader refused."""
    detail = _one_line(error).split("WeightsUnpickler error: ", 1)[-1]
    m = _UNSUPPORTED_CLASS.search(detail)
    if m:
        name = m.group(1)
        if name.startswith("torch.nn.modules.") or name.startswith("torchvision.models."):
            return (f"{path}: holds a pickled nn.Module ({name}): lwit-convert reads tensors only "
                    f"and never runs code from a checkpoint; save its state_dict instead: {SAVE_STATE_DICT}")
        return (f"{path}: refused: its pickle calls or builds {name}, and lwit-convert reads tensors, "
                f"dicts, lists, strings and integers only (no code from the file was run); "
                f"save the state_dict alone: {SAVE_STATE_DICT}")
    m = _UNSUPPORTED_OPERAND.search(detail)
    if m:
        code = int(m.group(1))
        op = pickletools.code2op.get(chr(code)) if code < 256 else None
        name = op.name if op else f"opcode {code}"
        value = ", a float" if name == "BINFLOAT" else ""
        return (f"{path}: refused: it holds a value (pickle {name}{value}) that lwit-convert's "
                f"tensors-only read does not take (torch.load weights_only=True: tensors, dicts, lists, "
                f"strings and integers); save the state_dict alone: {SAVE_STATE_DICT}")
    return f"{path}: not a PyTorch checkpoint of tensors ({detail})"


def load(path):
    """(state_dict, extras): the tensors with any leading `module.` stripped, and the
    wrapper's other entries ({} for a bare state_dict). Never runs code from the file."""
    _check_regular_file(path)
    kind = _container(path)
    if kind is None:
        raise ValueError(f"{path}: not a PyTorch checkpoint (neither a zip archive nor a pickle)")
    if kind == "torchscript":
        raise ValueError(f"{path}: a TorchScript archive, not a state_dict; save the state_dict: "
                         f"{SAVE_STATE_DICT}")
    try:
        obj = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as e:
        raise ValueError(_refusal(path, e))
    except Exception as e:  # torch raises many types for a file that is not a checkpoint
        raise ValueError(f"{path}: not a PyTorch checkpoint ({type(e).__name__}: {_one_line(e)})")
    return unwrap(obj, str(path))


def unwrap(obj, what):
    extras = {}
    if isinstance(obj, dict):
        for key in ("model", "state_dict"):
            inner = obj.get(key)
            if isinstance(inner, dict):
                extras = {k: v for k, v in obj.items() if k != key}
                obj = inner
                break
    if not isinstance(obj, dict) or not obj:
        raise ValueError(f"{what}: holds no state_dict (expected a dict of tensors, "
                         f"or one under 'model' or 'state_dict')")
    state = {}
    for key, value in obj.items():
        if not isinstance(key, str):
            raise ValueError(f"{what}: key {key!r} is not a string")
        if not torch.is_tensor(value):
            raise ValueError(f"{what}: entry {key} is a {type(value).__name__}, not a tensor")
        name = key[len("module."):] if key.startswith("module.") else key
        if name in state:
            raise ValueError(f"{what}: {key} and {name} name the same tensor")
        state[name] = value
    return state, extras
