"""The report of the Linear Flexible Joint lab, in the shape of lab 004's handout.

Objectives; the preliminary work (assignments 1-3: equations of motion, state space,
free-oscillation identification); the in-lab parts (sec. 7.2 identification, sec. 7.3
LQR tuning in simulation, sec. 7.4 implementation with LQR and LQI, disturbance
rejection), each with procedure, results, analysis and conclusions; the knowledge test
answered from this run; the conclusions with every specification's verdict; method notes
and parameters in the appendix.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from flexlab.plotting.figures import Trace, overlay_styles, stacked_figure
from flexlab.plotting.style import COLORS, LINESTYLES, ZORDER, styled, styled_figure
from flexlab.plotting.traces import draw_trace
from flexlab.report import equations as eq
from flexlab.report.cart_control import STAGES, control_sections, knowledge_test
from flexlab.report.html import Report
from flexlab.report.sections import ReportContext, identification_table, lab_report
from flexlab.report.text import fixed, matrix_mathml
from flexlab.report.text import poles_text as _poles
from flexlab.report.workbook import answer, conclusions, question, steps
from flexlab.runs import Run

__all__ = ["STAGES", "build", "cart_figure", "free_response_figure", "notes_text"]

_MM = 1e3


@styled
def free_response_figure(run: Run, ident: dict) -> Figure:
    """The load-cart free response with the two peaks used."""
    t = run.time
    fig, (ax,) = styled_figure(panel_height_in=2.4, title=(
        f"Free response, motorized cart clamped: T = {ident['period_s']:.4f} s, ζ = "
        f"{ident['damping_ratio']:.4f}"))
    handles = [draw_trace(ax, Trace(t, run["x_2"] * _MM, "load cart x₂ (encoder)",
                                    COLORS["measured"], width=1.0))]
    off = ident["offset_m"]
    handles += ax.plot(ident["peak_times_s"], [off * _MM + ident["p1_mm"],
                                               off * _MM + ident["p2_mm"]], "v",
                       color=COLORS["model"], ms=6, zorder=4)
    handles.append(ax.axhline(off * _MM, color=COLORS["limit"], ls=":", lw=0.9))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("load cart position x₂ (mm)")
    ax.legend(handles, ["load cart x₂ (encoder)", "first two positive peaks p1, p2",
                        "rest position"], loc="lower right")
    return fig


def cart_figure(runs: list[tuple[str, Run, str]], *, title: str, voltage_limit_V: float,
                setpoint: bool = True) -> Figure:
    """x_2 (with the setpoint), x_c, dx = x_2 - x_c and V_m, one or more runs overlaid
    (the panels' labels short: the caption names them).

    Simulations are dashed above the measurements (:func:`overlay_styles`).
    """
    first = runs[0][1]
    x2 = ([Trace(first.time, first["x_d"] * _MM, "setpoint x_d", COLORS["setpoint"],
                 LINESTYLES["setpoint"], 1.0, zorder=ZORDER["setpoint"])] if setpoint else [])
    xc, dx, vm = [], [], []
    for (label, run, color), (style, z) in zip(runs, overlay_styles(runs), strict=True):
        x2.append(Trace(run.time, run["x_2"] * _MM, label, color, style, 1.3, z))
        xc.append(Trace(run.time, run["x_c"] * _MM, label, color, style, 1.0, z))
        dx.append(Trace(run.time, run["dx"] * _MM, label, color, style, 1.0, z))
        vm.append(Trace(run.time, run["voltage"], label, color, style, 1.0, z))
    return stacked_figure([("load cart x₂ (mm)", x2, []), ("cart xc (mm)", xc, []),
                           ("dx (mm)", dx, []),
                           ("Vm (V)", vm, [voltage_limit_V, -voltage_limit_V])],
                          title=title, height_per_panel=1.8,
                          height_ratios=(1.2, 1.0, 0.8, 0.8), legends="first")


#: The objectives: a sentence and its list.
OBJECTIVES = ("The goal is to move the spring-driven load cart to a commanded position "
              "quickly, with little overshoot and no residual vibration, by driving the "
              "motorized cart only. On the way:", [
                  "model the two carts and the spring (Lagrange) and find the state-space "
                  "representation;",
                  "identify the spring's stiffness and the load cart's damping from a free "
                  "response;",
                  "design, simulate and tune an LQR that meets the specifications, and learn "
                  "how each weight acts;",
                  "add integral action (LQI) to remove the steady-state error;",
                  "run both on the rig and compare with the simulation, and see how they "
                  "reject a push on the load cart."])


def _preliminary(ctx: ReportContext) -> None:
    rep, r = ctx.report, ctx.results
    model, used = r["model"], r["parameters"]["used"]
    rep.heading("Preliminary work (sec. 6)")
    rep.heading("Assignment 1: equations of motion", 3)
    rep.paragraph("With the generalized coordinates x_c and x_2 and the input force F_c, the "
                  "energies and the non-conservative forces are:")
    for latex in eq.CART_MODEL[:2]:
        rep.equation(latex)
    rep.paragraph("The Euler-Lagrange equations give two linear equations (Coulomb friction "
                  "neglected), a spring-mass system with viscous friction:")
    for latex in eq.CART_MODEL[2:]:
        rep.equation(latex)
    rep.heading("Assignment 2: state-space representation", 3)
    rep.paragraph("The driving force of the motor through the pinion (eq. 4) adds back-emf "
                  f"damping ({model['back_emf_damping_Ns_per_m']:.3f} N s/m) to Beq and makes "
                  f"the input the voltage ({model['force_per_volt_N_per_V']:.4f} N/V):")
    rep.equation(eq.cart_force())
    rep.paragraph(f"With the lumped masses of hint 2, Mc = {used['Mc']:.4f} kg and Mc2 = "
                  f"{used['Mc2']:.4f} kg, Beq = {used['Beq']:g} N s/m (hint 3) and the "
                  "identified Ks and Beq2, for X = [x_c, x_2, ẋ_c, ẋ_2] and U = Vm:")
    rep.matrix("A", model["A"])
    rep.matrix("B", model["B"])
    obs1, obs2 = model["observability_C1"], model["observability_C2"]
    question(rep, "Question 4.", "The open-loop poles: is the system stable? What is its type? "
             "What do C1 = [1 0 0 0] and C2 = [0 0 1 0] tell? Is a closed loop needed?")
    answer(rep, f"The poles are {_poles(model['open_loop_poles'])} rad/s: "
           f"{model['stability']}: one pole at the origin (the two carts together integrate "
           "their speed) and a lightly damped pair, the spring mode. The plant from Vm to x_2 "
           f"is of type {model['system_type']} (one free integrator). With C1 the rank of the "
           f"observability matrix is {obs1['rank']}: "
           f"{'observable' if obs1['observable'] else 'not observable'}; with C2 (the "
           f"motorized cart's speed only) it is {obs2['rank']}: "
           f"{'observable' if obs2['observable'] else 'not observable'}, since a speed does "
           "not tell where the carts are. Open loop, a voltage moves the carts without ever "
           "holding a position and the spring mode rings: a closed-loop controller is needed.")
    rep.table(["description", "symbol", "value", "unit"], [
        ["lumped masses", "Mc, Mc2", f"{used['Mc']:.4f}, {used['Mc2']:.4f}", "kg"],
        ["state-space matrix (x = [x_c, x_2, ẋ_c, ẋ_2])", "A", matrix_mathml(model["A"]), ""],
        ["input matrix (U = Vm)", "B", matrix_mathml(model["B"]), ""],
        ["open-loop poles", "OL", _poles(model["open_loop_poles"]), "rad/s"],
        ["stability", "", model["stability"], ""],
        ["type of the system (Vm to x_2)", "", model["system_type"], ""],
        ["observability with C1 = [1 0 0 0]", "", f"rank {obs1['rank']}", ""],
        ["observability with C2 = [0 0 1 0]", "", f"rank {obs2['rank']}", ""],
    ], caption="Modelling results (assignment 2)", raw_cells=True)
    rep.heading("Assignment 3: free-oscillation differential equation", 3)
    rep.paragraph("With the motorized cart clamped, the load cart is a mass on a spring with "
                  "viscous damping:")
    rep.equation(r"M_{c2}\ddot{x}_2 + B_{eq2}\dot{x}_2 + K_s x_2 = 0 \;\Rightarrow\; s^2 + "
                 r"\frac{B_{eq2}}{M_{c2}}s + \frac{K_s}{M_{c2}} = s^2 + 2\zeta\omega_n s + "
                 r"\omega_n^2")
    rep.paragraph("Successive positive peaks are one damped period apart and fall as the "
                  "envelope e^(−ζω_n t), so their ratio gives ζ; the period gives ω_d; "
                  "Identify(p1, p2, Period) returns:")
    for latex in eq.TWO_PEAKS:
        rep.equation(latex)


def _identification(ctx: ReportContext) -> None:
    rep, r = ctx.report, ctx.results
    ident, nominal = r["identification"], r["parameters"]["nominal"]
    rep.heading("System identification (in-lab sec. 7.2)")
    rep.heading("Procedure", 3)
    steps(rep, ["The motorized cart is clamped (step 1).",
                f"The load cart is pushed to compress the spring by "
                f"{r['config']['compression_mm']:g} mm and let go; x_2 is recorded for "
                f"{r['config']['free_oscillation_s']:g} s (steps 3-7).",
                "The first two positive peaks and the period give Ks and Beq2 (step 8)."])
    rep.heading("Results", 3)
    n1 = ctx.figure("free_response", free_response_figure(ctx.runs["free_oscillation"], ident),
                    caption="Step 6: the load cart released from a compressed spring with the "
                    "motorized cart clamped. Triangles: the first two positive peaks p1 and p2.",
                    alt="free response")
    rows = [["first positive peak p1", ident["p1_mm"], "mm"],
            ["second positive peak p2", ident["p2_mm"], "mm"],
            ["period T (between the peaks)", ident["period_s"], "s"],
            ["damping ratio ζ from ln(p1/p2)", ident["damping_ratio"], "-"],
            ["damped frequency ω_d = 2π/T", ident["damped_frequency_rad_s"], "rad/s"],
            ["natural frequency ω_n = ω_d/√(1-ζ²)", ident["natural_frequency_rad_s"], "rad/s"],
            ["load cart mass Mc2", ident["mass_kg"], "kg"],
            ["Ks = Mc2 ω_n²", ident["stiffness_N_per_m"], "N/m"],
            ["Beq2 = 2 ζ ω_n Mc2", ident["damping_Ns_per_m"], "N s/m"]]
    identification_table(ctx, rows, identified_Ks=ident["stiffness_N_per_m"], unit="N/m",
                         caption=f"Step 8: Identify(p1, p2, Period) on the record of Figure {n1}",
                         more_truth=[("virtual rig's true Beq2", "Beq2", "N s/m")])
    rep.heading("Analysis", 3)
    ks, b2 = ident["stiffness_N_per_m"], ident["damping_Ns_per_m"]
    rep.paragraph(
        f"Step 9: the specification table gives Ks = {nominal['Ks']:g} N/m and Beq2 = "
        f"{nominal['Beq2']:g} N s/m; the free response gives Ks = {ks:.2f} N/m "
        f"({100 * (ks / nominal['Ks'] - 1):+.1f} %) and Beq2 = {b2:.3f} N s/m "
        f"({100 * (b2 / nominal['Beq2'] - 1):+.1f} %). A real spring differs from its "
        "catalog value, and the load cart's Coulomb friction makes the peaks fall faster "
        "than viscous damping alone, so Beq2 comes out higher than the viscous coefficient; "
        "Ks depends on the period and is hardly affected. Step 10: the identified values "
        "replace the catalog's in A and B (assignment 2 above).")
    rep.heading("Conclusions", 3)
    rep.paragraph(f"Two peaks and a period are enough to identify the spring: ω_n = "
                  f"{ident['natural_frequency_rad_s']:.2f} rad/s and ζ = "
                  f"{ident['damping_ratio']:.4f} give the model its stiffness and damping.")


#: Why a stage can miss a specification, for the conclusions.
WHY = {
    "lqr_rig": "the motorized cart sticks once the controller's force falls inside the "
               "Coulomb friction band, and nothing integrates the remaining error",
    "lqi_simulation": "the plain integrator of the workbook charges during each 40 mm edge "
                      "of the square wave and carries the load cart past the target",
    "lqi_rig": "the plain integrator charges during each 40 mm edge and carries the load "
               "cart past the target; on the rig the friction adds to it",
    "simulation": "the weights do not meet the specification on the model itself",
}


def _conclusions(ctx: ReportContext) -> None:
    rep, r = ctx.report, ctx.results
    conclusions(rep, r, STAGES, WHY, caption=f"lab sec. 5, ±{r['config']['amplitude_mm']:g} "
                f"mm square wave at {r['config']['frequency_Hz']:g} Hz, "
                f"{r['simulation']['settling_band_percent']:g} % band",
                all_met="Every specification is met in simulation and on the rig.")


def notes_text(results) -> str:
    """How the linear lab's numbers are measured."""
    return (
        "Steps are measured against the commanded level with a 5 % band (lab sec. 5); the "
        "first step, from rest, is listed but not counted. The steady-state error is the "
        "commanded level minus the mean load-cart position over the last 10 % of each step; "
        "'zero' is read as less than one encoder count. The voltage is the controller's "
        "demand before the ±10 V clip, so a design that would saturate fails. "
        + ("The square wave steps in one sample, as the workbook's (no rate limiter). "
           if results["config"]["rate_limit_mm_s"] is None else
           f"Deviation: the square wave is rate limited to "
           f"{fixed(results['config']['rate_limit_mm_s'], 0)} mm/s (the workbook's steps in "
           "one sample). ")
        + "Velocities come from filtered differences of the encoder positions, on the rig "
        "and in simulation alike. The design study's responses are simulated on the "
        "identified model with the lab's LQR controller, as the simulation stage.")


def _control(ctx: ReportContext) -> None:
    control_sections(ctx, cart_figure)
    knowledge_test(ctx)


def build(result, *, figures_dir: Path, renderer=None, hide_truth: bool = False) -> Report:
    """Assemble the report of a linear lab ``result`` and write its figures to ``figures_dir``."""
    return lab_report(
        result, figures_dir, renderer=renderer, hide_truth=hide_truth,
        units_text="Positions are shown in millimetres; computations use metres.",
        lab_objectives=OBJECTIVES, sections=(_preliminary, _identification, _control,
                                             _conclusions), notes=notes_text,
        parameter_notes=(
            "Mc and Mc2 are lumped masses (lab hint 2): Mc = M_cart + M_weight + eta_g Kg² Jm "
            "/ r_mp² + M_connector + M_spring/2, Mc2 = M_cart2 + 2 M_weight2 + M_connector + "
            "M_spring/2. [ASSUMED] values are not public (LFJC-E cart, weights, spring): they "
            "are plausible nominal values, and the free response finds the unit's Ks and "
            "Beq2.",
            "Sources: [IP02-CFG] IP02 user manual and Quanser configuration values; [LAB004] "
            "the university Single Linear Flexible Joint lab (hints 2 and 3 of assignment 2); "
            "[ASSUMED] chosen for this project. See docs/labs/linear-flexible-joint.md."))
