"""The HIL rig: one driver for the three labs, safe by construction.

:class:`HILRig` implements :class:`flexlab.rigs.base.Rig` on a Quanser board through
Quanser's HIL Python API, configured by a :class:`~flexlab.rigs.hil.wiring.Wiring`:

* **Paced by the board.**  A reader task on ``HARDWARE_CLOCK_0`` samples the encoders
  (and the gauge) at the wiring's rate; :meth:`HILRig.read` is one ``task_read`` of
  one sample, which blocks until the board has taken it, and :meth:`HILRig.write` one
  ``write_analog``.  Nothing sleeps.  A sample's time is the board's, ``k * dt``.
* **Watchdog.**  Armed when the board opens (0 V on the motor output, the amplifier's
  enable lines off, a timeout of tens of ms), reloaded after every sample; if it has
  expired the run stops (the board has already set 0 V).  Stopped and cleared on close.
* **Deadlines.**  Each sample's lateness is measured on the host's clock
  (:mod:`flexlab.rigs.hil.timing`); the wiring's policy stops the run, and an overflow
  of the task's buffer (the board's own verdict) stops it too.
* **Limits.**  The wiring's soft limits (``|alpha|``, ``|theta|``, ``|x_c|``, ``|x_2|``,
  ``|x_2 - x_c|``) are checked on every sample as it is read: 0 V in that sample.
* **Voltage.**  The command is clipped to the motor limit, divided by the amplifier's
  gain and clipped again to the DAC limit; a non-finite command gives 0 V.
* **0 V on every exit.**  ``__exit__`` runs on a normal end, an exception, a stop
  signal (through :func:`~flexlab.rigs.loop.run_experiment`'s flag) or a limit: the
  task is stopped, 0 V written (retried), the amplifier disabled, the watchdog stopped
  and cleared, the board closed.

The rig ends a run with :class:`~flexlab.errors.RigStop` (the loop keeps the data
and records the reason) and fails with :class:`~flexlab.errors.RigError` in one line
carrying Quanser's message.
"""

from __future__ import annotations

import gc
import math
import time
from collections.abc import Callable
from typing import Any

from flexlab.bench.prompt import Prompter
from flexlab.bench.steps import default_step
from flexlab.errors import RigError, RigStop
from flexlab.params.catalog import ROTARY_FLEXIBLE_LINK
from flexlab.params.ip02 import LINEAR_FLEXIBLE_JOINT
from flexlab.params.rotflex import ROTARY_FLEXIBLE_JOINT
from flexlab.rigs.hil.board import HILBoard
from flexlab.rigs.hil.timing import DeadlineMonitor
from flexlab.rigs.hil.wiring import Wiring
from flexlab.rigs.loop import SafetyLimits

__all__ = ["EXPERIMENTS", "HAND_HELD", "HOST_CLOCK", "HILRig"]

#: The host's clock (s) against which each sample's lateness is measured, when a rig is
#: made without ``host_clock``.  A simulated board whose time runs faster than the wall
#: clock replaces it with its own simulated host time.
HOST_CLOCK: Callable[[], float] = time.perf_counter

_DISTURBANCE = ("disturbance_N", "disturbance_start_s", "disturbance_width_s")
#: The experiments of each lab and the options each takes.  On a real rig the options
#: describe what the person does by hand (they are recorded, and the prompts say it).
EXPERIMENTS: dict[str, dict[str, tuple[str, ...]]] = {
    ROTARY_FLEXIBLE_LINK: {"closed_loop": (), "open_loop": (),
                           "free_oscillation": ("location", "tip_deflection_deg",
                                                "release_time_s", "ramp_time_s")},
    ROTARY_FLEXIBLE_JOINT: {"closed_loop": (), "open_loop": (), "sine_sweep": ()},
    LINEAR_FLEXIBLE_JOINT: {"closed_loop": _DISTURBANCE, "open_loop": _DISTURBANCE,
                            "free_oscillation": ("initial_x2_m", "release_time_s")},
}
#: Experiments done by hand: the motor stays at 0 V throughout.
HAND_HELD = ("free_oscillation",)


class HILRig:
    """A lab's bench on a Quanser HIL board.

    Parameters
    ----------
    wiring : Wiring
        The bench (:func:`~flexlab.rigs.hil.wiring_file.load_wiring` or
        :func:`~flexlab.rigs.hil.wiring.default_wiring`).
    hardware : module, optional
        Quanser's ``quanser.hardware`` (imported on first use when not given).
    host_clock : callable, optional
        Seconds on the host, for measuring lateness (default :data:`HOST_CLOCK`, that is
        ``time.perf_counter``; a simulated board may supply its own).
    prompter : Prompter, optional
        Asked before every experiment (:func:`flexlab.bench.steps.default_step`) unless
        the lab's procedure has just asked in its own words (its step is pending).  The
        board is open meanwhile with 0 V on the motor; the watchdog may expire while the
        person gets ready, and is re-armed when they confirm.
    """

    def __init__(self, wiring: Wiring, *, hardware=None,
                 host_clock: Callable[[], float] | None = None,
                 prompter: Prompter | None = None) -> None:
        if not isinstance(wiring, Wiring):
            raise TypeError(f"wiring must be a Wiring; got {type(wiring).__name__}")
        self.wiring = wiring
        self.prompter = prompter
        self.lab = wiring.lab
        self.sample_time_s = wiring.sample_time_s
        self.sensor_names = wiring.sensor_names
        self.max_voltage_V = wiring.motor.max_voltage_V
        self.voltage_V = 0.0
        self.experiment: str | None = None
        self._hardware = hardware
        self._clock = host_clock  # None: HOST_CLOCK, looked up when used
        self._board: HILBoard | None = None
        self._monitor = DeadlineMonitor(wiring.deadline, wiring.sample_time_s)
        self._limits = SafetyLimits(dict(wiring.limits))
        self._instructions: dict[str, Any] = {}
        self._k = -1
        self._last_read_s = 0.0
        self._buffer_samples = 0
        self._notes: list[str] = []
        self._shutdown_problems: list[str] = []
        self._gc_was_enabled = False
        self._scales = [e.unit_per_count for e in wiring.encoders]
        self._names = [e.signal for e in wiring.encoders]

    # --- context manager ----------------------------------------------------------------
    def __enter__(self) -> HILRig:
        board = HILBoard(self.wiring, self._hardware)
        board.open()  # 0 V, ranges, 4X, watchdog armed, amplifier enabled
        self._board = board
        self.voltage_V = 0.0
        self.experiment = None
        self._notes = []
        self._shutdown_problems = []
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        board, self._board = self._board, None
        self.voltage_V = 0.0
        if self._gc_was_enabled:
            gc.enable()
            self._gc_was_enabled = False
        if board is None:
            return
        problems = board.close()
        self._notes = list(board.notes) + self._notes  # the board's notes outlive it
        self._shutdown_problems = problems
        if not problems:
            return
        if exc is None:
            raise RigError("; ".join(problems))
        run = getattr(exc, "run", None)
        if run is not None:  # keep the run that is on its way out; say what failed
            run.meta["shutdown_problems"] = problems
        elif isinstance(exc, RigError):  # both failures in one line
            raise RigError(f"{exc}; then {'; '.join(problems)}") from exc

    # --- the Rig protocol -------------------------------------------------------------
    def prepare(self, experiment: str, **options: Any) -> None:
        """Zero the encoders and start the board's clock for ``experiment``.

        The options of the lab's twin are accepted where they describe what a person
        does (where the link is pushed, how far the spring is compressed, the push on
        the load cart); they are recorded, not simulated.  In a free oscillation the
        motor stays at 0 V.

        Raises
        ------
        ValueError
            For an experiment or option the lab does not have.
        """
        table = EXPERIMENTS[self.lab]
        if experiment not in table:
            raise ValueError(f"unknown experiment {experiment!r} for {self.lab}; valid "
                             f"experiments: {', '.join(table)}")
        unknown = sorted(set(options) - set(table[experiment]))
        if unknown:
            valid = ", ".join(table[experiment]) or "none"
            raise ValueError(f"unknown option(s) {', '.join(unknown)} for {experiment!r}; "
                             f"valid options: {valid}")
        board = self._require_board()
        if self.prompter is not None and self.prompter.take_pending() is None:
            self.prompter.ask(default_step(self.lab, experiment, options))
            self.prompter.take_pending()
        self.experiment = experiment
        self._instructions = dict(options)
        if not self._gc_was_enabled and gc.isenabled():
            self._gc_was_enabled = True
            gc.collect()
            gc.disable()  # no collector pauses inside the loop (enabled again on close)
        board.zero_encoders()
        self._buffer_samples = board.start_task(max(0.1, 2.0 * self.wiring.deadline.max_late_s))
        if not board.reload():  # the setup (or the person) outlasted it; only 0 V was written
            board.rearm()
            self._notes.append("the watchdog expired before the run (while the board was set "
                               "up or the person got ready) and was re-armed")
        self._monitor.reset()
        self._k = -1

    def read(self) -> dict[str, float]:
        """The next sample from the board (blocks until it is taken), in SI units."""
        board = self._require_board()
        volts, counts = board.read()
        now = self._last_read_s = self._host_now()
        self._k += 1
        k = self._k
        alive = board.reload()
        reason = self._monitor.observe(k, now)
        raw = {name: float(c) * s for name, c, s in zip(self._names, counts.tolist(),
                                                         self._scales, strict=True)}
        g = self.wiring.gauge
        if g is not None:
            raw[g.signal] = g.sign * (float(volts[0]) - g.offset_V) * g.rad_per_V
        readings = {name: raw[name] for name in self.sensor_names}
        if not alive:
            self.voltage_V = 0.0
            timeout = f"{self.wiring.watchdog_timeout_s * 1e3:g} ms"
            if reason is not None:
                raise RigStop(f"{reason}; the board's watchdog ({timeout}) had expired and set "
                              "the motor to 0 V", readings, fault=True)
            raise RigStop(f"the board's watchdog expired (not reloaded within {timeout}) and "
                          "had set the motor to 0 V", readings, fault=True)
        if reason is not None:
            self._zero()
            raise RigStop(reason, readings, fault=True)
        checked = readings
        if "dx" in self.wiring.limits:
            checked = {**readings, "dx": readings["x_2"] - readings["x_c"]}
        problem = self._limits.violation(checked)
        if problem is not None:
            self._zero()
            raise RigStop(f"{problem} of the wiring file", readings)
        return readings

    def write(self, voltage_V: float) -> None:
        """Command the motor: clipped, divided by the amplifier's gain, clipped at the DAC."""
        board = self._require_board()
        v = float(voltage_V)
        if not math.isfinite(v):
            v = 0.0
        vmax = self.max_voltage_V
        v = min(max(v, -vmax), vmax)
        if v != 0.0 and self.experiment in HAND_HELD:
            self._zero()
            raise RigError(f"a {self.experiment.replace('_', ' ')} is done by hand: the motor "
                           f"stays at 0 V (asked for {v:g} V)")
        amp = self.wiring.amplifier
        dac = self.wiring.motor.sign * v / amp.gain
        try:
            board.write_dac(min(max(dac, -amp.max_dac_V), amp.max_dac_V))
        except RigError:
            if not board.expired_now():
                raise
            self.voltage_V = 0.0  # an expired watchdog locks the outputs: it came first
            held = (self._host_now() - self._last_read_s) * 1e3
            raise RigStop(f"the board's watchdog expired (not reloaded within "
                          f"{self.wiring.watchdog_timeout_s * 1e3:g} ms: the program was held up "
                          f"{held:.1f} ms after reading sample {self._k}) and had set the motor "
                          "to 0 V", fault=True) from None
        self.voltage_V = v

    def wait(self) -> None:
        """Nothing to do: the next :meth:`read` waits for the board's clock."""

    def clock_s(self) -> float:
        """The board's time of the current sample, ``k * dt`` (s)."""
        return max(self._k, 0) * self.sample_time_s

    def provenance(self) -> dict[str, Any]:
        """Board, wiring, timing, deadline statistics and what the person was asked to do."""
        w = self.wiring
        board = self._board
        return {
            "kind": "quanser", "lab": self.lab,
            "board": f"{w.board_type}:{w.board_identifier}", "wiring_source": w.source,
            "wiring": w.to_dict(), "sample_time_s": w.sample_time_s,
            "timing": (f"HIL reader task on HARDWARE_CLOCK_0 at {1.0 / w.sample_time_s:g} Hz, "
                       f"one task_read and one write_analog per sample; watchdog "
                       f"{w.watchdog_timeout_s * 1e3:g} ms, reloaded every sample"),
            "task_buffer_samples": self._buffer_samples,
            "deadline": {**w.deadline.to_dict(), **self._monitor.stats()},
            "experiment": self.experiment, "by_hand": dict(self._instructions),
            "notes": (list(board.notes) if board else []) + list(self._notes),
            "shutdown_problems": list(self._shutdown_problems),
        }

    def recalibrate(self, wiring: Wiring) -> None:
        """Use a corrected wiring from now on (a ruler calibration's, between two runs).

        Only the calibration may change (signs, resolutions, the gauge's constant and
        offset): the lab, the board and the channels must stay.

        Raises
        ------
        RigError
            During a run, or for a wiring of another bench.
        """
        if not isinstance(wiring, Wiring):
            raise TypeError(f"wiring must be a Wiring; got {type(wiring).__name__}")
        if self._board is not None:
            raise RigError("the wiring cannot change while the board is open")
        old = self.wiring
        same = (wiring.lab == old.lab and wiring.board_type == old.board_type
                and wiring.board_identifier == old.board_identifier
                and [e.channel for e in wiring.encoders] == [e.channel for e in old.encoders]
                and wiring.sample_time_s == old.sample_time_s)
        if not same:
            raise RigError("a recalibration may change the calibration only, not the lab, the "
                           "board, the channels or the sample time")
        self.wiring = wiring
        self._scales = [e.unit_per_count for e in wiring.encoders]

    # --- internals --------------------------------------------------------------------------
    def _host_now(self) -> float:
        return (self._clock if self._clock is not None else HOST_CLOCK)()

    def _require_board(self) -> HILBoard:
        if self._board is None:
            raise RigError("the HIL rig is not open: use it inside 'with rig:' "
                           "(run_experiment does)")
        return self._board

    def _zero(self) -> None:
        """0 V now (before a stop); a failure here is left to the close, which retries."""
        try:
            self._board.write_dac(0.0)
        except RigError:
            pass
        self.voltage_V = 0.0
