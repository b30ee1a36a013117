"""The experiment loop: timing, safety limits and logging, the same for every rig.

:func:`run_experiment` steps a controller against a rig one sample at a time and
records everything into a :class:`~flexlab.runs.Run`.  Safety is enforced here,
not in the rigs, so that a real unit gets exactly the protection the twin gets:

* the command is clipped to the rig's ``max_voltage_V`` (the demand is recorded);
* a reading beyond a limit (e.g. ``|alpha| > 25 deg``), a non-finite reading or a
  non-finite controller output sets
  the output to 0 V **from that very sample**, stops the run and keeps the data;
* on any exception and on Ctrl-C the rig's context manager leaves the motor at
  0 V; Ctrl-C raises :class:`ExperimentInterrupted` carrying the partial run;
* SIGINT, SIGTERM and SIGHUP only set a flag while a run goes on
  (:mod:`flexlab.rigs.interrupts`), checked every sample: 0 V, then
  :class:`ExperimentInterrupted` with the partial run and the signal's exit code;
* a rig may end a run itself with :class:`~flexlab.errors.RigStop` (a missed
  deadline, its watchdog, a limit of its wiring): the run ends there like a limit stop
  (with ``meta["rig_fault"]`` when the stop is the rig's own failure);
  any other :class:`~flexlab.errors.RigError` becomes :class:`ExperimentFailed`
  carrying the partial run;
* with ``sink=`` every sample is also handed to the sink as it is recorded (streamed
  to disk by :class:`~flexlab.rigs.sink.StreamSink`).

A rig that offers ``run_compiled`` (the virtual twins, the linear-model rig) and a
controller that offers ``linear_form`` run the whole experiment compiled
(:mod:`flexlab.rigs.compiled`): the same :class:`~flexlab.runs.Run` -- signals, names,
meta, stop reason, limits -- in a fraction of the time.  ``FLEXLAB_TWIN=python`` or a
rig made with ``compiled=False`` keeps the step-by-step Python loop, and so do a run
with a sink and a rig with a real clock.  A signal during a compiled run (it lasts
well under a second, and no motor is driven) ends the experiment when the run returns,
with its samples kept.
"""

from __future__ import annotations

import math
import signal
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from flexlab.errors import RigError, RigStop
from flexlab.rigs.base import Rig
from flexlab.rigs.interrupts import Interrupted, StopRequest, signal_name, stop_signals
from flexlab.runs import SIGNAL_UNITS, Run


class Controller(Protocol):
    """What the loop needs from a controller."""

    def reset(self) -> None: ...

    def step(self, k: int, readings: dict[str, float]) -> tuple[float, dict[str, float]]: ...


@dataclass(frozen=True)
class SafetyLimits:
    """Software limits on sensor readings: ``{name: max_abs}`` in SI units."""

    max_abs: Mapping[str, float] = field(default_factory=dict)

    def violation(self, readings: Mapping[str, float]) -> str | None:
        """Why the readings break a limit, or ``None``."""
        for name, value in readings.items():
            if not math.isfinite(value):
                return f"reading {name!r} is not finite ({value})"
        for name, limit in self.max_abs.items():
            value = readings.get(name)
            if value is not None and abs(value) > limit:
                return (f"|{name}| = {_show(name, abs(value))} exceeded the "
                        f"{_show(name, limit)} limit")
        return None


def _show(name: str, value: float) -> str:
    """A reading for people: angles in degrees, lengths in millimetres, else SI."""
    unit = SIGNAL_UNITS.get(name)
    if unit == "rad":
        return f"{np.degrees(value):.1f} deg"
    if unit == "m":
        return f"{value * 1000:.1f} mm"
    return f"{value:.4g} {unit}" if unit else f"{value:.4g}"


class ExperimentInterrupted(Interrupted):
    """Ctrl-C, SIGTERM or SIGHUP during an experiment; ``run`` holds the data recorded so far.

    A :class:`KeyboardInterrupt` (through :class:`~flexlab.rigs.interrupts.Interrupted`);
    ``signum`` is the signal and ``exit_code`` the status to exit with (130, 143, 129).
    """

    def __init__(self, run: Run, signum: int = signal.SIGINT) -> None:
        super().__init__(signum, f"experiment interrupted by {signal_name(signum)}; "
                                 "motor at 0 V")
        self.run = run


class ExperimentFailed(RigError):
    """The rig failed during an experiment (a HIL error, ...); ``run`` holds the data so far."""

    def __init__(self, message: str, run: Run) -> None:
        super().__init__(message)
        self.run = run


class Sink(Protocol):
    """Where the loop streams samples during a run (:class:`flexlab.rigs.sink.StreamSink`)."""

    def begin(self, info: Mapping[str, Any]) -> None: ...

    def append(self, time_s: float, values: Mapping[str, float]) -> None: ...

    def end(self, info: Mapping[str, Any]) -> None: ...


def run_experiment(rig: Rig, controller: Controller, *, duration_s: float,
                   experiment: str = "closed_loop", limits: SafetyLimits | None = None,
                   prepare_options: Mapping[str, Any] | None = None,
                   meta: Mapping[str, Any] | None = None, sink: Sink | None = None) -> Run:
    """Run ``controller`` on ``rig`` for ``duration_s`` seconds.

    Parameters
    ----------
    rig : Rig
        The plant (opened and closed here, as a context manager).
    controller : Controller
        Computes the voltage from the readings each sample.
    duration_s : float
        Length of the experiment.
    experiment : str
        Passed to ``rig.prepare`` (``closed_loop``, ``open_loop``, ``free_oscillation``).
    limits : SafetyLimits, optional
        Software limits checked on every sample.
    prepare_options : mapping, optional
        Options for ``rig.prepare``.
    meta : mapping, optional
        Extra provenance to record.
    sink : Sink, optional
        Receives every sample as it is recorded (e.g. a
        :class:`~flexlab.rigs.sink.StreamSink` writing it to disk) and, at the end, how
        the run ended; a sink that fails does not stop the run (``meta["stream_error"]``).

    Returns
    -------
    Run
        ``time``, the readings, ``voltage`` (applied), and the controller's
        signals; ``meta["stop_reason"]`` is set when a limit, or the rig
        (:class:`~flexlab.errors.RigStop`), stopped the run.

    Raises
    ------
    ExperimentInterrupted
        On SIGINT, SIGTERM or SIGHUP (checked every sample), with the partial run.
    ExperimentFailed
        When the rig raises a :class:`~flexlab.errors.RigError`, with the partial run.
    """
    if not duration_s > 0:
        raise ValueError(f"duration must be positive; got {duration_s}")
    limits = limits or SafetyLimits()
    dt = rig.sample_time_s
    n = int(round(duration_s / dt))
    log: dict[str, list[float]] = {}
    times: list[float] = []
    stop_reason = None
    rig_fault = False  # the rig stopped the run for its own failure (timing, watchdog)
    status = "complete"
    stream_error: list[str] = []
    sink_open = False

    def record(k: int, time_s: float, values: Mapping[str, float]) -> None:
        times.append(time_s)
        for key, val in values.items():
            col = log.get(key)
            if col is None:  # a signal that appears late is padded with NaN before it
                col = log[key] = [math.nan] * k
            col.append(val)
        if sink is not None and not stream_error:
            try:
                sink.append(time_s, values)
            except Exception as exc:  # the run matters more than its copy on disk
                stream_error.append(str(exc))

    def finish(compiled_signals: dict[str, np.ndarray] | None = None) -> Run:
        length = len(times)
        signals = {k: np.asarray((v + [math.nan] * length)[:length]) for k, v in log.items()}
        t = np.asarray(times)
        if compiled_signals is not None:
            signals = compiled_signals
            t = np.arange(compiled_signals["voltage"].size) * dt
        info = {"experiment": experiment, "sample_time_s": dt, "duration_s": duration_s,
                "rig": rig.provenance(), "stop_reason": stop_reason, **(meta or {})}
        info["lab"] = rig.lab
        if rig_fault:
            info["rig_fault"] = True
        if stream_error:
            info["stream_error"] = stream_error[0]
        return Run(t, signals, info)

    # a real rig may run late: it says when each sample was read; the twins keep k * dt
    rig_clock = getattr(rig, "clock_s", None)

    def clock(k: int) -> float:
        return rig_clock() if rig_clock is not None else k * dt

    def interrupted(stop: StopRequest) -> ExperimentInterrupted:
        nonlocal stop_reason, status
        signum = stop.signum or signal.SIGINT
        stop_reason = ("interrupted by the user; output set to 0 V" if signum == signal.SIGINT
                       else f"stopped by {signal_name(signum)}; output set to 0 V")
        status = "interrupted"
        return ExperimentInterrupted(finish(), signum)

    controller.reset()
    with stop_signals() as stop:  # SIGINT, SIGTERM, SIGHUP: a flag read every sample
        try:
            compiled = None if sink is not None else _run_compiled(
                rig, controller, n, experiment, prepare_options, limits)
        except KeyboardInterrupt:  # raised inside a compiled run: nothing recorded, 0 V
            stop.set(getattr(sys.exc_info()[1], "signum", signal.SIGINT))
            raise interrupted(stop) from None
        if compiled is not None:
            signals, stop_reason = compiled
            if stop:  # a signal during the compiled run: the samples are kept
                raise ExperimentInterrupted(finish(signals), stop.signum or signal.SIGINT)
            return finish(signals)
        try:
            with rig:
                rig.prepare(experiment, **dict(prepare_options or {}))
                if sink is not None:
                    sink.begin({"experiment": experiment, "sample_time_s": dt, "lab": rig.lab,
                                "duration_s": duration_s, **(meta or {})})
                    sink_open = True
                stop_reason, rig_fault = _sample_loop(
                    rig, controller, n=n, limits=limits, stop=stop, record=record,
                    recorded=lambda: len(times), clock=clock, interrupted=interrupted)
                if stop_reason is not None:
                    status = "stopped"
        except (ExperimentInterrupted, ExperimentFailed):
            raise
        except RigError as exc:  # a HIL error mid-run, or on closing: keep what was measured
            status = "failed"
            raise ExperimentFailed(str(exc), finish()) from exc
        finally:
            if sink_open:
                try:
                    sink.end({"status": status if sys.exc_info()[0] is None or
                              status != "complete" else "failed",
                              "stop_reason": stop_reason})
                except Exception as exc:
                    stream_error.append(str(exc))
        if stop:  # a signal while the rig was being closed
            raise interrupted(stop)
    return finish()


def _sample_loop(rig: Rig, controller: Controller, *, n: int, limits: SafetyLimits,
                 stop: StopRequest, record: Callable[[int, float, Mapping[str, float]], None],
                 recorded: Callable[[], int], clock: Callable[[int], float],
                 interrupted: Callable[[StopRequest], ExperimentInterrupted]
                 ) -> tuple[str | None, bool]:
    """The Python loop's ``n`` samples on an open, prepared ``rig``: read, check the
    limits, step the controller, clip, write, wait.

    Returns ``(stop_reason, rig_fault)``: why the run stopped early (``None`` when it ran
    to the end; 0 V was written before), and whether the rig stopped it for its own
    failure.  A stop request or a stray KeyboardInterrupt writes 0 V and raises
    ``interrupted(stop)``.
    """
    dt, vmax = rig.sample_time_s, rig.max_voltage_V
    k = 0
    try:
        for k in range(n):
            if stop:
                rig.write(0.0)
                raise interrupted(stop)
            readings = rig.read()
            problem = limits.violation(readings)
            if problem is not None:
                rig.write(0.0)
                record(k, clock(k), {**readings, "voltage": 0.0})
                return f"stopped at t = {k * dt:.3f} s: {problem}; output set to 0 V", False
            demand, extra = controller.step(k, readings)
            if not math.isfinite(demand):
                rig.write(0.0)
                record(k, clock(k), {**readings, **extra, "voltage": 0.0})
                return (f"stopped at t = {k * dt:.3f} s: the controller's output is not "
                        f"finite ({demand}); output set to 0 V"), False
            applied = min(max(demand, -vmax), vmax)
            rig.write(applied)
            record(k, clock(k), {**readings, **extra, "voltage": applied})
            rig.wait()
    except RigStop as exc:  # the rig has set 0 V itself (it may refuse writes)
        if exc.readings is not None and recorded() == k:  # the sample that tripped
            record(k, clock(k), {**exc.readings, "voltage": 0.0})
        return f"stopped at t = {k * dt:.3f} s: {exc}; output set to 0 V", exc.fault
    except ExperimentInterrupted:
        raise
    except KeyboardInterrupt:  # raised by something else than our handler
        stop.set(getattr(sys.exc_info()[1], "signum", signal.SIGINT))
        rig.write(0.0)
        raise interrupted(stop) from None
    return None, False


def linear_form_of(controller: Any, n_samples: int):
    """The controller's linear form for ``n_samples``, or ``None``.

    ``None`` also when a subclass redefines ``step()`` below the class that wrote
    ``linear_form()`` (the form would not be what the subclass does).
    """
    make = getattr(controller, "linear_form", None)
    if make is None:
        return None
    mro = type(controller).__mro__
    owner_step = next((c for c in mro if "step" in c.__dict__), None)
    owner_form = next((c for c in mro if "linear_form" in c.__dict__), None)
    if owner_step is not owner_form:
        return None
    return make(n_samples)


def _run_compiled(rig: Rig, controller: Controller, n: int, experiment: str,
                  prepare_options: Mapping[str, Any] | None, limits: SafetyLimits
                  ) -> tuple[dict[str, np.ndarray], str | None] | None:
    """The experiment run compiled: ``(signals, stop_reason)``, or ``None`` to step it."""
    runner = getattr(rig, "run_compiled", None)
    if runner is None or getattr(rig, "clock_s", None) is not None:
        return None
    form = linear_form_of(controller, n)
    if form is None or not set(form.positions) <= set(rig.sensor_names):
        return None
    with rig:
        rig.prepare(experiment, **dict(prepare_options or {}))
        try:
            result = runner(form, n, dict(limits.max_abs))
        finally:
            rig.write(0.0)
    if result is None:
        return None
    names = tuple(rig.sensor_names)
    signals = {name: result.readings[:, i] for i, name in enumerate(names)}
    k, dt = result.stop_sample, rig.sample_time_s
    if not (result.stop_kind == 1 and k == 0):  # a limit at the first sample: no step() ran
        signals.update(result.signals)
    signals["voltage"] = result.applied
    stop_reason = None
    if result.stop_kind == 1:
        problem = limits.violation({nm: float(result.readings[k, i]) for i, nm in enumerate(names)})
        stop_reason = f"stopped at t = {k * dt:.3f} s: {problem}; output set to 0 V"
    elif result.stop_kind == 2:
        demand = float(result.demand[k])
        stop_reason = (f"stopped at t = {k * dt:.3f} s: the controller's output is not "
                       f"finite ({demand}); output set to 0 V")
    finished = getattr(controller, "linear_form_finished", None)
    if finished is not None:
        finished(result.zeros)
    return signals, stop_reason
