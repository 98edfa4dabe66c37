"""lwit: the LWIT household-robot agent (Mask R-CNN R50-FPN over 5 views + an LSTM policy),
run by lwit's C++ runtime.

    import lwit
    agent = lwit.Agent("model.lwt", threads=2)
    unknown = agent.begin_episode("Put a clean mug in the coffee machine.",
                                  ["Go to the sink.", "Pick up the mug.", ...])
    r = agent.step([center, left, right, up, down])   # 300x300x3 uint8 RGB arrays
    if not r.done:
        print(r.action, r.object, r.score, r.box)     # r.mask: 300x300 bool, or None

Results are StepResult objects: read their fields as attributes (r.action), not r["action"].
Errors raise ValueError (bad arguments, frames, detections or model file), RuntimeError (a
call the agent's state does not allow: closed, no episode, episode done), TypeError (an
argument of the wrong kind) or OSError (the model file cannot be read); exceptions made from
a lwit status carry lwit's one-line message and its code's name as `e.code`.
"""
import dataclasses
import os
from typing import List, Optional, Sequence

from . import _lwit

H, W = _lwit.H, _lwit.W  # frame size the agent takes
K = _lwit.K              # views per step
N = _lwit.N              # detections kept per view
F = _lwit.F              # detector feature size
VIEWS = ("center", "left", "right", "up", "down")  # the view order of step() and step_detections()

__all__ = ["Agent", "StepResult", "Timestep", "VIEWS", "H", "W", "K", "N", "F"]


@dataclasses.dataclass(frozen=True)
class Timestep:
    """One policy timestep (the fields of a lwit-run trace.jsonl record)."""
    t: int                   # timestep of the episode (0, 1, ...)
    instr: int               # index of the instruction being followed
    action: str              # argmax of p_action (COMPLETE included)
    action_index: int
    mask_det: int            # center detection chosen by the mask decoder, or -1
    p_action: "numpy.ndarray"        # (13,) float32: the 12 robot actions + COMPLETE
    p_instr_action: "numpy.ndarray"  # (12,) float32
    p_instr_object: "numpy.ndarray"  # (119,) float32
    view_gate: "numpy.ndarray"       # (5,) float32
    p_mask: "numpy.ndarray"          # float32 per valid center detection (empty: not run)


@dataclasses.dataclass(frozen=True)
class StepResult:
    """What one step returns (numpy arrays are the caller's copies).

    done: the episode finished in this step (no robot action: action is None).
    action / action_index: the robot action's name (Agent.action_names) and index.
    manipulation: the action is a manipulation (it acts on an object).
    For a manipulation with a center-view detection (else None):
      object (class name), label (class index), detection (index into detections[0]),
      score, box (float32 [x1, y1, x2, y2], frame pixels), and mask: (H, W) bool, present
      when the detector ran (step) or center_masks were given (step_detections).
    p_action: (13,) float32 action probabilities of the timestep that chose the action.
    timesteps: every policy timestep of this step (COMPLETEs first), as Timestep.
    detections: per view (VIEWS order) a dict of numpy arrays: boxes (n, 4) float32,
      labels (n,) int64, scores (n,) float32, features (n, 1024) float32.
    """
    done: bool
    action: Optional[str]
    action_index: int
    manipulation: bool
    object: Optional[str]
    label: Optional[int]
    detection: Optional[int]
    score: Optional[float]
    box: Optional["numpy.ndarray"]
    mask: Optional["numpy.ndarray"]
    p_action: Optional["numpy.ndarray"]
    timesteps: List[Timestep]
    detections: List[dict]


def _result(d):
    d["timesteps"] = [Timestep(**t) for t in d["timesteps"]]
    return StepResult(**d)


class Agent(_lwit.Agent):
    """The agent of one robot: Agent(model_path, threads=2).

    Maps the weight file read-only (never copied; it is checked once, all of it), allocates
    the agent's workspace (115.7 MiB, lwit::kAgentConcurrentWorkspaceBytes; pages the run
    never touches stay unallocated) and a pool of `threads` threads (1: the calling thread
    only; 0: all cores). Results are identical for any thread count. One call at a time
    per agent (calls from several Python threads wait for each other); step() and
    step_detections() release the GIL while the agent runs. close() (or a with block)
    frees everything; any later call raises RuntimeError.
    """

    def __init__(self, model_path, threads: int = 2):
        super().__init__(os.fspath(model_path), threads)

    def begin_episode(self, goal: str, instructions: Sequence[str]):
        """Starts an episode: the goal and its step-by-step instructions (1..32 strings).
        Returns the words of them that are not in the model's vocabulary (read as the unknown
        word), goal first, as a list of str (at most the first 64)."""
        return super().begin_episode(goal, list(instructions))

    def step(self, frames, format: str = "RGB8") -> StepResult:
        """One robot step from the five camera views, in VIEWS order (center, left, right,
        up, down): a sequence of five (300, 300, 3) uint8 numpy arrays, or one
        (5, 300, 300, 3) array; format "RGB8" or "BGR8" (or "RGBA8"/"BGRA8" with 4 channels).
        A frame whose pixels are packed within its rows (C-contiguous, or a crop of a larger
        image) is read in place (no copy); other layouts are packed into a buffer first."""
        return _result(super().step(frames, format))

    def step_detections(self, views, center_masks=None) -> StepResult:
        """One robot step from your own detector ("bring your own perception"): views is a
        sequence of five mappings (VIEWS order), each with numpy-convertible
        features (n, 1024), boxes (n, 4) [x1, y1, x2, y2], scores (n,) (floating point,
        used as float32) and labels (n,) (integers 1..118), 0 <= n <= 32.
        center_masks: None, or (n_center, 300, 300) mask probabilities of the center view's
        detections; with them a manipulation's mask is probability > 0.5 of the chosen one."""
        return _result(super().step_detections(views, center_masks))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __repr__(self):
        state = "closed" if self.closed else f"threads={self.threads}"
        return f"lwit.Agent({self.model_path!r}, {state})"
