"""The equations the reports print, as LaTeX (converted to MathML when the page is built).

Grouped by what they describe: the lumped models of the three labs (energies,
generalized forces, Euler-Lagrange equations, equations of motion, state-space form),
the motor and cart force, the identification formulas (free oscillation, two peaks,
power spectrum), the LQR and LQI, Bryson's rule, controllability and the companion form.
Each constant is a tuple of display equations; the functions put this run's numbers in.

Examples
--------
>>> from flexlab.report.mathml import latex_to_mathml
>>> all("<math" in latex_to_mathml(e) for e in LQR_COST + COMPANION)
True
>>> period_with_numbers(1.12, 1.71, 4)
'T_{osc} = \\\\frac{t_{5} - t_1}{4} = \\\\frac{1.71 - 1.12}{4} = 0.1475\\\\ \\\\mathrm{s}'
"""

from __future__ import annotations

from flexlab.report.mathml import number_latex

__all__ = ["ARM_INERTIA", "BRYSON", "CART_MODEL", "COMPANION", "CONTROLLABILITY", "CONTROL_LAW",
           "EULER_LAGRANGE", "FREE_OSCILLATION", "LQI", "LQR_COST", "MOTOR_TORQUE",
           "POWER_SPECTRUM", "TWO_PEAKS", "cart_force", "lqr_cost_expanded",
           "period_with_numbers", "rotary_model", "rotary_state_space", "value"]

EULER_LAGRANGE = (
    r"\frac{d}{dt}\frac{\partial L}{\partial \dot{q}_i} - \frac{\partial L}{\partial q_i} = Q_i,"
    r"\qquad L = T - V",
)


def rotary_model(J: str) -> tuple[str, ...]:
    """Potential and kinetic energy, forces, Euler-Lagrange equations and motion of a servo
    with a spring-held body of inertia ``J`` (``J_l`` for the link, ``J_{arm}`` for the
    joint)."""
    return (
        r"V = \tfrac{1}{2} K_s \alpha^2",
        rf"T = \tfrac{{1}}{{2}} J_{{eq}}\dot{{\theta}}^2 + \tfrac{{1}}{{2}} {J}"
        r"\left(\dot{\theta} + \dot{\alpha}\right)^2",
        r"Q_1 = \tau - B_{eq}\dot{\theta}, \qquad Q_2 = -B_l\dot{\alpha}",
        rf"\left(J_{{eq}} + {J}\right)\ddot{{\theta}} + {J}\ddot{{\alpha}} + B_{{eq}}"
        r"\dot{\theta} = \tau",
        rf"{J}\ddot{{\theta}} + {J}\ddot{{\alpha}} + B_l\dot{{\alpha}} + K_s\alpha = 0",
        r"\ddot{\theta} = \frac{1}{J_{eq}}\left(\tau - B_{eq}\dot{\theta} + K_s\alpha\right)",
        rf"\ddot{{\alpha}} = \frac{{1}}{{J_{{eq}}}}\left(B_{{eq}}\dot{{\theta}} - \tau\right) - "
        rf"\frac{{K_s\left(J_{{eq}} + {J}\right)}}{{J_{{eq}} {J}}}\alpha",
    )


def rotary_state_space(J: str) -> str:
    """``A`` and ``B`` of the torque-input model with ``B_l = 0`` (pre-lab question 7)."""
    return (r"A = \begin{bmatrix} 0 & 0 & 1 & 0 \\ 0 & 0 & 0 & 1 \\ 0 & \frac{K_s}{J_{eq}} & "
            r"-\frac{B_{eq}}{J_{eq}} & 0 \\ 0 & -\frac{K_s(J_{eq} + " + J + r")}{J_{eq} " + J
            + r"} & \frac{B_{eq}}{J_{eq}} & 0 \end{bmatrix}, \qquad B = \begin{bmatrix} 0 \\ 0"
            r" \\ \frac{1}{J_{eq}} \\ -\frac{1}{J_{eq}} \end{bmatrix}")


MOTOR_TORQUE = (
    r"\tau = \frac{\eta_g K_g \eta_m k_t\left(V_m - K_g k_m \dot{\theta}\right)}{R_m}",
)

CART_MODEL = (
    r"T = \tfrac{1}{2} M_c \dot{x}_c^2 + \tfrac{1}{2} M_{c2}\dot{x}_2^2, \qquad V = \tfrac{1}{2}"
    r" K_s \left(x_2 - x_c\right)^2",
    r"Q_{x_c} = F_c - B_{eq}\dot{x}_c, \qquad Q_{x_2} = -B_{eq2}\dot{x}_2",
    r"\ddot{x}_c = \frac{1}{M_c}\left(F_c - B_{eq}\dot{x}_c + K_s\left(x_2 - x_c\right)\right)",
    r"\ddot{x}_2 = \frac{1}{M_{c2}}\left(-B_{eq2}\dot{x}_2 - K_s\left(x_2 - x_c\right)\right)",
)


def cart_force() -> str:
    """The cart's driving force from the motor voltage (lab 004 eq. 4)."""
    return (r"F_c = \frac{\eta_g K_g \eta_m K_t}{R_m r_{mp}} V_m - \frac{\eta_g K_g^2 \eta_m K_t "
            r"K_m}{R_m r_{mp}^2}\dot{x}_c")


FREE_OSCILLATION = (
    r"J\ddot{x} + B\dot{x} + Kx = 0 \;\Rightarrow\; s^2 + \frac{B}{J}s + \frac{K}{J} = s^2 + "
    r"2\zeta\omega_n s + \omega_n^2",
    r"T_{osc} = \frac{t_n - t_1}{n - 1}, \qquad \omega_d = \frac{2\pi}{T_{osc}}",
    r"\delta = \frac{1}{n - 1}\ln\frac{O_1}{O_n}, \qquad \zeta = \frac{1}{\sqrt{1 + "
    r"\left(2\pi/\delta\right)^2}}",
    r"\omega_n = \frac{\omega_d}{\sqrt{1 - \zeta^2}}, \qquad K = J\omega_n^2, \qquad "
    r"B = 2\zeta\omega_n J",
)

TWO_PEAKS = (
    r"\frac{p_1}{p_2} = e^{\zeta\omega_n T} = \exp\left(\frac{2\pi\zeta}{\sqrt{1 - "
    r"\zeta^2}}\right) \;\Rightarrow\; \zeta = \frac{1}{\sqrt{1 + \left(2\pi/\ln(p_1/p_2)"
    r"\right)^2}}",
    r"\omega_d = \frac{2\pi}{T}, \qquad \omega_n = \frac{\omega_d}{\sqrt{1 - \zeta^2}}, \qquad "
    r"K_s = M_{c2}\,\omega_n^2, \qquad B_{eq2} = 2\zeta\omega_n M_{c2}",
)

POWER_SPECTRUM = (
    r"P_g = \lim_{T \to \infty}\frac{1}{2T}\int_{-T}^{T} g^2(t)\,dt",
    r"Y_k = \sum_{j=0}^{n-1} y_j e^{-2\pi i jk/n}, \qquad P_k = \frac{2\left|Y_k\right|^2}{N}"
    r", \qquad f_k = \frac{k}{n\,T_s}",
    r"K_s = J_{arm}\,\omega_n^2",
)

ARM_INERTIA = (
    r"J_{arm} = \frac{m_1 L_1^2}{3} + \frac{m_2 L_2^2}{12} + m_2 d_{12}^2",
)

LQR_COST = (
    r"J = \int_0^{\infty}\left(x^\top Q x + u^\top R u\right)dt",
    r"A^\top P + P A - P B R^{-1} B^\top P + Q = 0, \qquad K = R^{-1} B^\top P",
)


def lqr_cost_expanded(names: tuple[str, ...], u: str = "V_m") -> str:
    """The cost with a diagonal ``Q`` written out (pre-lab question 2 of workbook 000)."""
    terms = " + ".join(f"q_{i} {n}^2" for i, n in enumerate(names, start=1))
    return rf"J = \int_0^{{\infty}}\left({terms} + R\,{u}^2\right)dt"


CONTROL_LAW = (
    r"u = K\left(x_d - x\right) \;\Rightarrow\; \dot{x} = \left(A - BK\right)x + BKx_d",
)

BRYSON = (
    r"Q = \mathrm{diag}\left(\frac{1}{x_{i,\max}^2}\right), \qquad R = \frac{1}{u_{\max}^2}",
)

LQI = (
    r"\dot{x}_i = x_2 - x_d, \qquad x_a = \begin{bmatrix} x \\ x_i \end{bmatrix}, \qquad "
    r"J = \int_0^{\infty}\left(x_a^\top Q x_a + R\,u^2\right)dt",
    r"u = K\left(x_{ref} - x\right) + K_i\int\left(x_d - x_2\right)dt",
)

CONTROLLABILITY = (
    r"T = \begin{bmatrix} B & AB & A^2B & A^3B \end{bmatrix}, \qquad \mathrm{rank}\,T = n",
)

COMPANION = (
    r"\det(sI - A) = s^4 + a_3 s^3 + a_2 s^2 + a_1 s + a_0",
    r"\bar{A} = \begin{bmatrix} 0 & 1 & 0 & 0 \\ 0 & 0 & 1 & 0 \\ 0 & 0 & 0 & 1 \\ -a_0 & -a_1"
    r" & -a_2 & -a_3 \end{bmatrix}, \qquad \bar{B} = \begin{bmatrix} 0 \\ 0 \\ 0 \\ 1"
    r"\end{bmatrix}",
    r"T_c = \begin{bmatrix} \bar{B} & \bar{A}\bar{B} & \bar{A}^2\bar{B} & \bar{A}^3\bar{B}"
    r"\end{bmatrix}, \qquad W = T T_c^{-1}, \qquad W^{-1} A W = \bar{A}, \quad "
    r"W^{-1} B = \bar{B}",
    r"\bar{K} = \begin{bmatrix} d_0 - a_0 & d_1 - a_1 & d_2 - a_2 & d_3 - a_3 \end{bmatrix},"
    r" \qquad K = \bar{K} W^{-1}",
    r"p_{1,2} = -\zeta\omega_n \pm j\,\omega_n\sqrt{1 - \zeta^2}",
)


def value(v, digits: int = 4) -> str:
    """A number for an equation (:func:`flexlab.report.mathml.number_latex`)."""
    return number_latex(v, digits=digits)


def period_with_numbers(t1: float, tn: float, periods: int, *, last: int | None = None) -> str:
    """``T_osc = (t_n - t_1) / (n - 1)`` with numbers (periods counted between peaks)."""
    n = last if last is not None else periods + 1
    return (rf"T_{{osc}} = \frac{{t_{{{n}}} - t_1}}{{{periods}}} = \frac{{{value(tn)} - "
            rf"{value(t1)}}}{{{periods}}} = {value((tn - t1) / periods)}\ \mathrm{{s}}")
