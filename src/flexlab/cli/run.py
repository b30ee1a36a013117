"""``flexlab run LAB``: a whole lab, written to an output folder as it is measured.

On a real rig (``--rig quanser [--wiring FILE] [--yes]``) everything that can be
refused is refused before the first experiment (the SDK, the wiring file, a standard
input no one can answer at); the person is asked before every stage that moves the
motor or needs a hand; each stage's data are written when it ends and streamed to
``data/`` while it runs.  A run cut short by Ctrl-C, SIGTERM or SIGHUP (exit 130, 143,
129), by a rig failure or a missed deadline (one line, exit 2) leaves the stages that
ended, the samples of the stage that was cut and a ``results.json`` that names it.
"""

from __future__ import annotations

import sys
from typing import Any

from flexlab.cli.common import (
    EXIT_INTERRUPTED,
    EXIT_USAGE,
    add_bench_options,
    add_common,
    emit,
    kept_in,
    load_lab,
    load_responders,
    parse_numbers,
    parse_poles,
)
from flexlab.cli.report import add_report_options, report_options_of
from flexlab.errors import DesignError, FlexlabError, SpecificationError

#: Design options of ``run`` -> the configuration field each sets and its parser.
_DESIGN_OPTIONS = (
    ("--q", "q", lambda t: tuple(parse_numbers(t, "--q"))),
    ("--r", "r", lambda t: _one_number(t, "--r")),
    ("--lqi-q", "lqi_q", lambda t: tuple(parse_numbers(t, "--lqi-q"))),
    ("--lqi-r", "lqi_r", lambda t: _one_number(t, "--lqi-r")),
    ("--poles", "poles", lambda t: tuple(parse_poles(t, "--poles"))),
    ("--zeta", "zeta", lambda t: _one_number(t, "--zeta")),
    ("--wn", "wn", lambda t: _one_number(t, "--wn")),
    ("--extra-poles", "extra_poles", lambda t: tuple(p.real for p in
                                                     parse_poles(t, "--extra-poles"))),
    ("--integrator", "integrator", str),
)


def _slew(text: str) -> float | None:
    if text.strip().lower() == "none":
        return None
    value = _one_number(text, "--slew")
    if not value > 0:
        raise SpecificationError(f"--slew is the rate limiter's slew per second on the unit "
                                 f"wave, positive (the workbooks' 100), or 'none' for a plain "
                                 f"square wave; got {text}")
    return value


#: Experiment settings of ``run`` -> the configuration field each sets and its parser.
_SETTING_OPTIONS = (
    ("--slew", "slew_per_s", _slew),
    ("--band-rule", "band_rule", str),
    ("--estimator", "estimator", str),
)


def _one_number(text: str, option: str) -> float:
    values = parse_numbers(text, option)
    if len(values) != 1:
        raise DesignError(f"{option} takes one number; got {len(values)}: {text}")
    return values[0]


def _design_options(args, lab) -> dict[str, Any]:
    """The design options given on the command line, for a lab whose configuration has them.

    A lab is given only the options its configuration has: ``--q`` for a pole-placement
    lab is an error that says how that lab designs its gain.
    """
    options: dict[str, Any] = {}
    fields = set(lab.config_fields())
    for flag, name, parse in _DESIGN_OPTIONS:
        text = getattr(args, name)
        if text is None:
            continue
        if name not in fields:
            hint = ("try other poles with --poles or --zeta/--wn/--extra-poles"
                    if "poles" in fields else "set its LQR weights with --q and --r")
            raise DesignError(f"{lab.id} takes no {flag}: it designs its gain by "
                              f"{lab.design_method}, with no integrator option ({hint})"
                              if name == "integrator" else
                              f"{lab.id} takes no {flag}: it designs its gain by "
                              f"{lab.design_method} ({hint})")
        options[name] = parse(text)
    for flag, name, parse in _SETTING_OPTIONS:
        text = getattr(args, name)
        if text is None:
            continue
        if name not in fields:
            raise SpecificationError(f"{lab.id} takes no {flag}")
        options[name] = parse(text)
    return options


def _lab_id(args) -> str:
    """The lab of ``run``, positional or ``--lab`` (the same one if both are given)."""
    if args.lab_id and args.lab and args.lab_id != args.lab:
        raise SpecificationError(f"two labs given: {args.lab_id} and --lab {args.lab}")
    lab = args.lab or args.lab_id
    if not lab:
        args.run_parser.error("the following arguments are required: LAB (or --lab LAB)")
    return lab


def _real_rig(args, lab):
    """``(rig_factory, prompter)`` for ``--rig quanser``; ``(None, None)`` for the twin.

    The options that only a real bench has are refused on the virtual rig, and on a real
    one the prompter (a terminal, or ``--yes``), the SDK and the wiring file are checked
    here, before any experiment.
    """
    if args.rig != "quanser":
        for flag, given in (("--wiring", args.wiring is not None), ("--yes", args.yes),
                            ("--responder", bool(args.responder))):
            if given:
                raise SpecificationError(f"{flag} is for a real bench (--rig quanser); the "
                                         "virtual rig needs no wiring and asks nobody")
        return None, None
    from flexlab.bench.prompt import Prompter
    from flexlab.rigs.hil.board import import_hardware

    import_hardware()  # the SDK first: without it nothing else matters
    prompter = Prompter(yes=args.yes, responders=load_responders(args.responder))
    return lab.real_rig_factory(args.wiring, prompter=prompter), prompter


def cmd_run(args) -> int:
    """Do the whole lab and write results.json, report.html (report.pdf), figures and data."""
    from flexlab.params import parse_assignments
    from flexlab.preflight import check_seed
    from flexlab.report.outputs import OutputFolder

    lab = load_lab(_lab_id(args))
    overrides = parse_assignments(args.set)
    lab.parameters(overrides)  # validate before any experiment
    if args.seed is not None and args.rig != "virtual":
        raise SpecificationError("--seed chooses a unit of the virtual rig; a real bench "
                                 "(--rig quanser) has none")
    args.seed = 0 if args.seed is None else args.seed
    check_seed(args.seed)
    report = report_options_of(args)  # the title file read, the PDF writer found
    folder = OutputFolder(args.out, lab=lab.id)
    folder.check()  # refusals and free space, before any experiment
    options: dict[str, Any] = {"seed": args.seed, "overrides": overrides,
                               **_design_options(args, lab)}
    if args.band is not None:  # else the lab's own band (2 % link, 4 % joint, 5 % cart)
        if not 0 < args.band < 100:
            raise SpecificationError(f"--band is a percentage in (0, 100), e.g. 2 or 5; got "
                                     f"{args.band:g}")
        options["settling_band"] = args.band / 100.0
    config = lab.make_config(**options)
    lab.check_config(config)  # weights and options, before any experiment
    rig_factory, prompter = _real_rig(args, lab)
    quiet = args.json

    def progress(msg: str) -> None:
        if not quiet:
            print(f"  - {msg}", file=sys.stderr)

    try:
        result, paths = _run_into(folder, lab, config, rig_factory, prompter, progress,
                                  report)
    except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM, SIGHUP: the folder says what is kept
        from flexlab.rigs.interrupts import interruption

        motor = "; motor at 0 V" if args.rig == "quanser" else ""
        cut = folder.stage_cut
        during = f" during the stage {cut['stage']!r}" if cut else ""
        print(f"flexlab: {interruption(exc)}{during}{motor}; {kept_in(folder)}",
              file=sys.stderr)
        return getattr(exc, "exit_code", EXIT_INTERRUPTED)
    except FlexlabError as exc:  # a rig failure or a refused write after work was done
        if not folder.stages and folder.stage_cut is None:
            raise
        cut = folder.stage_cut
        during = (f" (during the stage {cut['stage']!r})" if cut and cut["stage"] not in str(exc)
                  else "")
        print(f"flexlab: error: {exc}{during}; {kept_in(folder)}", file=sys.stderr)
        return EXIT_USAGE
    r = result.results
    seed = f" (seed {args.seed})" if args.rig == "virtual" else ""
    lines = [f"{lab.title} lab on the {r['rig'].get('kind', '?')} rig{seed}",
             *lab.summary_lines(r), f"wrote {paths['report']}"]
    if "pdf" in paths:
        lines.append(f"wrote {paths['pdf']}")
    emit(args, {"out": str(args.out), **{k: str(v) for k, v in paths.items()}, **r},
         "\n".join(lines))
    return 0


def _run_into(folder, lab, config, rig_factory, prompter, progress, report=None):
    """The lab through a bench that writes each stage into ``folder`` as it ends.

    Stop signals raise between the experiments too (inside one, the loop reads them
    every sample), and one seen anywhere (even where an exception is swallowed) ends
    the run before its results are judged.
    """
    from flexlab.bench.session import LabBench
    from flexlab.rigs.interrupts import Interrupted, stop_signals

    with stop_signals(mode="raise") as stop, folder:  # locked; a failure is recorded there
        bench = LabBench(prompter=prompter, on_stage=folder.stage_written,
                         on_partial=folder.partial_written, stream=folder.stream_file)
        result = lab.run(config, rig_factory=rig_factory, progress=progress, bench=bench)
        if stop:
            raise Interrupted(stop.signum)
        return result, folder.write_lab_result(result, options=report)


def add_parsers(sub) -> None:
    """Register ``run``."""
    sp = sub.add_parser("run", help="do a whole lab and write results.json, report.html, "
                        "figures and data")
    sp.add_argument("lab_id", nargs="?", metavar="LAB", help="lab id (see 'flexlab labs'); "
                    "or give it with --lab")
    sp.add_argument("--lab", help="lab id, as the other commands take it")
    sp.add_argument("--out", default="flexlab-out", help="output folder (default flexlab-out)")
    sp.add_argument("--seed", type=int, default=None,
                    help="seed of the virtual rig: which unit of the twin (default 0)")
    sp.add_argument("--rig", choices=("virtual", "quanser"), default="virtual",
                    help="virtual twin (default) or a real Quanser rig through the HIL API "
                    "(docs/hardware.md)")
    sp.add_argument("--wiring", metavar="FILE", help="the real bench's wiring file (write one "
                    "with 'flexlab rig init'; default: the lab's default wiring); --rig quanser")
    add_bench_options(sp, what="run (--rig quanser)")
    sp.add_argument("--q", help="LQR weights q1,q2,q3,q4 instead of the lab's default (LQR "
                    "labs)")
    sp.add_argument("--r", help="LQR input weight R instead of the lab's default")
    sp.add_argument("--lqi-q", dest="lqi_q", help="LQI weights q1..q5 (the fifth on the "
                    "integral of the tracked position's error; labs with an LQI stage)")
    sp.add_argument("--lqi-r", dest="lqi_r", help="LQI input weight R")
    sp.add_argument("--poles", help="the closed-loop poles to place, comma- or space-separated "
                    "(complex as -12+16j; pole-placement labs)")
    sp.add_argument("--zeta", help="damping ratio of the dominant pair (pole-placement labs)")
    sp.add_argument("--wn", help="natural frequency of the dominant pair, rad/s")
    sp.add_argument("--extra-poles", dest="extra_poles", help="the other poles, e.g. -30,-40")
    sp.add_argument("--integrator", choices=("plain", "conditional", "delayed"),
                    help="the LQI's integrator (labs with an LQI stage): plain, the "
                    "workbook's (default); conditional and delayed are named deviations")
    sp.add_argument("--band", type=float, default=None, metavar="PERCENT",
                    help="settling band in percent of the commanded level (of the step with "
                    "--band-rule step; default: the lab's, 2 for the link, 4 for the joint, "
                    "5 for the cart)")
    sp.add_argument("--band-rule", dest="band_rule", choices=("level", "step"),
                    help="what the band is a percentage of: the commanded level (the "
                    "workbooks', default) or the step size (a named deviation)")
    sp.add_argument("--slew", dest="slew_per_s", metavar="S",
                    help="the setpoint's rate limiter: slew per second on the unit square wave "
                    "before the amplitude gain (the workbooks' 100 for the rotary labs), or "
                    "'none' for a plain square wave (the cart's default)")
    sp.add_argument("--estimator", choices=("kalman", "high-gain-observer",
                                            "filtered-derivative"),
                    help="the rotary labs' state estimate: the Kalman filter of the identified "
                    "model (default, a named deviation), the workbooks' filtered derivative "
                    "(link) or high-gain observer (joint); the others run beside it")
    add_report_options(sp)
    add_common(sp, lab_required=False)
    sp.set_defaults(func=cmd_run, run_parser=sp)
