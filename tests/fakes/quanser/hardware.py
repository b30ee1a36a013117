"""Fake of Quanser's ``quanser.hardware`` (HIL API) behaving like the real one.

What it reproduces of the real API (``quanser/hardware/hil.py`` and its C library):

* buffers pass through cffi's ``from_buffer``: anything without the buffer protocol
  (a list) raises ``TypeError``; a buffer of another type is *reinterpreted byte for
  byte*, silently (each such misuse is also listed in ``bench.violations`` for the
  tests); a buffer shorter than ``num_channels`` would make the C side read past its
  end, which the fake refuses loudly (``FakeMemoryError``);
* errors are ``HILError(code)`` with negative Quanser codes, ``str()`` only the code
  and the text from ``get_error_message()``;
* channel numbers, ranges, clocks, frequencies and buffer sizes are checked like a
  Q2-USB / Q8-USB would (the Q8 series accepts only tri-state digital expiration
  states and needs them set before ``watchdog_start``);
* the watchdog: when not reloaded within its timeout the outputs go to their
  expiration states, ``watchdog_reload`` returns ``False``, and the card refuses
  writes until ``watchdog_clear`` (the code of that refusal is not in Quanser's public
  sources; the fake uses 63, "the state is invalid");
* reader tasks on a hardware clock: ``task_read`` blocks until the sample is due and
  raises ``QERR_BUFFER_OVERFLOW`` (111) once more samples are waiting than the task's
  buffer holds;
* the plant behind the channels is the bench's (``fakebench``), stepped once per tick
  of the task's clock with the voltage held at mid-interval.
"""

from __future__ import annotations

import math
import operator
from collections import deque

import fakebench
import numpy as np

from quanser.common import GenericError

__all__ = ["HIL", "BufferOverflowMode", "Clock", "DigitalState", "EncoderQuadratureMode",
           "FakeMemoryError", "HILError"]

#: Code of a write refused while the watchdog has expired (assumed: not documented).
WATCHDOG_LOCKED = 63


class HILError(GenericError):
    """A hardware exception, as Quanser's."""


class FakeMemoryError(AssertionError):
    """What would have been an out-of-bounds read or write in C."""


class Clock:
    SYSTEM_CLOCK_1 = -1
    HARDWARE_CLOCK_0 = 0
    HARDWARE_CLOCK_1 = 1


class EncoderQuadratureMode:
    NONE = 0
    X1 = 1
    X2 = 2
    X4 = 4


class DigitalState:
    LOW = 0
    HIGH = 1
    TRISTATE = 2
    NO_CHANGE = 3


class BufferOverflowMode:
    ERROR_ON_OVERFLOW = 0


_C_TYPES = {"t_uint32": np.uint32, "t_int32": np.int32, "t_double": np.float64,
            "t_boolean": np.int8, "t_enum": np.int32}


def _from_buffer(obj, ctype: str, needed: int, what: str):
    """cffi's ``ffi.from_buffer(ctype + "[]", obj)``, with the length the C side will use."""
    if obj is None:
        return None
    try:
        mv = memoryview(obj)
    except TypeError:
        raise TypeError(f"a bytes-like object is required, not '{type(obj).__name__}'") from None
    dtype = np.dtype(_C_TYPES[ctype])
    try:
        given = np.dtype(mv.format)
    except TypeError:
        given = None
    same = given is not None and given.itemsize == dtype.itemsize and (
        given.kind == dtype.kind or {given.kind, dtype.kind} <= {"i", "u"})
    if not same:
        fakebench.current().violation(
            f"{what}: a buffer of {mv.format!r} items passed where the C side reads {ctype} "
            "(reinterpreted byte for byte)")
    raw = np.frombuffer(mv.cast("B"), dtype=np.uint8) if mv.c_contiguous else None
    if raw is None:
        raise ValueError("from_buffer() requires a contiguous buffer")
    view = raw[: raw.size - raw.size % dtype.itemsize].view(dtype)
    if view.size < needed:
        fakebench.current().violation(f"{what}: {view.size} items for {needed} needed")
        raise FakeMemoryError(f"{what}: the C side would access {needed} {ctype} items in a "
                              f"buffer of {view.size}")
    return view


def _count(n, what: str) -> int:
    try:
        n = operator.index(n)
    except TypeError:
        raise TypeError(f"{what}: an integer is required") from None
    if n < 0:
        raise OverflowError(f"{what}: can't convert negative int to unsigned")
    return n


class _Task:
    def __init__(self, card, samples_in_buffer, analog, encoders):
        self.card = card
        self.size = samples_in_buffer
        self.analog = analog
        self.encoders = encoders
        self.running = False
        self.deleted = False
        self.overflowed = False
        self.queue: deque = deque()
        self.read_count = 0


class _Card:
    """The state of one opened board."""

    def __init__(self, bench, kind: str, ident: str):
        self.bench, self.kind, self.ident = bench, kind, ident
        self.spec = fakebench.BOARDS[kind]
        self.ao = np.zeros(self.spec["ao"])
        self.ao_ranges = {}
        self.dio = np.zeros(self.spec["dio"], dtype=int)
        self.dio_out = set()
        self.counter_zero = {ch: 0 for ch in range(self.spec["enc"])}
        self.quadrature = {ch: 4 for ch in range(self.spec["enc"])}
        self.wd_analog: dict[int, float] = {}
        self.wd_digital: dict[int, int] = {}
        self.wd_timeout = None
        self.wd_last = 0.0
        self.wd_expired_at = None
        self.task: _Task | None = None
        self.t_start = 0.0
        self.dt = 0.0
        self.sampled = 0
        self.stepped = 0
        self.stopped_task = False
        self.broken: int | None = None

    # --- time and physics ---------------------------------------------------------------
    def expired(self, at: float) -> bool:
        if self.wd_expired_at is not None:
            return self.wd_expired_at <= at
        if self.wd_timeout is not None and at > self.wd_last + self.wd_timeout:
            self.wd_expired_at = self.wd_last + self.wd_timeout
            self.bench.event("watchdog expired", self.wd_expired_at)
            return True
        return False

    def motor_volts(self, at: float) -> float:
        plant = self.bench.plant
        ao = self.ao.copy()
        dio = self.dio.copy()
        if self.expired(at):
            for ch, v in self.wd_analog.items():
                ao[ch] = v
            for ch, state in self.wd_digital.items():
                dio[ch] = 1 if state == DigitalState.HIGH else 0
        if plant.enable_lines and not all(dio[ch] == 1 for ch in plant.enable_lines):
            return 0.0  # amplifier disabled
        return float(ao[plant.motor_channel]) * plant.amplifier_gain * plant.motor_sign

    def advance(self) -> None:
        """Sample and step the plant up to the current host time."""
        task = self.task
        if task is None or not task.running:
            return
        now, dt = self.bench.now(), self.dt
        plant = self.bench.plant
        while True:
            if self.sampled == self.stepped and self.t_start + self.sampled * dt <= now:
                counts = plant.encoder_counts()
                sample = ([plant.gauge_volts() if ch == plant.gauge_channel else 0.0
                           for ch in task.analog],
                          [counts.get(ch, 0) - self.counter_zero[ch] for ch in task.encoders])
                if len(task.queue) >= task.size:
                    task.overflowed = True
                else:
                    task.queue.append(sample)
                self.sampled += 1
            elif self.stepped < self.sampled and self.t_start + (self.stepped + 0.5) * dt <= now:
                plant.step(self.motor_volts(self.t_start + (self.stepped + 0.5) * dt))
                self.stepped += 1
            else:
                return


class HIL:
    """Fake ``quanser.hardware.HIL``."""

    INFINITE = 0x7FFFFFFF

    def __init__(self, card_type=None, card_identifier="0"):
        self._card: _Card | None = None
        if card_type is not None:
            self.open(card_type, card_identifier)

    # --- helpers -------------------------------------------------------------------------
    def _c(self, name: str) -> _Card:
        card = self._card
        if card is None:
            raise HILError(-88)
        bench = card.bench
        if card.broken is not None:
            raise HILError(card.broken)
        k = card.task.read_count if card.task else 0
        f = bench.fault("error", call=name)
        if f is not None and (f.get("at_sample") is None or k >= f["at_sample"]):
            if f.get("sticky"):
                card.broken = f["code"]
            else:
                bench.faults.remove(f)
            bench.event("injected error", (name, f["code"]))
            raise HILError(f["code"])
        card.advance()
        return card

    def _channels(self, card, channels, n, limit, code, what):
        n = _count(n, what)
        if n == 0:
            return []
        chans = _from_buffer(channels, "t_uint32", n, what)
        out = [int(c) for c in chans[:n]]
        if any(c >= limit for c in out):
            raise HILError(-code)
        return out

    # --- configuration ---------------------------------------------------------------------
    def open(self, card_type, card_identifier="0"):
        self.close()
        bench = fakebench.current()
        if card_type not in fakebench.BOARDS:
            raise HILError(-179)
        key = (card_type, str(card_identifier))
        if key not in bench.boards:
            raise HILError(-108)
        if key in bench.open_cards:
            raise HILError(-109)
        card = _Card(bench, card_type, str(card_identifier))
        bench.open_cards[key] = card
        bench.event("open", key)
        self._card = card

    def close(self):
        card = self._card
        if card is None:
            return
        if card.broken is not None:
            raise HILError(card.broken)
        card.advance()
        card.bench.open_cards.pop((card.kind, card.ident), None)
        card.bench.event("close", (card.kind, card.ident))
        self._card = None

    def is_valid(self):
        return self._card is not None

    def set_analog_output_ranges(self, channels, num_channels, minima, maxima):
        card = self._c("set_analog_output_ranges")
        chans = self._channels(card, channels, num_channels, card.spec["ao"], 133,
                               "set_analog_output_ranges")
        lo = _from_buffer(minima, "t_double", len(chans), "minima")
        hi = _from_buffer(maxima, "t_double", len(chans), "maxima")
        for i, ch in enumerate(chans):
            if (float(lo[i]), float(hi[i])) not in card.spec["ranges"]:
                raise HILError(-398)
            card.ao_ranges[ch] = (float(lo[i]), float(hi[i]))

    def set_analog_input_ranges(self, channels, num_channels, minima, maxima):
        card = self._c("set_analog_input_ranges")
        chans = self._channels(card, channels, num_channels, card.spec["ai"], 121,
                               "set_analog_input_ranges")
        lo = _from_buffer(minima, "t_double", len(chans), "minima")
        hi = _from_buffer(maxima, "t_double", len(chans), "maxima")
        for i in range(len(chans)):
            if (float(lo[i]), float(hi[i])) not in card.spec["ranges"]:
                raise HILError(-397)

    def set_encoder_quadrature_mode(self, channels, num_channels, modes):
        card = self._c("set_encoder_quadrature_mode")
        chans = self._channels(card, channels, num_channels, card.spec["enc"], 124,
                               "set_encoder_quadrature_mode")
        m = _from_buffer(modes, "t_enum", len(chans), "modes")
        for i, ch in enumerate(chans):
            if int(m[i]) not in (0, 1, 2, 4):
                raise HILError(-436)
            card.quadrature[ch] = int(m[i])

    def set_digital_directions(self, input_channels, num_input_channels, output_channels,
                               num_output_channels):
        card = self._c("set_digital_directions")
        self._channels(card, input_channels, num_input_channels, card.spec["dio"], 127,
                       "inputs")
        outs = self._channels(card, output_channels, num_output_channels, card.spec["dio"], 139,
                              "outputs")
        card.dio_out |= set(outs)

    def set_encoder_counts(self, channels, num_channels, counts):
        card = self._c("set_encoder_counts")
        chans = self._channels(card, channels, num_channels, card.spec["enc"], 124,
                               "set_encoder_counts")
        values = _from_buffer(counts, "t_int32", len(chans), "counts")
        raw = card.bench.plant.encoder_counts()
        for i, ch in enumerate(chans):
            card.counter_zero[ch] = raw.get(ch, 0) - int(values[i])

    # --- immediate I/O -----------------------------------------------------------------------
    def read_encoder(self, channels, num_channels, buffer):
        card = self._c("read_encoder")
        chans = self._channels(card, channels, num_channels, card.spec["enc"], 124,
                               "read_encoder")
        out = _from_buffer(buffer, "t_int32", len(chans), "read_encoder buffer")
        raw = card.bench.plant.encoder_counts()
        for i, ch in enumerate(chans):
            out[i] = raw.get(ch, 0) - card.counter_zero[ch]

    def read_analog(self, channels, num_channels, buffer):
        card = self._c("read_analog")
        chans = self._channels(card, channels, num_channels, card.spec["ai"], 121,
                               "read_analog")
        out = _from_buffer(buffer, "t_double", len(chans), "read_analog buffer")
        plant = card.bench.plant
        for i, ch in enumerate(chans):
            out[i] = plant.gauge_volts() if ch == plant.gauge_channel else 0.0

    def write_analog(self, channels, num_channels, buffer):
        card = self._c("write_analog")
        chans = self._channels(card, channels, num_channels, card.spec["ao"], 133,
                               "write_analog")
        values = _from_buffer(buffer, "t_double", len(chans), "write_analog buffer")
        bench = card.bench
        f = bench.fault("fail_writes")
        if f is not None and card.stopped_task and f["count"] != 0:
            f["count"] -= 1
            raise HILError(-f.get("code", 63))
        if card.expired(bench.now()):
            raise HILError(-WATCHDOG_LOCKED)
        for i, ch in enumerate(chans):
            lo, hi = card.ao_ranges.get(ch, (-10.0, 10.0))
            card.ao[ch] = min(max(float(values[i]), lo), hi)
            bench.log_write(ch, float(values[i]))

    def write_digital(self, channels, num_channels, buffer):
        card = self._c("write_digital")
        chans = self._channels(card, channels, num_channels, card.spec["dio"], 139,
                               "write_digital")
        values = _from_buffer(buffer, "t_boolean", len(chans), "write_digital buffer")
        if card.expired(card.bench.now()):
            raise HILError(-WATCHDOG_LOCKED)
        for i, ch in enumerate(chans):
            if ch in card.dio_out:
                card.dio[ch] = 1 if int(values[i]) else 0
        card.bench.event("write_digital", dict(zip(chans, card.dio[chans].tolist(),
                                                   strict=True)))

    # --- tasks -----------------------------------------------------------------------------
    def task_create_reader(self, samples_in_buffer, analog_channels, num_analog_channels,
                           encoder_channels, num_encoder_channels, digital_lines,
                           num_digital_lines, other_channels, num_other_channels):
        card = self._c("task_create_reader")
        size = _count(samples_in_buffer, "samples_in_buffer")
        if size < 1:
            raise HILError(-320)
        analog = self._channels(card, analog_channels, num_analog_channels, card.spec["ai"], 121,
                                "task analog channels")
        encoders = self._channels(card, encoder_channels, num_encoder_channels,
                                  card.spec["enc"], 124, "task encoder channels")
        return _Task(card, size, analog, encoders)

    def task_start(self, task, clock, frequency, num_samples):
        card = self._c("task_start")
        if not isinstance(task, _Task) or task.deleted or task.card is not card:
            raise HILError(-105)
        if not (-4 <= int(clock) < card.spec["hw_clocks"]):
            raise HILError(-144)
        if not frequency > 0:
            raise HILError(-149)
        if frequency > card.spec["max_hz"]:
            raise HILError(-150)
        if card.task is not None and card.task.running:
            raise HILError(-145)
        bench = card.bench
        bench.plant.begin_run()
        bench.tasks_started += 1
        task.running = True
        card.task, card.dt = task, 1.0 / float(frequency)
        card.t_start = bench.now() + 1e-5
        card.sampled = card.stepped = 0
        card.stopped_task = False
        bench.event("task_start", {"clock": int(clock), "frequency": float(frequency),
                                   "buffer": task.size,
                                   "steps_asked": len(bench.person.asked)})  # for the tests

    def task_read(self, task, num_samples, analog_buffer, encoder_buffer, digital_buffer,
                  other_buffer):
        card = self._c("task_read")
        if not isinstance(task, _Task) or task.deleted:
            raise HILError(-105)
        n = _count(num_samples, "num_samples")
        if n > task.size:
            raise HILError(-159)
        if not task.running:
            return 0
        if task.analog and analog_buffer is None:
            raise HILError(-160)
        if task.encoders and encoder_buffer is None:
            raise HILError(-161)
        abuf = _from_buffer(analog_buffer, "t_double", n * len(task.analog), "analog buffer")
        ebuf = _from_buffer(encoder_buffer, "t_int32", n * len(task.encoders), "encoder buffer")
        bench = card.bench
        while len(task.queue) < n and not task.overflowed:
            due = card.t_start + (card.sampled + (n - len(task.queue)) - 1) * card.dt
            bench.wait_until(due)
            card.advance()
        if task.overflowed:
            raise HILError(-111)
        for i in range(n):
            a, e = task.queue.popleft()
            if abuf is not None:
                abuf[i * len(a): (i + 1) * len(a)] = a
            ebuf[i * len(e): (i + 1) * len(e)] = e
        k = task.read_count
        task.read_count += n
        bench.spend(bench.read_latency())
        stall = bench.fault("stall", at_sample=k)
        if stall is not None and stall.get("at_sample") == k:
            bench.faults.remove(stall)
            bench.event("stall", stall["seconds"])
            bench.spend(stall["seconds"])
        sig = bench.fault("signal", at_sample=k)
        if sig is not None and sig.get("at_sample") == k:
            bench.faults.remove(sig)
            fakebench.send_signal(sig["signum"])
        return n

    def task_stop(self, task):
        card = self._c("task_stop")
        if not isinstance(task, _Task) or task.deleted:
            raise HILError(-105)
        task.running = False
        card.stopped_task = True
        card.bench.event("task_stop", task.read_count)

    def task_delete(self, task):
        self._c("task_delete")
        if not isinstance(task, _Task) or task.deleted:
            raise HILError(-105)
        task.running = False
        task.deleted = True

    # --- watchdog --------------------------------------------------------------------------
    def watchdog_set_analog_expiration_state(self, channels, num_channels, voltages):
        card = self._c("watchdog_set_analog_expiration_state")
        chans = self._channels(card, channels, num_channels, card.spec["ao"], 133,
                               "watchdog analog channels")
        v = _from_buffer(voltages, "t_double", len(chans), "expiration voltages")
        for i, ch in enumerate(chans):
            if float(v[i]) != 0.0:
                raise HILError(-601)
            card.wd_analog[ch] = float(v[i])

    def watchdog_set_digital_expiration_state(self, channels, num_channels, states):
        card = self._c("watchdog_set_digital_expiration_state")
        chans = self._channels(card, channels, num_channels, card.spec["dio"], 139,
                               "watchdog digital channels")
        s = _from_buffer(states, "t_enum", len(chans), "expiration states")
        for i, ch in enumerate(chans):
            if card.spec["q8_series"] and int(s[i]) != DigitalState.TRISTATE:
                raise HILError(-602)
            card.wd_digital[ch] = int(s[i])

    def watchdog_start(self, timeout):
        card = self._c("watchdog_start")
        if not (math.isfinite(timeout) and timeout > 0):
            raise HILError(-4)
        if card.spec["q8_series"] and not card.wd_analog:
            raise HILError(-614)
        card.wd_timeout, card.wd_last, card.wd_expired_at = float(timeout), card.bench.now(), None
        card.bench.event("watchdog_start", float(timeout))

    def watchdog_reload(self):
        card = self._c("watchdog_reload")
        now = card.bench.now()
        if card.wd_timeout is None:
            return True
        if card.expired(now):
            return False
        card.wd_last = now
        return True

    def watchdog_is_expired(self):
        card = self._c("watchdog_is_expired")
        return card.expired(card.bench.now())

    def watchdog_clear(self):
        card = self._c("watchdog_clear")
        if card.wd_expired_at is not None:
            card.bench.event("watchdog cleared")
        card.wd_expired_at = None
        card.wd_last = card.bench.now()
        # the outputs keep their expiration states until written again
        for ch, v in card.wd_analog.items():
            card.ao[ch] = v

    def watchdog_stop(self):
        card = self._c("watchdog_stop")
        card.expired(card.bench.now())
        card.wd_timeout = None
        card.bench.event("watchdog_stop")
