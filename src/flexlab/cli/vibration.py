"""``flexlab beam`` and ``flexlab analyze frequency``: the link's modes and a loop's margins."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from flexlab.cli.common import (
    add_command_group,
    add_common,
    emit,
    lab_and_params,
    load_lab,
    parse_numbers,
    plot_path,
)
from flexlab.errors import SpecificationError


def cmd_beam(args) -> int:
    """Euler-Bernoulli modes of the lab's flexible beam."""
    from flexlab.labs.link_vibration import beam_theory
    from flexlab.params import parse_assignments

    lab = load_lab(args.lab)
    if lab.beam_parameters is None:
        raise SpecificationError(f"the beam modes are defined for a lab with a flexible link; "
                                 f"{lab.id} has none")
    beam_params = lab.beam_parameters()
    overrides = parse_assignments(args.set)
    beam_names = set(beam_params.as_dict())
    other = sorted(set(overrides) - beam_names)
    if other:
        raise SpecificationError(f"--set for the beam accepts {', '.join(sorted(beam_names))}; "
                                 f"got {', '.join(other)}")
    plot = plot_path(args.plot) if args.plot else None  # checked before any work
    th = beam_theory(beam_params.replace(**overrides).as_dict() if overrides else None,
                     n_modes=args.modes)
    payload = {"lab": lab.id, **th.to_dict()}
    lines = [f"Euler-Bernoulli clamped-free modes of the link: EI = "
             f"{th.flexural_rigidity_Nm2:.4g} N*m^2, rho = {th.mass_per_length_kg_m:.4f} "
             f"kg/m, L = {th.inputs['Ll']:g} m",
             f"{'mode':>4s} {'beta_L':>8s} {'omega (rad/s)':>14s} {'f (Hz)':>9s}  nodes (x/L)"]
    for i in range(th.n_modes):
        nodes = ", ".join(f"{v:.4f}" for v in th.node_positions[i]) or "none"
        lines.append(f"{i + 1:4d} {th.beta_L[i]:8.4f} {th.natural_frequencies_rad_s[i]:14.3f} "
                     f"{th.natural_frequencies_Hz[i]:9.3f}  {nodes}")
    if plot is not None:
        from flexlab.plotting.vibration import theory_mode_shapes_figure

        theory_mode_shapes_figure(th).savefig(plot, dpi=150)
        payload["plot"] = str(plot)
        lines.append(f"wrote {plot}")
    emit(args, payload, "\n".join(lines))
    return 0


def cmd_analyze_frequency(args) -> int:
    """Bandwidth and margins of ``u = K (x_d - x)`` on the lab's model."""
    from flexlab.analysis.frequency import analyze_state_feedback
    from flexlab.control.state_feedback import partial_state_gain

    lab, params = lab_and_params(args)
    if not lab.frequency_analysis:
        raise SpecificationError(lab.frequency_analysis_note or
                                 f"analyze frequency does not apply to {lab.id}")
    model = lab.linear_model(params)
    k = np.array(parse_numbers(args.gain, "--gain", example="k1,k2,k3,k4",
                               error=SpecificationError))
    if args.partial:
        if k.size % 2:
            raise SpecificationError(f"--partial needs a gain with an even number of entries; "
                                     f"got {k.size}")
        k = partial_state_gain(k)
    a = analyze_state_feedback(model, k, label="partial-state" if args.partial else "full-state")
    d = a.to_dict()
    payload: dict[str, Any] = {"lab": lab.id, **d}

    def num(v, unit):
        return "inf" if v == float("inf") else ("none" if v != v else f"{v:.4f} {unit}")

    text = (f"{a.label} feedback on {lab.id}: K = [{', '.join(f'{v:.5g}' for v in k)}]\n"
            f"closed-loop poles stable: {d['closed_loop_stable']}\n"
            f"bandwidth (theta_d -> theta, -3 dB): {num(d['bandwidth_rad_s'], 'rad/s')}\n"
            f"gain margin: {num(d['gain_margin_dB'], 'dB')} (phase crossover "
            f"{num(d['phase_crossover_rad_s'], 'rad/s')})\n"
            f"phase margin: {num(d['phase_margin_deg'], 'deg')} (gain crossover "
            f"{num(d['gain_crossover_rad_s'], 'rad/s')})\n"
            f"loop broken at the plant input: L(s) = K (sI - A)^-1 B; check by frequency sweep: "
            f"PM {num(d['check']['phase_margin_deg'], 'deg')}, GM "
            f"{num(d['check']['gain_margin_dB'], 'dB')}")
    emit(args, payload, text)
    return 0


def _modes(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a whole number of modes; got {text!r}") from None
    if not 1 <= n <= 20:
        raise argparse.ArgumentTypeError(f"the number of modes must be 1 to 20; got {n}")
    return n


def add_parsers(sub) -> None:
    """Register ``beam`` and ``analyze frequency``."""
    sp = sub.add_parser("beam", help="Euler-Bernoulli modes of the flexible link: beta_L, "
                        "frequencies, node positions")
    add_common(sp)
    sp.add_argument("--modes", type=_modes, default=3, help="number of modes (default 3)")
    sp.add_argument("--plot", metavar="FILE", help="also draw the mode shapes into FILE (.png, "
                    ".svg or .pdf)")
    sp.set_defaults(func=cmd_beam)

    asub = add_command_group(sub, "analyze", help="analysis of a designed loop")
    ap = asub.add_parser("frequency", help="closed-loop bandwidth, gain and phase margins of "
                         "u = K (x_d - x)")
    add_common(ap)
    ap.add_argument("--gain", required=True, help="K, comma-separated (k1,k2,k3,k4)")
    ap.add_argument("--partial", action="store_true", help="partial-state feedback: keep k1 "
                    "and k3, zero the link gains")
    ap.set_defaults(func=cmd_analyze_frequency)
