"""Report sections of the link's vibration analysis (lab 003): tables B.1, B.2, spectrum,
mode shapes, Bode plots, margins, simulation against experiment."""

from __future__ import annotations

import math

from flexlab.plotting.figures import overlay_figure
from flexlab.plotting.vibration import (
    bode_figure,
    mode_shape_figure,
    repeated_free_oscillation_figure,
    spectrum_figure,
)
from flexlab.report.sections import ReportContext


def _v(x):
    return x if isinstance(x, (int, float)) else float("nan") if x == "nan" else \
        float("inf") if x == "inf" else str(x)


def add_sections(ctx: ReportContext, *, level: int = 2) -> None:
    """Append the vibration sections as headings of ``level``.

    The figures are drawn from the typed results of the run (``ctx.result``'s
    ``repeated_free_oscillation``, ``modes``, ``frequency_analysis`` and
    ``simulation_vs_experiment`` parts); the numbers come from ``ctx.results``.
    """
    r = ctx.results
    if ctx.result is None or "modes" not in r:
        return
    true = r["rig"].get("true_parameters", {})
    rf = r["repeated_free_oscillation"]
    ctx.report.heading("Repeated free oscillations (Table B.1)", level)
    repeated = ctx.result.part("repeated_free_oscillation")
    if repeated.repeated is None:
        ctx.report.paragraph(f"The repeated free oscillations could not be identified: "
                             f"{rf['error']}")
    else:
        _table_b1(ctx, rf, repeated, true)
    for heading, name, section in _SECTIONS:
        ctx.report.heading(heading, level)
        section(ctx, r[name], ctx.result.part(name))


def _table_b1(ctx: ReportContext, rf, repeated, true) -> None:
    rep = ctx.report
    f1 = ctx.figure("repeated_free_oscillations",
                    repeated_free_oscillation_figure(repeated.runs, repeated.repeated),
                    caption="The link perturbed at the tip, around the middle and near the base "
                    "with the servo held; triangles mark the peaks used.",
                    alt="three free oscillations")
    rows = rf["table_B1"]
    labels = [row["label"] for row in rows]
    peaks = [(rec["peak_times_s"], rec["peak_values_rad"]) for rec in rf["records"]]
    quantities = [("number of peaks selected n", "n_peaks", ""),
                  ("time of peak 1, t_1", lambda i: peaks[i][0][0], "s"),
                  ("time of peak n, t_n", lambda i: peaks[i][0][-1], "s"),
                  ("magnitude of peak 1, O_1", lambda i: math.degrees(peaks[i][1][0]), "deg"),
                  ("magnitude of peak n, O_n", lambda i: math.degrees(peaks[i][1][-1]), "deg"),
                  ("time period T_osc (eq. 1.12)", "period_s", "s"),
                  ("log decrement δ (eq. 1.10)", "log_decrement", "-"),
                  ("damping ratio ζ", "damping_ratio", "-"),
                  ("damped frequency ω_d", "damped_frequency_rad_s", "rad/s"),
                  ("natural frequency ω_n", "natural_frequency_rad_s", "rad/s"),
                  ("stiffness Ks", "stiffness", "N m/rad"), ("damping Bl", "damping", "N m s/rad")]

    def cell(key, i, row):
        if callable(key):
            return _v(key(i)) if i < len(peaks) else ""
        return "" if row[key] is None else _v(row[key])

    body = [[q, unit] + [cell(key, i, row) for i, row in enumerate(rows)]
            for q, key, unit in quantities]
    rep.table(["parameter", "unit", *labels], body,
              caption=f"Table B.1: identification per record (Figure {f1}) and from the averaged "
              "δ and T_osc")
    avg = rf["average"]
    text = (f"δ and T_osc are averaged first ({rf['average_log_decrement']:.4f}, "
            f"{rf['average_period_s']:.4f} s); ζ, ω_d, ω_n = ω_d/√(1 - ζ²), Ks = Jl ω_n² and "
            f"Bl = 2 ζ ω_n Jl follow from the averages. ω_d and ω_n differ by "
            f"{100 * (avg['natural_frequency_rad_s'] / avg['damped_frequency_rad_s'] - 1):.3f} %: "
            "the link is very lightly damped.")
    if "Ks" in true:
        text += (f" The averaged Ks = {avg['stiffness_Nm_per_rad']:.4f} N m/rad is "
                 f"{100 * (avg['stiffness_Nm_per_rad'] / true['Ks'] - 1):+.2f} % from the "
                 f"virtual rig's true {true['Ks']:.4f}.")
    rep.paragraph(text)


def _bending_modes(ctx: ReportContext, m: dict, modes) -> None:
    """Beam theory's bending modes against the chirp experiment's peaks."""
    rep = ctx.report
    th = m["beam_theory"]
    inp = th["inputs"]
    rep.paragraph(
        f"Euler-Bernoulli clamped-free beam (lab 003 eqs. 1.24-1.26): E = {inp['E']:.3g} Pa, "
        f"I = {inp['I']:.4g} m⁴, EI = {th['flexural_rigidity_Nm2']:.4g} N m², mass per length "
        f"ρ = ml/Ll = {inp['ml']:g}/{inp['Ll']:g} = {th['mass_per_length_kg_m']:.4f} kg/m. The "
        "roots of cos(βL) cosh(βL) = -1 are found numerically: βL = "
        + ", ".join(f"{b:.4f}" for b in th["beta_L"]) + "; ω_i = (β_i L)² √(EI/(ρ L⁴)) = "
        + ", ".join(f"{w:.2f}" for w in th["natural_frequencies_rad_s"]) + " rad/s ("
        + ", ".join(f"{f:.2f}" for f in th["natural_frequencies_Hz"]) + " Hz).")
    ch = m["chirp"]
    f2 = ctx.figure("chirp_spectrum", spectrum_figure(
        modes.chirp.spectrum, modes.chirp.peaks, theory_Hz=th["natural_frequencies_Hz"][:2]),
        caption=f"Chirp voltage of {ch['amplitude_V']:g} V from {ch['start_Hz']:g} Hz rising "
        f"linearly to {ch['stop_Hz']:g} Hz over {ch['duration_s']:g} s, hub free. Largest |α| "
        f"{ch['max_abs_alpha_deg']:.1f} deg (limit 25 deg). Spectrum P1 = 2|FFT(α)|/N as in the "
        f"lab's appendix; peaks located on the spectrum smoothed over 1 Hz (a chirp's own "
        "spectrum ripples).", alt="amplitude spectrum of alpha")
    rows = []
    for c in m["comparison"]:
        row = [c["mode"], _v(c["chirp_peak_Hz"]), _v(c["chirp_peak_amplitude_deg"]),
               _v(c["beam_theory_Hz"]), _v(c["free_oscillation_Hz"])]
        if "twin_clamped_Hz" in c:
            row += [_v(c["twin_clamped_Hz"]), _v(c["twin_hub_free_natural_Hz"]),
                    _v(c["twin_response_peak_Hz"])]
        rows.append(row)
    head = ["mode", "chirp peak (Hz)", "peak |α| (deg)", "beam theory (Hz)",
            "free oscillation ω_n (Hz)"]
    if m["comparison"] and "twin_clamped_Hz" in m["comparison"][0]:
        head += ["rig truth: clamped (Hz)", "rig truth: hub free |λ| (Hz)",
                 "rig truth: peak of |α/V| (Hz)"]
    rep.table(head, rows, caption=f"Dominant frequencies of Figure {f2} against beam theory and "
              "the free oscillation")
    rep.paragraph(
        "Why they differ. (1) The free oscillation is taken with the hub held, the chirp with "
        "the hub free: the link then swings the hub, whose finite inertia Jeq and the motor's "
        "back-emf damping couple to the link, so the first peak moves away from the clamped "
        "frequency and becomes broad (heavily damped). The second mode involves little hub "
        "motion and stays close to its clamped value. (2) Beam theory uses the catalog's E and "
        "I of a uniform steel strip; the real link's effective stiffness (clamp compliance, "
        "the gauge, the tip mass, the actual thickness, which enters cubed) differs, which is "
        "why the identified Ks gives another first frequency. (3) The lumped model has one "
        "spring and one mode; the continuous beam has infinitely many, with the second at "
        "(4.6941/1.8751)² = 6.27 times the first. The strain gauge reads root curvature, so the "
        "second mode shows up strongly in α although the tip hardly moves in it.")


def _mode_shapes(ctx: ReportContext, m: dict, modes) -> None:
    """The shapes of the first bending modes and their nodes (Table B.2)."""
    rep = ctx.report
    twin = all(s.from_twin for s in modes.shapes)
    if modes.shapes and not twin:  # a real rig: the shape from the measured frequency
        f3 = ctx.figure("mode_shapes", mode_shape_figure(modes.shapes),
                        caption="Theoretical shape (eq. 1.25 at the root of the frequency "
                        "equation) and the experimental shape (eq. 1.25 with βL from the "
                        "frequency measured by the chirp, eq. 1.26), normalized to a largest "
                        "|v| of 1; + marks the nodes seen on the link while the sine ran.",
                        alt="mode shapes")
        rows = [[b["mode"], b["node"], b["theory_x_over_L"], _v(b["seen_x_over_L"]),
                 _v(b["measured_x_over_L"])] for b in m["table_B2"]]
        rep.table(["mode", "node number", "location x/L (theory)",
                   "location x/L (seen on the rig)",
                   "location x/L (eq. 1.25 at the measured frequency)"],
                  rows, caption=f"Table B.2: node locations (Figure {f3})")
        rep.paragraph(
            "The experimental shape uses the measured frequency in eq. 1.26 for βL: a unit "
            "whose mode lies below the catalogue beam's has a smaller βL, and its node moves "
            "towards the tip. The nodes seen by eye on the rig include the hub's rotation "
            "(the hub is free, not clamped); with no nodes typed in, that column says n/a.")
    elif modes.shapes:
        f3 = ctx.figure("mode_shapes", mode_shape_figure(modes.shapes),
                        caption="Theoretical shape (eq. 1.25) and the virtual rig's deflection "
                        "while a sine voltage drives the hub at the chirp's peaks (the twin "
                        "reports its modal coordinates; shapes fitted over the last 3 s, "
                        "normalized to a largest |v| of 1).", alt="mode shapes")
        rows = [[b["mode"], b["node"], b["theory_x_over_L"], _v(b["seen_x_over_L"]),
                 _v(b["measured_x_over_L"])] for b in m["table_B2"]]
        counts = "; ".join(f"mode {s.mode}: {len(s.theory_nodes)} node(s) in theory, "
                           f"{len(s.seen_nodes)} seen, {len(s.measured_nodes)} relative to the "
                           "hub" for s in modes.shapes)
        rep.table(["mode", "node number", "location x/L (theory)",
                   "location x/L (rig, as seen)", "location x/L (rig, relative to the hub)"],
                  rows, caption=f"Table B.2: node locations (Figure {f3}); {counts}")
        rep.paragraph(
            "Theory assumes a perfect clamp on a fixed base; on the rig the hub is free and "
            "turns with the link. Seen from the bench (what a student notes by eye), the "
            "deflection is x θ + w(x): at the second frequency its node lies close to the "
            "clamped-beam value, because at that frequency the hub barely moves and the link "
            "vibrates as if clamped. Relative to the hub, the node sits further out, since the "
            "hub's small rotation adds a rigid-body line to the bending. At the first "
            "frequency the hub swings opposite to the tip, so the line seen from the bench "
            "crosses zero near the root, a pivot point that the clamped theory does not have "
            "(counted above as a seen node of mode 1, with no theoretical row). Damping, the "
            "third mode and the forced (not free) response add small differences.")
    else:
        rep.paragraph("This rig cannot report its deflection shape; observe the nodes by eye "
                      "while the sine runs, as the lab describes.")


def _bandwidth_and_margins(ctx: ReportContext, fa: dict, frequency) -> None:
    """The closed loop's bandwidth and the loop's stability margins."""
    rep = ctx.report
    f4 = ctx.figure("bode", bode_figure(frequency, which="both"),
                         caption="Top: the closed loop from θ_d to θ with u = K (x_d − x), "
                         "full- and partial-state feedback, on the design model (dotted: the "
                         "−3 dB bandwidth). Below: the loop broken at the plant input, L(s) = "
                         "K (sI − A)⁻¹ B, its magnitude (dots: gain crossovers) and phase.",
                         alt="Bode plots of the closed loop and of the loop")
    rows = []
    for key, title in (("full_state", "full-state"), ("partial_state", "partial-state")):
        a = fa[key]
        rows.append([title, _v(a["bandwidth_rad_s"]), _v(a["gain_margin_dB"]),
                     _v(a["phase_crossover_rad_s"]), _v(a["phase_margin_deg"]),
                     _v(a["gain_crossover_rad_s"]), _v(a["check"]["phase_margin_deg"])])
    rep.table(["feedback", "bandwidth (rad/s)", "gain margin (dB)", "phase crossover (rad/s)",
               "phase margin (deg)", "gain crossover (rad/s)", "check: PM by sweep (deg)"], rows,
              caption=f"Bandwidth and margins (Figure {f4}); n/a: no crossover")
    rep.paragraph(
        "An infinite gain margin means L(jω) never crosses the negative real axis: no increase "
        "of the loop gain destabilizes the loop (the classical LQR property with full-state "
        "feedback). With partial-state feedback L has zeros on the imaginary axis at the "
        "link's frequency (θ/Vm has them there in the undamped model); the phase jumps by "
        "180° through |L| = 0, which is not a crossing of -1's axis, so it gives no finite gain "
        "margin. The margins come from python-control and are checked by an independent "
        "frequency sweep of L(jω); in results.json infinities are written as \"inf\".")


def _simulation_against_experiment(ctx: ReportContext, sv: dict, simulations) -> None:
    """The model simulated from the rig's measured initial state, against the rig."""
    rep = ctx.report
    nums = []
    for key, title in (("full_state", "full-state"), ("partial_state", "partial-state")):
        s = sv[key]
        drawn = ctx.figures_by_role.get(f"rig_and_model_{key}")
        if drawn is not None:  # the control section drew the rig with this simulation
            nums.append(drawn)
            continue
        nums.append(ctx.figure(f"sim_vs_rig_{key}", overlay_figure(
            [("simulation", simulations[key].simulated, "#2ca02c"),
             ("rig", ctx.runs[key], "#1f77b4")],
            title=f"{title.capitalize()} feedback: simulation and rig"),
            caption=f"{title.capitalize()} feedback: the simulation starts from the state "
            f"averaged over the first samples of the measured run (θ = "
            f"{math.degrees(s['initial_state'][0]):.3f} deg, α = "
            f"{math.degrees(s['initial_state'][1]):.3f} deg). Fit θ "
            f"{s['fit_percent_theta']:.1f} %, α {s['fit_percent_alpha']:.1f} %.",
            alt=f"simulation and rig, {title}"))
    rep.table(["feedback", "initial θ (deg)", "initial α (deg)", "fit θ (%)", "fit α (%)"],
              [[title, math.degrees(sv[k]["initial_state"][0]),
                math.degrees(sv[k]["initial_state"][1]), _v(sv[k]["fit_percent_theta"]),
                _v(sv[k]["fit_percent_alpha"])]
               for k, title in (("full_state", "full-state"), ("partial_state",
                                                              "partial-state"))],
              caption=f"Simulation from the measured initial state against the rig (Figures "
              f"{nums[0]} and {nums[1]}); the initial state is averaged over the first samples "
              "of each run, velocities 0")
    rep.paragraph(
        f"Why the link first deflects opposite to the servo rotation (Figures {nums[0]}-"
        f"{nums[1]}): the motor torque accelerates the hub, and the link's own inertia resists; "
        "the link is attached only through its flexible root, so its distributed mass lags "
        "behind and it bends backwards relative to the hub until the elastic moment "
        "accelerates it. In the model this is the input matrix B = [0, 0, +, -]: a positive "
        "voltage starts θ̈ positive and α̈ negative. The simulation differs from the rig "
        "because the rig has Coulomb friction, a different viscous friction, the higher "
        "bending modes the lumped model lacks, and gauge noise and offset.")


#: The sections after Table B.1: heading, the name of their results (and typed part), the
#: function that writes them.
_SECTIONS = (("Bending modes: beam theory and the chirp experiment", "modes", _bending_modes),
             ("Mode shapes (Table B.2)", "modes", _mode_shapes),
             ("Bandwidth and stability margins", "frequency_analysis", _bandwidth_and_margins),
             ("Simulation against experiment", "simulation_vs_experiment",
              _simulation_against_experiment))
