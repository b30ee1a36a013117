"""Two stages of a lab on the fake board, run as a program (for the signal tests).

Usage: python run_stages.py OUT_DIR LAB [SECONDS [VOLTS_SCALE]].  The bench comes from
FAKE_QUANSER_BENCH (its faults may send this process a signal mid-stage).  Like a lab
run, it writes each stage's files as the stage ends and a results.json saying which
stages completed and which was cut, then exits with the interrupt's status (130, 143,
129).
"""

import io
import json
import sys
from pathlib import Path

import fakebench
import numpy as np

from flexlab.bench.procedures import run_stage
from flexlab.bench.prompt import Prompter
from flexlab.control import OpenLoop
from flexlab.rigs.hil import HILRig, default_wiring
from flexlab.rigs.loop import ExperimentInterrupted


def main(out: Path, lab: str, seconds: float = 1.0, scale: float = 1.0) -> int:
    bench = fakebench.current()
    prompter = Prompter(yes=True, stdout=io.StringIO(), responders=[bench.person])
    rig = HILRig(default_wiring(lab), host_clock=bench.host_clock, prompter=prompter)
    results = {"completed": [], "cut": None}
    try:
        for stage, volts in (("first", 0.5), ("second", 1.0)):
            n = int(round(seconds * 1000))
            run_stage(rig, OpenLoop(np.full(n, scale * volts)), stage=stage, duration_s=seconds,
                      prompter=prompter, out_dir=out, experiment="open_loop")
            results["completed"].append(stage)
    except ExperimentInterrupted as exc:
        results["cut"] = {"stage": exc.run.meta["stage"], "reason": exc.run.meta["stop_reason"],
                          "samples": int(exc.run.time.size)}
        (out / "results.json").write_text(json.dumps(results))
        return exc.exit_code
    (out / "results.json").write_text(json.dumps(results))
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]), sys.argv[2], *map(float, sys.argv[3:])))
