"""``flexlab design lqr`` and ``flexlab design place``."""

from __future__ import annotations

from flexlab.cli.common import (
    add_command_group,
    add_common,
    emit,
    lab_model,
    lab_payload,
    named_matrices,
    numbers_inline,
    parse_numbers,
    parse_poles,
    poles_inline,
)
from flexlab.errors import DesignError


def cmd_design_lqr(args) -> int:
    """An LQR gain from diagonal weights or from Bryson's rule."""
    from flexlab.design.lqr import diagonal_weights, lqr

    lab, params, model = lab_model(args)
    if getattr(args, "bryson", None) is not None:  # Q, R from the maximum excursions
        if args.q is not None or args.r is not None:
            raise DesignError("give either --bryson NAME=MAX,... or --q and --r, not both")
        from flexlab.design.bryson import bryson_weights, parse_maxima

        bryson = bryson_weights(parse_maxima(args.bryson), states=model.states,
                                inputs=model.inputs)
        Q, R, q, r = bryson.Q, bryson.R, list(bryson.q), [bryson.r]
    else:
        missing = [o for o, v in (("--q", args.q), ("--r", args.r)) if v is None]
        if missing:  # a usage error, as when argparse required them
            args.lqr_parser.error(f"the following arguments are required: {', '.join(missing)} "
                                  "(or give --bryson theta=0.1,alpha=0.1,theta_dot=1,"
                                  "alpha_dot=0.5,voltage=1)")
        bryson = None
        q = parse_numbers(args.q, "--q")
        r = parse_numbers(args.r, "--r")
        Q, R = diagonal_weights(q, r if len(r) > 1 else r[0], model.n_states, len(model.inputs))
    design = lqr(model, Q=Q, R=R)
    payload = lab_payload(lab, params, design.to_dict())
    if bryson is not None:
        payload["bryson"] = bryson.to_dict()
    text = (f"LQR for {lab.id}: Q = diag({', '.join(f'{v:g}' for v in q)}), "
            f"R = {', '.join(f'{v:g}' for v in r)}\n"
            f"K = [{numbers_inline(design.gain)}]  (u = K (x_d - x))\n"
            f"closed-loop poles: {poles_inline(design.closed_loop_poles)}")
    if bryson is not None:
        maxima = {**bryson.state_maxima, **bryson.input_maxima}
        text = (f"Bryson's rule, Q = diag(1/x_max^2), R = 1/u_max^2, from "
                f"{', '.join(f'{k}={v:g}' for k, v in maxima.items())}: Q >= 0 (eigenvalues "
                f"{', '.join(f'{v:g}' for v in bryson.q_eigenvalues)}), R > 0\n" + text)
    text += _tuning_log(args, lab, params, q, r, design, payload)
    emit(args, payload, text)
    return 0


def _tuning_log(args, lab, params, q, r, design, payload: dict) -> str:
    """``design lqr --log FILE``: append the weights, gain and simulated metrics to the log."""
    if not getattr(args, "log", None):
        return ""
    from flexlab.design.tuning_log import log_design

    row = log_design(args.log, lab_id=lab.id, params=params, q=q, r=r, gain=design.gain,
                     simulate=lab.simulate_design)
    payload["tuning_log"] = {"file": str(args.log), "row": row}
    extra = {k: v for k, v in row.items() if k not in ("time_utc", "lab", "q", "r", "K")}
    shown = ", ".join(f"{k} {v}" for k, v in extra.items()) or "no simulation hook for this lab"
    return f"\nlogged to {args.log}: {shown}"


def cmd_design_lqi(args) -> int:
    """An LQI gain: state feedback plus integral action on the lab's tracked position."""
    from flexlab.design.lqi import lqi
    from flexlab.design.lqr import diagonal_weights

    lab, params, model = lab_model(args)
    output = args.output or lab.config_type().tracking_setup().position.signal
    q = parse_numbers(args.q, "--q", example="1e4,1e6,0,1e3,1e8")
    r = parse_numbers(args.r, "--r", example="0.5")
    Q, R = diagonal_weights(q, r if len(r) > 1 else r[0], model.n_states + 1,
                            len(model.inputs))
    design = lqi(model, Q=Q, R=R, output=output)
    payload = lab_payload(lab, params, {"output": output, **design.to_dict()})
    text = (f"LQI for {lab.id} (integral of the {output} error): Q = diag("
            f"{', '.join(f'{v:g}' for v in q)}), R = {', '.join(f'{v:g}' for v in r)}\n"
            f"K = [{numbers_inline(design.gain)}], Ki = {design.Ki:.5g}  "
            f"(u = K (x_ref - x) + Ki integral({output}_d - {output}) dt)\n"
            f"closed-loop poles: {poles_inline(design.closed_loop_poles)}")
    emit(args, payload, text)
    return 0


def cmd_design_place(args) -> int:
    """Pole placement through the companion form."""
    from flexlab.design.place import desired_poles, place

    lab, params, model = lab_model(args)
    if (args.poles is None) == (args.zeta is None and args.wn is None):
        raise DesignError("give either --poles p1,p2,... or --zeta Z --wn W [--extra-poles ...]")
    if args.poles is not None:
        poles = parse_poles(args.poles, "--poles")
    else:
        if args.zeta is None or args.wn is None:
            raise DesignError("--zeta and --wn go together (the dominant pair)")
        extra = parse_poles(args.extra_poles, "--extra-poles") if args.extra_poles else []
        poles = desired_poles(zeta=args.zeta, wn=args.wn, extra=extra)
    design = place(model, poles=poles)
    payload = lab_payload(lab, params, design.to_dict())
    text = (f"Pole placement for {lab.id} (companion form; W = T Tc^-1, K = Kc W^-1)\n"
            f"desired poles: {poles_inline(design.desired_poles)}\n"
            + named_matrices({"T": design.T, "Tc": design.Tc, "Tc^-1": design.Tc_inv,
                              "W": design.W})
            + f"\nKc = [{numbers_inline(design.Kc)}]\n"
            f"K = [{numbers_inline(design.gain)}]  (u = K (x_d - x))\n"
            f"closed-loop poles: {poles_inline(design.closed_loop_poles)}\n"
            f"scipy.signal.place_poles agrees to {design.reference_relative_difference:.1e}")
    emit(args, payload, text)
    return 0


def add_parsers(sub) -> None:
    """Register ``design lqr`` and ``design place``."""
    dsub = add_command_group(sub, "design", help="controller design")
    dp = dsub.add_parser("lqr", help="LQR gain from diagonal weights")
    add_common(dp)
    dp.add_argument("--q", help="diagonal of Q, comma-separated (q1,q2,q3,q4)")
    dp.add_argument("--r", help="R (positive)")
    dp.add_argument("--bryson", metavar="NAME=MAX,...", help="Bryson's rule instead of --q/--r: "
                    "largest |x_i| and |u| (rad, rad/s, V), e.g. theta=0.1,alpha=0.1,"
                    "theta_dot=1,alpha_dot=0.5,voltage=1")
    dp.add_argument("--log", metavar="FILE", help="append the weights, the gain and the "
                    "simulated metrics of the lab's tracking experiment to a CSV tuning log")
    dp.set_defaults(func=cmd_design_lqr, lqr_parser=dp)
    dp = dsub.add_parser("lqi", help="LQI gain: LQR on the plant augmented with the integral "
                         "of the tracked position's error")
    add_common(dp)
    dp.add_argument("--q", required=True, help="diagonal of Q on [x, integral], comma-separated "
                    "(n + 1 values, e.g. 1e4,1e6,0,1e3,1e8)")
    dp.add_argument("--r", required=True, help="R (positive)")
    dp.add_argument("--output", help="the output whose error is integrated (default: the "
                    "lab's tracked position)")
    dp.set_defaults(func=cmd_design_lqi)
    dp = dsub.add_parser("place", help="pole placement through the companion form")
    add_common(dp)
    dp.add_argument("--poles", help="all closed-loop poles, comma- or space-separated "
                    "(complex as -12+16j, in conjugate pairs), e.g. --poles -12+16j -12-16j "
                    "-30 -40")
    dp.add_argument("--zeta", type=float, help="damping ratio of the dominant pair")
    dp.add_argument("--wn", type=float, help="natural frequency of the dominant pair (rad/s)")
    dp.add_argument("--extra-poles", help="the other poles, comma- or space-separated, e.g. "
                    "--extra-poles -30,-40")
    dp.set_defaults(func=cmd_design_place)
