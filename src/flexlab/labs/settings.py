"""A lab run's settings beside its workbook's, with the source of each and every deviation.

The workbook's setting is each lab's default; an option that changes it is a deviation.
Each lab lists its settings (:attr:`flexlab.labs.base.Lab.workbook_settings`): results.json
holds them under ``settings`` with the names of the deviations under ``deviations``, and
the report shows them as one table.

Examples
--------
>>> s = Setting("setpoint slew", "3000 deg/s", "3000 deg/s", "seed 003 part C")
>>> s.deviation
False
>>> Setting("run length", "6.06 s", "10 s", "seed 003 part C").to_dict()["deviation"]
True
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["Setting", "band_setting", "setpoint_settings", "settings_part"]


@dataclass(frozen=True)
class Setting:
    """One setting of a run and the workbook's.

    Attributes
    ----------
    name : str
        What is set (``"setpoint slew"``).
    value : str
        The run's setting, with its unit.
    workbook : str
        The workbook's setting (or, where the workbook is silent, what flexlab does and
        why, in ``source``).
    source : str
        Where the workbook's setting comes from (``"seed 003 part C"``).
    why : str
        Why flexlab's default differs from the workbook's, when it does.
    """

    name: str
    value: str
    workbook: str
    source: str
    why: str = ""

    @property
    def deviation(self) -> bool:
        """Whether the run's setting differs from the workbook's."""
        return self.value != self.workbook

    def to_dict(self) -> dict[str, Any]:
        """Plain description."""
        return {"name": self.name, "value": self.value, "workbook": self.workbook,
                "source": self.source, "deviation": self.deviation, "why": self.why}


def settings_part(settings: Sequence[Setting]) -> dict[str, Any]:
    """``results.json``'s ``settings`` and ``deviations`` entries."""
    return {"settings": [s.to_dict() for s in settings],
            "deviations": [s.name for s in settings if s.deviation]}


def _number(value: float) -> str:
    return f"{float(value):g}"


def setpoint_settings(*, amplitude: float, unit: str, frequency_Hz: float,
                      slew_per_s: float | None, rate_limit: float | None,
                      workbook_amplitude: float, workbook_slew_per_s: float | None,
                      amplitude_source: str, slew_source: str) -> list[Setting]:
    """The square wave's amplitude, frequency and rate limiter, beside the workbook's.

    The slew is on the unit wave before the amplitude gain, so ``slew * amplitude`` is the
    setpoint's rate; ``rate_limit`` (on the output) replaces it when given.
    """
    def limiter(slew: float | None, rate: float | None, amp: float) -> str:
        if rate is not None:
            return f"rate limit {_number(rate)} {unit}/s on the output"
        if slew is None:
            return "none (each edge in one sample)"
        return f"slew {_number(slew)} /s on the unit wave ({_number(slew * amp)} {unit}/s)"

    return [
        Setting("setpoint amplitude", f"+-{_number(amplitude)} {unit}",
                f"+-{_number(workbook_amplitude)} {unit}", amplitude_source),
        Setting("setpoint frequency", f"{_number(frequency_Hz)} Hz", "0.33 Hz", amplitude_source),
        Setting("setpoint rate limiter", limiter(slew_per_s, rate_limit, amplitude),
                limiter(workbook_slew_per_s, None, workbook_amplitude), slew_source),
    ]


def band_setting(*, band: float, rule: str, workbook_band: float, source: str) -> Setting:
    """The settling band, as a percentage of the level or of the step."""
    def text(b: float, r: str) -> str:
        return f"{100 * b:g} % of the {'commanded level' if r == 'level' else 'step size'}"

    return Setting("settling band", text(band, rule), text(workbook_band, "level"), source)


#: How each state estimator is described.
ESTIMATE_DESCRIPTIONS = {"kalman": "steady-state Kalman filter of the identified model",
                         "high-gain-observer": "high-gain observers",
                         "filtered-derivative": "filtered derivatives"}


def _tracking_settings(config, *, amplitude: float, unit: str, rate_limit: float | None,
                      workbook_amplitude: float, workbook_slew_per_s: float | None,
                      amplitude_source: str, slew_source: str, workbook_duration: str,
                      duration_source: str, workbook_band: float,
                      band_source: str) -> list[Setting]:
    """The tracking run's setpoint, length and settling band, beside the workbook's.

    ``config`` gives the run's frequency, slew, run length, band and band rule; the
    amplitude and rate limit, in the lab's unit, are passed as they are named differently
    from lab to lab.  See :func:`setpoint_settings` and :func:`band_setting`.
    """
    return [
        *setpoint_settings(amplitude=amplitude, unit=unit, frequency_Hz=config.frequency_Hz,
                           slew_per_s=config.slew_per_s, rate_limit=rate_limit,
                           workbook_amplitude=workbook_amplitude,
                           workbook_slew_per_s=workbook_slew_per_s,
                           amplitude_source=amplitude_source, slew_source=slew_source),
        Setting("tracking run length", f"{config.tracking_duration_s:g} s", workbook_duration,
                duration_source),
        band_setting(band=config.settling_band, rule=config.band_rule,
                     workbook_band=workbook_band, source=band_source),
    ]


def link_settings(config) -> tuple[Setting, ...]:
    """The rotary flexible link run's settings beside workbooks 000 and 003's."""
    from flexlab.labs.link_vibration import CHIRP, MODE_SINE_AMPLITUDES_V, MODE_SINE_DURATION_S


    if config.q is not None or config.r is not None:
        design = "weights given by the user"
    elif config.rig_tuning:
        design = "q3 tuned in simulation, then on the rig"
    else:
        design = "every weight tuned on the identified model (flexlab 0.1.0)"
    estimate = ESTIMATE_DESCRIPTIONS[config.estimator]
    return (
        *_tracking_settings(config, amplitude=config.amplitude_deg, unit="deg",
                           rate_limit=config.rate_limit_deg_s, workbook_amplitude=30.0,
                           workbook_slew_per_s=100.0,
                           amplitude_source="workbook 000 sec. 3.4.1",
                           slew_source="seed 003 part C (rising and falling slew 100, -100)",
                           workbook_duration="10 s", duration_source="seed 003 part C",
                           workbook_band=0.02,
                           band_source="workbook 000 sec. 3.1 (2 %), as a fraction of the "
                                       "level (workbook 001 sec. 3.1's rule)"),
        Setting("LQR weights", design, "q3 tuned in simulation, then on the rig",
                "workbook 000 sec. 3.4.1 step 5 and sec. 3.4.2 steps 9-11"),
        Setting("state estimate", estimate, "filtered derivatives",
                "workbook 000 sec. 3.4 (the filtered derivatives of its controller)",
                why="the 5 Hz filter the strain gauge's second mode needs lags the link "
                    "mode: with it the servo settles in 0.57-0.86 s on units 0-9 (limit "
                    "0.5 s); the filtered derivatives are run beside it with the same gain"
                if config.estimator == "kalman" else ""),
        Setting("free oscillation record", f"{config.free_oscillation_s:g} s", "5 s",
                "workbook 000 sec. 2.3.1 step 2"),
        Setting("chirp", f"{CHIRP.start_Hz:g} -> {CHIRP.stop_Hz:g} Hz in "
                f"{CHIRP.duration_s:g} s, {CHIRP.amplitude:g} V",
                f"{CHIRP.start_Hz:g} -> {CHIRP.stop_Hz:g} Hz in {CHIRP.duration_s:g} s, "
                f"{CHIRP.amplitude:g} V", "seed 003 part A (0.1 Hz, 0.4 Hz/s, 60 s; the "
                "amplitude is not given: 1.5 V keeps the first resonance near half the 25 deg "
                "limit)"),
        Setting("mode-shape sine", f"{MODE_SINE_AMPLITUDES_V[0]:g} V, "
                f"{MODE_SINE_DURATION_S:g} s", "3 V, 20 s", "seed 003 part A"),
    )


def joint_settings(config) -> tuple[Setting, ...]:
    """The rotary flexible joint run's settings beside workbook 001's."""
    poles = (f"zeta {config.zeta:g}, wn {config.wn:g} rad/s, "
             f"{', '.join(f'{p:g}' for p in config.extra_poles)}"
             if config.poles is None else
             ", ".join(str(complex(p)) for p in config.poles))
    estimate = ESTIMATE_DESCRIPTIONS[config.estimator]
    return (
        *_tracking_settings(config, amplitude=config.amplitude_deg, unit="deg",
                           rate_limit=config.rate_limit_deg_s, workbook_amplitude=20.0,
                           workbook_slew_per_s=100.0,
                           amplitude_source="workbook 001 sec. 3.4.2",
                           slew_source="workbook 001's rate limiter block; its value from "
                                       "seed 003 part C (100 /s), the only one the seeds give",
                           workbook_duration="10 s",
                           duration_source="workbook 001 sec. 3.4.2 (the scopes keep the last "
                                           "10 s)",
                           workbook_band=0.04,
                           band_source="workbook 001 sec. 3.1 (20 +- 0.8 deg)"),
        Setting("closed-loop poles", poles, "zeta 0.6, wn 20 rad/s, -30, -40",
                "workbook 001 sec. 3.1",
                why="the workbook's poles ask about 12.5 V of the amplifier and swing the arm "
                    "to 14-17 deg at the 2000 deg/s edges (limits 10 V, 12.5 deg); they are "
                    "still designed, simulated and run as workbook_design"),
        Setting("state estimate", estimate, "high-gain observers",
                "workbook 001 sec. 3.4 (the observers of its controller)",
                why="fewer encoder-count voltage spikes for the same gain; the observers and "
                    "filtered derivatives run beside it" if config.estimator == "kalman"
                else ""),
        Setting("sine sweep", f"{config.sweep_start_Hz:g} -> {config.sweep_stop_Hz:g} Hz in "
                f"{config.sweep_duration_s:g} s", "1 -> 5 Hz in 15 s",
                "workbook 001 sec. 2.3.1"),
    )


def cart_settings(config) -> tuple[Setting, ...]:
    """The linear flexible joint run's settings beside workbook 004's."""
    rate = None if config.rate_limit_mm_s is None else config.rate_limit_mm_s
    return (
        *_tracking_settings(config, amplitude=config.amplitude_mm, unit="mm", rate_limit=rate,
                           workbook_amplitude=20.0, workbook_slew_per_s=None,
                           amplitude_source="workbook 004 in-lab step 2",
                           slew_source="workbook 004 in-lab step 2 (a square wave, no "
                                       "limiter)",
                           workbook_duration="6.06 s",
                           duration_source="not given by workbook 004: two periods of the "
                                           "0.33 Hz wave",
                           workbook_band=0.05, band_source="workbook 004 specifications (5 %)"),
        Setting("LQI integrator", config.integrator + (" with anti-windup"
                                                       if config.anti_windup else ""),
                "plain", "workbook 004 (an integrator of x_2's error with gain Ki)"),
        Setting("free response record", f"{config.free_oscillation_s:g} s", "8 s",
                "workbook 004 in-lab 7.2 step 3 (at least 8 s)"),
    )
