"""``flexlab rig init`` and ``flexlab rig check``: a real bench's wiring file, and its check.

* ``rig init --lab L [--out FILE] [--board B] [--amplifier A]`` writes the lab's default
  wiring as a commented TOML file (never over an existing file);
* ``rig check --lab L --wiring FILE`` guides the person through a short check of the
  bench (sensors at rest, each part moved by hand, a small motor voltage, the ruler
  calibrations) and writes the corrections to the file, the previous one kept beside
  it.  Exit 0 when the bench and the file agree, 1 when a mismatch is found (or a
  correction was not written, ``--no-update``), 2 for bad input; a stop signal exits
  with 130, 143 or 129.  ``--out DIR`` keeps the check's records (an output folder).
"""

from __future__ import annotations

import sys

from flexlab.cli.common import (
    EXIT_INTERRUPTED,
    add_bench_options,
    add_command_group,
    emit,
    kept_in,
    load_responders,
)

#: Exit status of a check that found a mismatch (the bench and the file disagree).
EXIT_MISMATCH = 1


def cmd_init(args) -> int:
    """Write the default wiring of a lab's bench."""
    from flexlab.labs.registry import get_lab
    from flexlab.rigs.hil import default_wiring, rig_init

    lab = get_lab(args.lab)
    path = rig_init(lab.id, args.out, board=args.board, amplifier=args.amplifier)
    w = default_wiring(lab.id, board=args.board, amplifier=args.amplifier)
    text = (f"wrote {path}: the {lab.title} bench on a {w.board.title} '{w.board_identifier}' "
            f"with a {w.amplifier.model} (gain {w.amplifier.gain:g}); edit it, then check it "
            f"on the bench with 'flexlab rig check --lab {lab.id} --wiring {path}'")
    emit(args, {"lab": lab.id, "path": str(path), "wiring": w.to_dict()}, text)
    return 0


def cmd_check(args) -> int:
    """Check a bench against its wiring file, with the person's help."""
    from flexlab.bench.prompt import Prompter
    from flexlab.bench.session import LabBench
    from flexlab.labs.registry import get_lab
    from flexlab.report.outputs import OutputFolder
    from flexlab.rigs.hil import load_wiring, rig_check
    from flexlab.rigs.hil.board import import_hardware
    from flexlab.rigs.interrupts import interruption, stop_signals

    lab = get_lab(args.lab)
    wiring = load_wiring(args.wiring, lab=lab.id)
    import_hardware()
    prompter = Prompter(yes=args.yes, responders=load_responders(args.responder))
    folder = None
    if args.out is not None:
        folder = OutputFolder(args.out, lab=lab.id, required_bytes=2_000_000)
        folder.check()
    try:
        with stop_signals(mode="raise"):
            if folder is None:
                report = rig_check(wiring, prompter=prompter, path=args.wiring,
                                   update=not args.no_update, calibrate=not args.no_calibrate)
            else:
                with folder:
                    bench = LabBench(prompter=prompter, on_stage=folder.stage_written,
                                     on_partial=folder.partial_written,
                                     stream=folder.stream_file)
                    report = rig_check(wiring, prompter=prompter, path=args.wiring,
                                       update=not args.no_update,
                                       calibrate=not args.no_calibrate, bench=bench)
                    folder.write_results({"kind": "rig check", **report.to_dict()})
    except KeyboardInterrupt as exc:
        kept = "" if folder is None else f"; {kept_in(folder)}"
        print(f"flexlab: {interruption(exc)}; motor at 0 V; the wiring file was not changed"
              f"{kept}", file=sys.stderr)
        return getattr(exc, "exit_code", EXIT_INTERRUPTED)
    lines = report.lines()
    unwritten = args.no_update and report.after != report.before
    if unwritten:
        lines.append(f"--no-update: the corrections above were not written to {args.wiring}")
    emit(args, {**report.to_dict(), "written": not unwritten}, "\n".join(lines))
    return 0 if report.passed and not unwritten else EXIT_MISMATCH


def add_parsers(sub) -> None:
    """Register ``rig init`` and ``rig check``."""
    rsub = add_command_group(sub, "rig", help="a real Quanser bench: its wiring file (init) and "
                             "a guided check of it (check); see docs/hardware.md",
                             dest="action", metavar="ACTION")

    ip = rsub.add_parser("init", help="write the default wiring file of a lab's bench")
    ip.add_argument("--lab", required=True, help="lab id (see 'flexlab labs')")
    ip.add_argument("--out", metavar="FILE", help="the file to write (default "
                    "wiring-<lab>.toml here; an existing file is never replaced)")
    ip.add_argument("--board", default="q2_usb", help="the HIL board: q2_usb (default), "
                    "q8_usb or qpid_e")
    ip.add_argument("--amplifier", default="VoltPAQ-X1", help="the power amplifier, for its "
                    "gain and enable lines: VoltPAQ-X1 (default, gain 1), VoltPAQ-X2, "
                    "VoltPAQ-X4 or UPM (gain 3)")
    ip.add_argument("--json", action="store_true", help="print one JSON object")
    ip.set_defaults(func=cmd_init)

    cp = rsub.add_parser("check", help="check a bench against its wiring file, step by step "
                         "(the person moves the parts; +1 V on the motor; the ruler)")
    cp.add_argument("--lab", required=True, help="lab id (see 'flexlab labs')")
    cp.add_argument("--wiring", required=True, metavar="FILE", help="the wiring file ('flexlab "
                    "rig init' writes one); corrected in place, the previous one kept")
    cp.add_argument("--no-update", action="store_true", help="report the corrections without "
                    "writing them (the check then fails if there are any)")
    cp.add_argument("--no-calibrate", action="store_true", help="skip the ruler calibrations "
                    "(the gauge's constant; the load cart's encoder)")
    cp.add_argument("--out", metavar="DIR", help="keep the check's records in this output "
                    "folder (data/ and results.json)")
    add_bench_options(cp, what="check")
    cp.add_argument("--json", action="store_true", help="print one JSON object")
    cp.set_defaults(func=cmd_check)
