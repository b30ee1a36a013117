"""The HIL board itself: the few calls flexlab makes, typed buffers, Quanser's errors in one line.

Every call of Quanser's ``quanser.hardware.HIL`` takes ``(channels, num_channels,
buffer)``; the buffers go to C through cffi's ``from_buffer``, so they must be numpy
arrays of the C type (``uint32`` channels, ``int32`` counts, ``float64`` volts,
``int8`` digital values): a Python list is refused and a wrong dtype is read as raw
bytes without any error.  :class:`HILBoard` allocates every buffer once, of the right
type, and turns a ``HILError`` into a :class:`~flexlab.errors.RigError` carrying
Quanser's own message (``HILError.get_error_message()``; ``str()`` of it is only the
code).

Opening configures what QUARC's HIL Initialize block would: 0 V on the motor output,
+-10 V ranges, 4X quadrature, the watchdog's expiration states (0 V, amplifier
disabled) and the watchdog itself, then the amplifier's enable lines.  Closing undoes
it in the safe order (see :meth:`HILBoard.close`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from flexlab.errors import MissingDependencyError, RigError, RigStop
from flexlab.rigs.hil.wiring import Wiring

__all__ = ["HILBoard", "import_hardware"]

#: Quanser error codes flexlab acts on (quanser_errors.h; HILError carries them negated).
QERR_BUFFER_OVERFLOW = 111
#: "Not supported" answers to a configuration call: the board has a fixed setting.
_NOT_SUPPORTED = {6, 94, 460, 461, 467}
#: Attempts at the final 0 V write.
FINAL_WRITE_ATTEMPTS = 3


def import_hardware():
    """Quanser's ``quanser.hardware`` module, or a one-line instruction to install it."""
    try:
        import quanser.hardware as hw  # type: ignore[import-not-found]
    except ImportError as exc:
        raise MissingDependencyError(
            "the Quanser HIL Python API (quanser.hardware) is not installed: install the "
            "Quanser SDK and its Python packages (not on PyPI; see docs/hardware.md), or use "
            "the virtual rig (the default)") from exc
    return hw


def _u32(values) -> np.ndarray:
    return np.asarray(list(values), dtype=np.uint32)


class HILBoard:
    """One HIL board opened for one experiment, configured from a :class:`Wiring`.

    Parameters
    ----------
    wiring : Wiring
        Board, channels, amplifier and watchdog timeout.
    hardware : module, optional
        The ``quanser.hardware`` module (imported when not given).
    """

    def __init__(self, wiring: Wiring, hardware=None) -> None:
        self.wiring = wiring
        self.hw = hardware or import_hardware()
        w = wiring
        self.notes: list[str] = []
        self._card = None
        self._task = None
        self.watchdog_running = False
        self.watchdog_expired = False
        self.last_dac_V = 0.0
        self._motor_ch = _u32([w.motor.analog_output])
        self._dac = np.zeros(1, dtype=np.float64)
        self._enc_ch = _u32(e.channel for e in w.encoders)
        self._counts = np.zeros(len(w.encoders), dtype=np.int32)
        self._ai_ch = _u32([w.gauge.analog_input] if w.gauge else [])
        self._volts = np.zeros(self._ai_ch.size, dtype=np.float64)
        self._lines = _u32(w.amplifier.enable_lines)
        self._line_buf = np.zeros(self._lines.size, dtype=np.int8)

    # --- errors -----------------------------------------------------------------------
    def _fail(self, what: str, exc: Exception) -> RigError:
        code = getattr(exc, "error_code", None)
        try:
            text = exc.get_error_message()
        except Exception:  # the message table itself unavailable
            text = ""
        text = " ".join(str(text).split()) or "no message"
        board = f"{self.wiring.board_type}:{self.wiring.board_identifier}"
        return RigError(f"{what} ({board}): {text} (HIL error {code})")

    def _call(self, what: str, fn, *args):
        try:
            return fn(*args)
        except self.hw.HILError as exc:
            raise self._fail(what, exc) from None

    def _configure(self, what: str, fn, *args) -> None:
        """A setting the board may have fixed: a "not supported" answer is noted, not fatal."""
        try:
            fn(*args)
        except self.hw.HILError as exc:
            if abs(int(getattr(exc, "error_code", 0))) in _NOT_SUPPORTED:
                self.notes.append(f"{what}: not supported by the board (its fixed setting used)")
                return
            raise self._fail(f"cannot {what}", exc) from None

    # --- open --------------------------------------------------------------------------
    def open(self) -> None:
        """Open and configure the board: outputs at 0 V, watchdog armed, amplifier enabled."""
        hw, w = self.hw, self.wiring
        card = hw.HIL()
        self._call(f"cannot open the {w.board.title} board {w.board_identifier!r}", card.open,
                   w.board_type, w.board_identifier)
        self._card = card
        try:
            self._setup()
        except BaseException:
            self.close()
            raise

    def _setup(self) -> None:
        hw, w, card = self.hw, self.wiring, self._card
        self.write_dac(0.0)
        one = np.array([-10.0]), np.array([10.0])
        self._configure("set the motor output's range to +-10 V", card.set_analog_output_ranges,
                        self._motor_ch, 1, *one)
        if self._ai_ch.size:
            self._configure("set the gauge input's range to +-10 V",
                            card.set_analog_input_ranges, self._ai_ch, self._ai_ch.size,
                            np.full(self._ai_ch.size, -10.0), np.full(self._ai_ch.size, 10.0))
        modes = np.full(self._enc_ch.size, hw.EncoderQuadratureMode.X4, dtype=np.int32)
        self._configure("set 4X quadrature on the encoders", card.set_encoder_quadrature_mode,
                        self._enc_ch, self._enc_ch.size, modes)
        n = self._lines.size
        if n:
            self._call("cannot make the amplifier's enable lines outputs",
                       card.set_digital_directions, None, 0, self._lines, n)
            self._write_lines(0)
        self._call("cannot set the watchdog's 0 V state on the motor output",
                   card.watchdog_set_analog_expiration_state, self._motor_ch, 1,
                   np.zeros(1, dtype=np.float64))
        if n:
            state = (hw.DigitalState.TRISTATE if w.amplifier.enable_expiration == "tristate"
                     else hw.DigitalState.LOW)
            self._call("cannot set the watchdog's state of the amplifier's enable lines (set "
                       "amplifier.enable_expiration in the wiring file)",
                       card.watchdog_set_digital_expiration_state, self._lines, n,
                       np.full(n, state, dtype=np.int32))
        self.start_watchdog()
        if n:
            self._write_lines(1)

    def start_watchdog(self) -> None:
        """Start the watchdog with the wiring's timeout."""
        self._call("cannot start the watchdog", self._card.watchdog_start,
                   self.wiring.watchdog_timeout_s)
        self.watchdog_running, self.watchdog_expired = True, False

    def expired_now(self) -> bool:
        """Whether the watchdog has expired (``False`` if the board cannot say)."""
        try:
            self.watchdog_expired = bool(self._card.watchdog_is_expired())
        except self.hw.HILError:
            return False
        return self.watchdog_expired

    def rearm(self) -> None:
        """After an expiry before any run: clear, 0 V, restart the watchdog, enable again."""
        self._call("cannot clear the watchdog", self._card.watchdog_clear)
        self.watchdog_expired = False
        self.write_dac(0.0)
        self.start_watchdog()
        if self._lines.size:
            self._write_lines(1)

    def _write_lines(self, value: int) -> None:
        self._line_buf[:] = value
        self._call("cannot write the amplifier's enable lines", self._card.write_digital,
                   self._lines, self._lines.size, self._line_buf)

    # --- the run ---------------------------------------------------------------------------
    def zero_encoders(self) -> None:
        """Set every encoder counter to 0."""
        self._call("cannot zero the encoders", self._card.set_encoder_counts, self._enc_ch,
                   self._enc_ch.size, np.zeros(self._enc_ch.size, dtype=np.int32))

    def start_task(self, buffer_s: float) -> int:
        """Start the reader task on HARDWARE_CLOCK_0; returns its buffer size in samples."""
        hw, card, dt = self.hw, self._card, self.wiring.sample_time_s
        samples = max(2, math.ceil(buffer_s / dt))
        ai = self._ai_ch if self._ai_ch.size else None
        self._task = self._call("cannot create the reader task", card.task_create_reader,
                                samples, ai, self._ai_ch.size, self._enc_ch, self._enc_ch.size,
                                None, 0, None, 0)
        self._call(f"cannot start the reader task at {1.0 / dt:g} Hz on the board's clock",
                   card.task_start, self._task, hw.Clock.HARDWARE_CLOCK_0, 1.0 / dt,
                   hw.HIL.INFINITE)
        return samples

    def read(self) -> tuple[np.ndarray, np.ndarray]:
        """The next sample (blocks until the board's clock takes it): volts and counts."""
        try:
            got = self._card.task_read(self._task, 1, self._volts if self._volts.size else None,
                                       self._counts, None, None)
        except self.hw.HILError as exc:
            if abs(int(getattr(exc, "error_code", 0))) == QERR_BUFFER_OVERFLOW:
                raise RigStop("the board's sample buffer overflowed: the loop fell too far "
                              "behind its clock", fault=True) from None
            raise self._fail("cannot read the next sample", exc) from None
        if got < 1:
            raise RigError("the board's reader task stopped delivering samples")
        return self._volts, self._counts

    def reload(self) -> bool:
        """Reload the watchdog; ``False`` if it had already expired."""
        ok = bool(self._call("cannot reload the watchdog", self._card.watchdog_reload))
        if not ok:
            self.watchdog_expired = True
        return ok

    def write_dac(self, volts: float) -> None:
        """One write of the motor's DAC channel."""
        self._dac[0] = volts
        self._call("cannot write the motor voltage", self._card.write_analog, self._motor_ch, 1,
                   self._dac)
        self.last_dac_V = float(volts)

    def stop_task(self) -> None:
        """Stop and delete the reader task (if any)."""
        if self._task is None:
            return
        task, self._task = self._task, None
        for what, fn in (("stop", self._card.task_stop), ("delete", self._card.task_delete)):
            try:
                fn(task)
            except self.hw.HILError as exc:
                self.notes.append(str(self._fail(f"cannot {what} the reader task", exc)))

    # --- close -----------------------------------------------------------------------------
    def close(self) -> list[str]:
        """Leave the board safe and close it; returns what went wrong (empty when all is well).

        Order: stop the task; write 0 V (up to :data:`FINAL_WRITE_ATTEMPTS` times, clearing
        an expired watchdog, which locks the outputs, after the first failure); disable the
        amplifier; stop and clear the watchdog; close.  If 0 V could not be written the
        watchdog is left running: it sets 0 V itself one timeout after the last reload.
        """
        problems: list[str] = []
        if self._card is None:
            return problems
        card = self._card
        self.stop_task()
        zero_ok = self._retry("write 0 V to the motor", lambda: self.write_dac(0.0), problems)
        if self._lines.size:
            self._retry("disable the amplifier", lambda: self._write_lines(0), problems)
        if zero_ok:
            for what, fn in (("stop the watchdog", card.watchdog_stop),
                             ("clear the watchdog", card.watchdog_clear)):
                try:
                    fn()
                except self.hw.HILError as exc:
                    problems.append(str(self._fail(f"cannot {what}", exc)))
            self.watchdog_running = False
        try:
            card.close()
        except self.hw.HILError as exc:
            problems.append(str(self._fail("cannot close the board", exc)))
        self._card = None
        return problems

    def _retry(self, what: str, action, problems: list[str]) -> bool:
        last: Any = None
        for attempt in range(FINAL_WRITE_ATTEMPTS):
            try:
                action()
                return True
            except RigError as exc:
                last = exc
                if attempt == 0 and self.watchdog_running:
                    try:  # an expired watchdog refuses writes until cleared
                        if self._card.watchdog_is_expired():
                            self._card.watchdog_clear()
                            self.watchdog_expired = False
                    except self.hw.HILError:
                        pass
        problems.append(f"could not {what} in {FINAL_WRITE_ATTEMPTS} attempts ({last}); the "
                        f"watchdog sets 0 V {self.wiring.watchdog_timeout_s * 1e3:g} ms after "
                        "its last reload: switch the amplifier off and check the cable")
        return False
