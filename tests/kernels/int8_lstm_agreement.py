"""The integer LSTM scheme (lwit.int8_lstm) against the fp32 torch LSTMCell on the fixture
policy's own inputs (lwit.int8_lstm_agreement): prints the relative L2 error of h after 1
and after 20 steps per cell, and fails if one exceeds MAX_ERROR. Measured at the scheme's
introduction: 0.010-0.050 (h's codes step by about 1/128 of its range)."""
import sys

from lwit.int8_lstm_agreement import measure

MAX_ERROR = 0.06


def main():
    bad = []
    for name, r in measure().items():
        print(f"{name} (I={r['input']}, H={r['hidden']}, cell_shift={r['cell_shift']}): h relative error "
              f"after 1 step {r['after_1']:.4f}, after {r['steps']} steps {r['after_20']:.4f}, "
              f"median one-step {r['one_step_median']:.4f} ({r['calls']} calls)")
        if r["steps"] < 20:
            bad.append(f"{name}: only {r['steps']} steps")
        bad += [f"{name}: {k} {r[k]:.4f} > {MAX_ERROR}" for k in ("after_1", "after_20", "one_step_median")
                if r[k] > MAX_ERROR]
    for b in bad:
        print("FAIL", b)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
