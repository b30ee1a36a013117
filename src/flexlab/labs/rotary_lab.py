"""What the two rotary labs (the flexible link and the flexible joint) share.

Both put an SRV02 servo through the same experiment: the servo angle ``theta`` tracks a
rate-limited square wave while the flexible part's deflection ``alpha`` stays inside a
software limit, checked against the same four kinds of specification.  This module holds
that common ground once:

* :func:`specs` -- the settling time, overshoot, deflection and voltage specs;
* :class:`RotaryTrackingConfig` -- the square-wave, band, estimator and validation
  options both configurations have, and the tracking experiment they make;
* :func:`runtime_controller_of` -- the lab contract's runtime controller made of a
  lab's own controller and its configuration;
* :func:`summary_lines` -- the terminal lines after a run.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from flexlab.analysis.specs import Spec
from flexlab.errors import DesignError
from flexlab.labs.base import LabConfig
from flexlab.report.text import stage_line
from flexlab.rigs.loop import SafetyLimits
from flexlab.signals import workbook_square_wave
from flexlab.tracking import TrackingSetup, angle
from flexlab.units import RAD_PER_DEG

__all__ = ["RotaryTrackingConfig", "runtime_controller_of", "specs", "summary_lines"]


def specs(*, overshoot_percent: float, body: str,
                 max_deflection_deg: float) -> tuple[Spec, ...]:
    """The specifications of a rotary lab's tracking stages.

    Parameters
    ----------
    overshoot_percent : float
        Largest percent overshoot of the servo angle.
    body : str
        What deflects (``"link"``, ``"arm"``), for the deflection spec's label.
    max_deflection_deg : float
        Largest deflection of ``body`` (deg).

    Returns
    -------
    tuple of Spec
        Settling time (0.5 s), overshoot, deflection and motor voltage (10 V).

    Examples
    --------
    >>> [s.limit for s in specs(overshoot_percent=5.0, body="arm",
    ...                                max_deflection_deg=12.5)]
    [0.5, 5.0, 12.5, 10.0]
    """
    return (
        Spec("settling_time", "Servo angle settling time", "settling_time_s", 0.5, "s"),
        Spec("overshoot", "Servo angle percent overshoot", "overshoot_percent",
             overshoot_percent, "%"),
        Spec("deflection", f"Maximum {body} deflection", "max_abs_deflection_deg",
             max_deflection_deg, "deg"),
        Spec("voltage", "Maximum motor voltage", "max_abs_voltage_V", 10.0, "V"),
    )


@dataclass(frozen=True, kw_only=True)
class RotaryTrackingConfig(LabConfig):
    """The options both rotary labs' runs have (keyword-only; each lab adds its own).

    Attributes
    ----------
    amplitude_deg, frequency_Hz : float
        The square-wave setpoint of the servo angle.
    slew_per_s : float or None
        The rate limiter's slew on the unit wave, before the amplitude gain (seed 003:
        100 per second); ``None`` for a plain square wave.
    rate_limit_deg_s : float or None
        A rate limit stated on the output instead (deg/s; flexlab 0.1.0 used 286.5);
        given, it replaces ``slew_per_s``.
    tracking_duration_s : float
        Length of each closed-loop run (10 s).
    settling_band : float
        Settling band as a fraction.
    band_rule : {"level", "step"}
        What the band is a fraction of: the commanded level (the workbooks') or the step
        size (flexlab 0.1.0's).
    estimator : str
        The state estimate of the closed-loop stages (the lab's ``ESTIMATORS``).
    validation_step_V, validation_pulse_V : float
        Inputs of the model validation.
    """

    amplitude_deg: float = 30.0
    frequency_Hz: float = 0.33
    slew_per_s: float | None = 100.0
    rate_limit_deg_s: float | None = None
    tracking_duration_s: float = 10.0
    settling_band: float = 0.02
    band_rule: str = "level"
    estimator: str = "kalman"
    validation_step_V: float = 1.0
    validation_pulse_V: float = 3.0

    def estimation_options(self) -> dict[str, Any]:
        """The keywords of the lab's ``controller`` this configuration sets: the estimator
        (a lab adds the bandwidths of its velocity estimates)."""
        return {"estimator": self.estimator}

    def square_wave_setup(self, specs: tuple[Spec, ...], deflection_limit_rad: float,
                          deflection_label: str) -> TrackingSetup:
        """The square-wave tracking experiment of the servo angle ``theta``.

        Parameters
        ----------
        specs : tuple of Spec
            The lab's specifications (:func:`specs`).
        deflection_limit_rad : float
            The software limit on ``alpha``: beyond it the output goes to 0 V.
        deflection_label : str
            What ``alpha`` is, for people (e.g. ``"link deflection α"``).

        Returns
        -------
        TrackingSetup
        """
        rate = None if self.rate_limit_deg_s is None else self.rate_limit_deg_s * RAD_PER_DEG
        wave = workbook_square_wave(self.amplitude_deg * RAD_PER_DEG,
                                    frequency_Hz=self.frequency_Hz, slew_per_s=self.slew_per_s,
                                    rate_limit_per_s=rate)
        return TrackingSetup(setpoint=wave, duration_s=self.tracking_duration_s,
                             settling_band=self.settling_band, specs=specs,
                             limits=SafetyLimits({"alpha": deflection_limit_rad}),
                             position=angle("theta", "servo angle θ"),
                             deflection=angle("alpha", deflection_label),
                             band_rule=self.band_rule)


def runtime_controller_of(controller: Callable[..., Any],
                              config_type: type[RotaryTrackingConfig],
                              plant: str) -> Callable[..., Any]:
    """A rotary lab's :attr:`~flexlab.labs.base.Lab.runtime_controller`.

    Parameters
    ----------
    controller : callable
        The lab's controller, ``(gain, setpoint, *, sample_time_s, partial, model,
        max_voltage_V, **config.estimation_options())``.
    config_type : type
        The lab's configuration (its default when none is given).
    plant : str
        The plant's name, for the error an integral gain gets.

    Returns
    -------
    callable
        ``(gain, setpoint, *, sample_time_s, max_voltage_V=10, partial=False,
        integral_gain=0, config=None, model=None) -> controller``: the lab's controller
        with the configuration's estimator (the Kalman filter of ``model``, default the
        nominal model, or velocity estimates); it has no integral action.
    """

    def runtime_controller(gain, setpoint, *, sample_time_s: float,
                           max_voltage_V: float = 10.0, partial: bool = False,
                           integral_gain: float = 0.0,
                           config: RotaryTrackingConfig | None = None, model: Any = None):
        if integral_gain:
            raise DesignError(f"the {plant}'s controller has no integral action")
        config = config or config_type()
        return controller(gain, setpoint, sample_time_s=sample_time_s, partial=partial,
                          model=model, max_voltage_V=max_voltage_V,
                          **config.estimation_options())

    runtime_controller.__doc__ = (f"The {plant}'s controller for ``gain`` with the "
                                  "configuration's estimator (no integral action).")
    return runtime_controller


def summary_lines(results: Mapping[str, Any], *, identified_from: str,
                         gain_note: str = "") -> list[str]:
    """A few lines for the terminal after a rotary lab's run.

    Parameters
    ----------
    results : mapping
        The run's JSON-ready results.
    identified_from : str
        Where the natural frequency came from, after ``rad/s`` (e.g. ``" from the
        sweep's spectrum"``; empty for none).
    gain_note : str
        Said after the gain (e.g. ``" (poles placed)"``).

    Returns
    -------
    list of str
        The identified stiffness (and the twin's true one), the gain, and one line per
        tracking stage (simulation, full- and partial-state feedback).
    """
    ident = results["identification"]
    line = (f"identified Ks = {ident['stiffness_Nm_per_rad']:.4f} N*m/rad "
            f"(wn = {ident['natural_frequency_rad_s']:.3f} rad/s{identified_from})")
    true = results["rig"].get("true_parameters", {})
    if "Ks" in true:
        line += f"; the twin's true Ks = {true['Ks']:.4f}"
    gain = ", ".join(f"{v:.4g}" for v in results["design"]["K"])
    return [line, f"K = [{gain}]{gain_note}"] + [
        stage_line(stage, results[stage], ("|alpha|max", "max_abs_deflection_deg", "deg", 3))
        for stage in ("simulation", "full_state", "partial_state")]
