"""The world behind the fake Quanser board: a lab's plant, the person, clocks and faults.

``tests/fakes/quanser/hardware.py`` is the API; this module is the bench it is wired
to.  A test installs one (:func:`install`, or the ``FAKE_QUANSER_BENCH`` environment
variable holding the same keywords as JSON, for a subprocess) and then uses
flexlab's HIL rig exactly as on a real one.

* **Plant.**  The lab's virtual twin (``flexlab.rigs.virtual_*``), used only through
  its public Rig API: the DAC volts times the amplifier's gain go to ``write``, one
  ``wait`` per tick of the board's clock, ``read`` gives the sensors, turned back into
  encoder counts and gauge volts with the bench's own (possibly different) signs and
  resolutions.  What a person does by hand is a twin ``prepare`` at the next task
  start (a free oscillation, a push) or an offset held on a sensor (turning the servo,
  moving a cart along a ruler).
* **Clocks.**  ``"virtual"``: the board's clock and the host's advance together in
  simulated time, as fast as the computer goes, with a small random read latency;
  ``host_clock`` is the host's time for the driver, and a bench made with this clock
  also makes it the HIL rig's default host clock (``flexlab.rigs.hil.rig.HOST_CLOCK``),
  so a rig made anywhere (by the command line) measures lateness in the same simulated
  time.  ``"realtime"``: wall-clock time; ``task_read`` sleeps until the sample is due.
* **Faults.**  Dicts in ``faults``: ``{"kind": "stall", "at_sample": k, "seconds": s}``
  (the program is held up after reading sample k), ``{"kind": "error", "call": name,
  "at_sample": k, "code": c, "sticky": bool}`` (a HILError from that call; sticky: the
  board is gone for every later call), ``{"kind": "signal", "at_sample": k, "signum":
  n}`` (the process receives a signal), ``{"kind": "fail_writes", "count": n}`` (the
  first n analog writes after the task stops fail; -1: all of them).
* **The person.**  :class:`SimulatedPerson` does what each prompt asks; :func:`respond`
  is it as a ``--responder fakebench:respond`` of the command line.
"""

from __future__ import annotations

import json
import math
import os
import random
import signal
import time
from dataclasses import dataclass, field
from typing import Any

#: Channel counts and clocks of the boards the fake knows.
BOARDS = {
    "q2_usb": {"ai": 2, "ao": 2, "enc": 2, "dio": 8, "hw_clocks": 2, "max_hz": 10_000.0,
               "ranges": ((-10.0, 10.0),), "q8_series": False},
    "q8_usb": {"ai": 8, "ao": 8, "enc": 8, "dio": 8, "hw_clocks": 2, "max_hz": 50_000.0,
               "ranges": ((-10.0, 10.0), (-5.0, 5.0), (0.0, 10.0), (0.0, 5.0)),
               "q8_series": True},
}

#: How each lab's sensors are physically wired on a standard bench.
STANDARD = {
    "rotary-flexible-link": {"encoders": {0: "theta"}, "gauge": 1},
    "rotary-flexible-joint": {"encoders": {0: "theta", 1: "alpha"}, "gauge": None},
    "linear-flexible-joint": {"encoders": {0: "x_c", 1: "x_2"}, "gauge": None},
}
_SRV02_STEP = 2 * math.pi / 4096
_IP02_STEP = 22.7485e-6
_GAUGE_RAD_PER_V = 0.0606


def _twin(lab: str, seed: int, dt: float):
    if lab == "rotary-flexible-link":
        from flexlab.rigs.virtual_link import VirtualFlexibleLinkRig
        return VirtualFlexibleLinkRig(seed=seed, sample_time_s=dt)
    if lab == "rotary-flexible-joint":
        from flexlab.rigs.virtual_joint import VirtualFlexibleJointRig
        return VirtualFlexibleJointRig(seed=seed, sample_time_s=dt)
    from flexlab.rigs.virtual_linear import VirtualLinearFlexibleJointRig
    return VirtualLinearFlexibleJointRig(seed=seed, sample_time_s=dt)


@dataclass
class Plant:
    """A lab's twin behind the board's channels (public twin API only)."""

    lab: str
    seed: int = 0
    sample_time_s: float = 1e-3
    encoders: dict[int, str] = field(default_factory=dict)
    gauge_channel: int | None = None
    encoder_signs: dict[str, int] = field(default_factory=dict)
    encoder_steps: dict[str, float] = field(default_factory=dict)
    amplifier_gain: float = 1.0
    motor_sign: int = 1
    motor_channel: int = 0
    enable_lines: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        std = STANDARD[self.lab]
        self.encoders = self.encoders or dict(std["encoders"])
        if self.gauge_channel is None:
            self.gauge_channel = std["gauge"]
        for name in self.encoders.values():
            self.encoder_signs.setdefault(name, 1)
            self.encoder_steps.setdefault(name, _SRV02_STEP if name in ("theta", "alpha")
                                          else _IP02_STEP)
        self.twin = _twin(self.lab, self.seed, self.sample_time_s)
        self.twin.__enter__()
        self.twin.prepare("open_loop")
        self.base = {name: 0.0 for name in self.twin.sensor_names}
        self.held: dict[str, float] = {}
        self.pending: tuple[str, dict] | None = None
        self.experiments: list[tuple[str, dict]] = []
        self.motor_V = 0.0
        self.volts: list[float] = []  # the motor's voltage over each tick, in order
        self.later: list[tuple[float, str, float]] = []  # (time into the run, sensor, amount)
        self.run_time = 0.0

    def begin_run(self) -> None:
        """A task starts: what the person set up happens now (a twin ``prepare``)."""
        now = self.twin.read()
        for name in ("theta", "x_c", "x_2"):  # positions persist; deflections return to rest
            if name in now and math.isfinite(now[name]):
                self.base[name] += now["x_c"] if name == "x_2" else now[name]
        experiment, options = self.pending or ("open_loop", {})
        self.pending = None
        self.run_time = 0.0
        self.twin.prepare(experiment, **options)
        self.experiments.append((experiment, dict(options)))

    def step(self, motor_V: float) -> None:
        """One tick of the board's clock with ``motor_V`` on the motor."""
        self.motor_V = motor_V
        self.volts.append(motor_V)
        self.twin.write(motor_V)
        self.twin.wait()
        self.run_time += self.sample_time_s
        for item in [x for x in self.later if x[0] <= self.run_time]:
            self.later.remove(item)  # the person's hand, part way through the run
            self.held[item[1]] = self.held.get(item[1], 0.0) + item[2]

    def physical(self) -> dict[str, float]:
        """The sensors' true readings (SI) with the person's hands included."""
        r = self.twin.read()
        return {k: self.base.get(k, 0.0) + v + self.held.get(k, 0.0) for k, v in r.items()}

    def encoder_counts(self) -> dict[int, int]:
        """Raw counter values per channel (before the board's zero)."""
        p = self.physical()
        return {ch: self.encoder_signs[name] * int(math.floor(p[name] / self.encoder_steps[name]
                                                               + 0.5))
                for ch, name in self.encoders.items()}

    def gauge_volts(self) -> float:
        """The gauge's voltage (the twin's reading through its nominal calibration)."""
        p = self.physical()
        return max(-10.0, min(10.0, p["alpha"] / _GAUGE_RAD_PER_V))


class SimulatedPerson:
    """Does what flexlab's prompts ask, on the fake bench (a Prompter responder)."""

    def __init__(self, bench: Bench) -> None:
        self.bench = bench
        self.asked: list[str] = []
        self.moved = 1.0  # how much of a requested hand movement the person makes
        self.ruler_mm = 0.0

    def __call__(self, step) -> Any:
        self.asked.append(step.key)
        plant = self.bench.plant
        d = dict(step.data)
        key = step.key
        if key == "link.free_oscillation":
            plant.pending = ("free_oscillation", {"location": d.get("location", "tip")})
        elif key == "linear.free_response":
            plant.pending = ("free_oscillation",
                             {"initial_x2_m": -float(d.get("compression_mm", 25.0)) / 1e3})
        elif key == "linear.disturbance":
            plant.pending = ("closed_loop", {"disturbance_N": float(d.get("force_N", 2.0)),
                                             "disturbance_start_s": float(d.get("at_s", 0.5)),
                                             "disturbance_width_s": float(d.get("width_s", 0.2))})
        elif key == "check.rest":
            plant.held.clear()
        elif key == "linear.ruler_start":
            moved = 0.97 * float(d.get("distance_mm", 100.0))  # not quite what was asked
            plant.later += [(2.0, "x_c", moved / 1e3), (2.0, "x_2", moved / 1e3)]
            self.ruler_mm = round(moved * 2) / 2  # read on the ruler to half a millimetre
        elif key == "check.release":
            for name in ("alpha", "x_2"):  # let go of what springs back
                plant.held.pop(name, None)
        elif key == "check.move":
            amount = self.moved * float(d["amount"])
            plant.later.append((1.0, d["signal"], amount))
            if d["signal"] == "x_c":  # the load cart goes along with the motorized one
                plant.later.append((1.0, "x_2", amount))
        elif key == "linear.ruler":
            return self.ruler_mm
        elif key == "link.gauge_ruler":
            deflection = float(d["tip_mm"]) / 1e3 / plant.twin.true_parameters.Ll
            plant.held["alpha"] = deflection * plant.twin.true_parameters.gauge_gain
            return float(d["tip_mm"])
        elif key.startswith("link.mode_nodes"):
            return ""  # nothing seen by eye
        return None


class Bench:
    """Boards, the plant behind them, the clock, faults and a log of what was written."""

    def __init__(self, *, lab: str = "rotary-flexible-link", seed: int = 0,
                 boards: tuple[tuple[str, str], ...] = (("q2_usb", "0"),),
                 clock: str = "virtual", sample_time_s: float = 1e-3,
                 latency_s: tuple[float, float] = (20e-6, 80e-6),
                 faults: list[dict] | None = None, log_path: str | None = None,
                 plant: dict | None = None) -> None:
        self.lab = lab
        self.boards = {tuple(b) for b in boards}
        self.clock = clock
        self.faults = [dict(f) for f in (faults or [])]
        self.latency_s = tuple(latency_s)
        self.rng = random.Random(seed)
        self.plant = Plant(lab=lab, seed=seed, sample_time_s=sample_time_s, **(plant or {}))
        self.person = SimulatedPerson(self)
        self.log_path = log_path
        self._log = open(log_path, "a", buffering=1) if log_path else None  # noqa: SIM115
        self.open_cards: dict[tuple[str, str], Any] = {}
        self.motor_writes: list[tuple[float, int, float]] = []
        self.events: list[tuple[float, str, Any]] = []
        self.violations: list[str] = []
        self._epoch = time.perf_counter()
        self._now = 0.0
        self.tasks_started = 0
        import flexlab.rigs.hil.rig as driver

        driver.HOST_CLOCK = self.host_clock if clock == "virtual" else time.perf_counter

    # --- time -----------------------------------------------------------------------
    def now(self) -> float:
        """Host time (s) as the board sees it."""
        if self.clock == "realtime":
            return time.perf_counter() - self._epoch
        return self._now

    def host_clock(self) -> float:
        """The host's clock for the driver (pass as ``HILRig(host_clock=...)``)."""
        return self.now()

    def wait_until(self, t: float) -> None:
        """Block until host time ``t`` (sleep, or jump in simulated time)."""
        if self.clock == "realtime":
            delay = t - self.now()
            if delay > 0:
                time.sleep(delay)
        else:
            self._now = max(self._now, t)

    def spend(self, seconds: float) -> None:
        """The program is busy (or stalled) for ``seconds``."""
        if self.clock == "realtime":
            time.sleep(seconds)
        else:
            self._now += seconds

    def read_latency(self) -> float:
        lo, hi = self.latency_s
        return self.rng.uniform(lo, hi)

    # --- faults and logs -------------------------------------------------------------------
    def fault(self, kind: str, **match) -> dict | None:
        """The first armed fault of ``kind`` whose fields match.

        A fault without a field matches any value of it; ``"task": n`` limits it to the
        n-th task started on the bench (0 first).
        """
        match.setdefault("task", self.tasks_started - 1)
        for f in self.faults:
            if f["kind"] == kind and all(f.get(k, v) == v for k, v in match.items()):
                return f
        return None

    def event(self, name: str, detail: Any = None) -> None:
        self.events.append((self.now(), name, detail))

    def log_write(self, channel: int, volts: float) -> None:
        self.motor_writes.append((self.now(), channel, volts))
        if self._log:
            self._log.write(f"{self.now():.6f},{channel},{volts!r}\n")

    def violation(self, text: str) -> None:
        self.violations.append(text)


_BENCH: Bench | None = None


def install(**config) -> Bench:
    """Make a new bench the one the fake board is wired to."""
    global _BENCH
    _BENCH = Bench(**config)
    return _BENCH


def current() -> Bench:
    """The installed bench (from ``FAKE_QUANSER_BENCH`` on first use, else a default one)."""
    global _BENCH
    if _BENCH is None:
        raw = os.environ.get("FAKE_QUANSER_BENCH")
        _BENCH = Bench(**json.loads(raw)) if raw else Bench()
    return _BENCH


def respond(step) -> Any:
    """The installed bench's simulated person, as a Prompter responder (``--responder``)."""
    return current().person(step)


def send_signal(signum: int) -> None:
    """Deliver ``signum`` to this process (a kill from another terminal)."""
    os.kill(os.getpid(), signal.Signals(signum))
