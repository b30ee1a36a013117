"""A rig's wiring as data: board, channels, calibration, amplifier, limits, deadlines.

One TOML file per rig (``flexlab rig init`` writes a commented one, ``rig check``
confirms and corrects it, ``--wiring FILE`` uses it).  Units are in the keys: angles
in degrees, lengths in millimetres, times in milliseconds; :class:`Wiring` holds
everything in SI.  Every value is checked, and a bad one is refused in one line that
names the file, the table and the key.

The defaults are the boards and amplifiers the workbooks name (a Quanser Q2-USB or
Q8-USB with a VoltPAQ-X1), the SRV02's 4096-count encoder, the IP02's
22.7485 um/count cart encoder and the FLEXGAGE calibration of Quanser's
configuration script (0.0606 rad/V, to be confirmed on each unit by ``rig check``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from flexlab.errors import ParameterError
from flexlab.params.catalog import ROTARY_FLEXIBLE_LINK, SRV02_IO
from flexlab.params.ip02 import IP02_IO, LINEAR_FLEXIBLE_JOINT
from flexlab.params.rotflex import ROTARY_FLEXIBLE_JOINT
from flexlab.rigs.hil.timing import DeadlinePolicy

__all__ = ["AMPLIFIERS", "BOARDS", "LAB_SIGNALS", "AmplifierWiring", "BoardSpec",
           "EncoderWiring", "GaugeWiring", "MotorWiring", "Wiring", "default_wiring",
           "parse_wiring"]

_DEG = math.pi / 180.0


@dataclass(frozen=True)
class BoardSpec:
    """Channel counts of a HIL board (what channel numbers are valid)."""

    title: str
    analog_inputs: int
    analog_outputs: int
    encoders: int
    digital: int


#: The boards flexlab knows: the workbooks' Q2-USB and Q8-USB, and the QPIDe.
BOARDS = {"q2_usb": BoardSpec("Quanser Q2-USB", 2, 2, 2, 8),
          "q8_usb": BoardSpec("Quanser Q8-USB", 8, 8, 8, 8),
          "qpid_e": BoardSpec("Quanser QPIDe", 8, 8, 8, 56)}

#: Amplifier presets: gain K_AMP and the digital lines that enable it.  Check the gain
#: switch or cable of your unit; the enable lines depend on how it is wired.
AMPLIFIERS = {"VoltPAQ-X1": (1.0, ()), "VoltPAQ-X2": (3.0, (0,)), "VoltPAQ-X4": (3.0, (0,)),
              "UPM": (3.0, ())}

#: What each lab reads: encoders (name -> default channel) and a strain gauge.
LAB_SIGNALS: dict[str, dict[str, Any]] = {
    ROTARY_FLEXIBLE_LINK: {"encoders": {"theta": 0}, "gauge": "alpha",
                           "limits": {"alpha": 25.0 * _DEG, "theta": 180.0 * _DEG}},
    ROTARY_FLEXIBLE_JOINT: {"encoders": {"theta": 0, "alpha": 1}, "gauge": None,
                            "limits": {"alpha": 30.0 * _DEG, "theta": 180.0 * _DEG}},
    LINEAR_FLEXIBLE_JOINT: {"encoders": {"x_c": 0, "x_2": 1}, "gauge": None,
                            "limits": {"x_c": 0.15, "x_2": 0.20, "dx": 0.05}},
}
_ANGLES = ("theta", "alpha")


@dataclass(frozen=True)
class EncoderWiring:
    """One encoder input: ``reading = sign * counts * (2 pi / counts_per_rev or m_per_count)``."""

    signal: str
    channel: int
    sign: int = 1
    counts_per_rev: int | None = None
    m_per_count: float | None = None

    @property
    def unit_per_count(self) -> float:
        """Radians or metres per count, sign included."""
        if self.counts_per_rev is not None:
            return self.sign * 2.0 * math.pi / self.counts_per_rev
        return self.sign * float(self.m_per_count)


@dataclass(frozen=True)
class GaugeWiring:
    """A strain gauge on an analog input: ``alpha = sign * (V - offset_V) * rad_per_V``."""

    signal: str
    analog_input: int
    rad_per_V: float
    offset_V: float = 0.0
    sign: int = 1


@dataclass(frozen=True)
class MotorWiring:
    """The analog output to the amplifier and the motor voltage limit."""

    analog_output: int = 0
    sign: int = 1
    max_voltage_V: float = 10.0


@dataclass(frozen=True)
class AmplifierWiring:
    """The power amplifier: ``DAC volts = motor volts / gain``, and its enable lines."""

    model: str = "VoltPAQ-X1"
    gain: float = 1.0
    max_dac_V: float = 10.0
    enable_lines: tuple[int, ...] = ()
    enable_expiration: str = "low"


@dataclass(frozen=True)
class Wiring:
    """Everything a HIL rig needs to know about one bench (SI units)."""

    lab: str
    board_type: str = "q2_usb"
    board_identifier: str = "0"
    sample_time_s: float = 1e-3
    watchdog_timeout_s: float = 0.05
    motor: MotorWiring = field(default_factory=MotorWiring)
    amplifier: AmplifierWiring = field(default_factory=AmplifierWiring)
    encoders: tuple[EncoderWiring, ...] = ()
    gauge: GaugeWiring | None = None
    limits: Mapping[str, float] = field(default_factory=dict)
    deadline: DeadlinePolicy = field(default_factory=DeadlinePolicy)
    #: Where the wiring came from (a file, or the defaults); not part of equality.
    source: str = field(default="flexlab defaults", compare=False)

    @property
    def sensor_names(self) -> tuple[str, ...]:
        """The readings, in the lab's order (``theta, alpha`` or ``x_c, x_2``)."""
        names = [e.signal for e in self.encoders] + ([self.gauge.signal] if self.gauge else [])
        order = list(LAB_SIGNALS[self.lab]["encoders"]) + [LAB_SIGNALS[self.lab]["gauge"]]
        return tuple(sorted(names, key=order.index))

    @property
    def board(self) -> BoardSpec:
        """Channel counts of the board."""
        return BOARDS[self.board_type]

    def encoder(self, signal: str) -> EncoderWiring:
        """The encoder that reads ``signal``."""
        for e in self.encoders:
            if e.signal == signal:
                return e
        raise KeyError(signal)

    def with_encoder(self, signal: str, **changes: Any) -> Wiring:
        """A copy with one encoder's fields changed (e.g. ``sign=-1``)."""
        return replace(self, encoders=tuple(replace(e, **changes) if e.signal == signal else e
                                            for e in self.encoders))

    def to_dict(self) -> dict[str, Any]:
        """Plain description (recorded in every run's provenance)."""
        from dataclasses import asdict

        out = asdict(self)
        out["deadline"] = self.deadline.to_dict()
        out["limits"] = dict(self.limits)
        return out


def default_wiring(lab: str, *, board: str = "q2_usb", amplifier: str = "VoltPAQ-X1") -> Wiring:
    """The default wiring of a lab's bench.

    Parameters
    ----------
    lab : str
        Lab id.
    board : str
        ``"q2_usb"``, ``"q8_usb"`` or ``"qpid_e"``.
    amplifier : str
        A key of :data:`AMPLIFIERS`.

    Examples
    --------
    >>> w = default_wiring("linear-flexible-joint")
    >>> w.sensor_names, w.encoder("x_2").channel, round(w.limits["dx"] * 1e3)
    (('x_c', 'x_2'), 1, 50)
    """
    if lab not in LAB_SIGNALS:
        raise ParameterError(f"unknown lab {lab!r}; wiring is defined for: "
                             f"{', '.join(LAB_SIGNALS)}")
    if board not in BOARDS:
        raise ParameterError(f"unknown board {board!r}; use one of {', '.join(BOARDS)}")
    if amplifier not in AMPLIFIERS:
        raise ParameterError(f"unknown amplifier {amplifier!r}; use one of "
                             f"{', '.join(AMPLIFIERS)}")
    spec = LAB_SIGNALS[lab]
    encoders = tuple(
        EncoderWiring(name, ch, 1, counts_per_rev=int(SRV02_IO["encoder_counts_per_rev"]))
        if name in _ANGLES else
        EncoderWiring(name, ch, 1, m_per_count=float(IP02_IO["K_EC_m_per_count"]))
        for name, ch in spec["encoders"].items())
    gauge = (GaugeWiring(spec["gauge"], 1, float(SRV02_IO["gauge_rad_per_V"]))
             if spec["gauge"] else None)
    gain, lines = AMPLIFIERS[amplifier]
    # the Q8 series only accepts tri-state as the digital lines' watchdog state
    expiration = "tristate" if board == "q8_usb" else "low"
    return Wiring(lab=lab, board_type=board, encoders=encoders, gauge=gauge,
                  amplifier=AmplifierWiring(amplifier, gain, 10.0, tuple(lines), expiration),
                  limits=dict(spec["limits"]))


# --- reading a file --------------------------------------------------------------------------
class _Table:
    """One table of the file: typed getters that refuse bad values in one line."""

    def __init__(self, data: Any, name: str, source: str, keys: tuple[str, ...]) -> None:
        self.name, self.source = name, source
        if not isinstance(data, Mapping):
            raise ParameterError(f"{source}: [{name}] must be a table; got {data!r}")
        unknown = sorted(set(data) - set(keys))
        if unknown:
            raise ParameterError(f"{source}: unknown key {unknown[0]!r} in [{name}]; valid keys: "
                                 f"{', '.join(keys)}")
        self.data = data

    def fail(self, key: str, rule: str) -> ParameterError:
        return ParameterError(f"{self.source}: [{self.name}] {key} must be {rule}; got "
                              f"{self.data.get(key)!r}")

    def number(self, key: str, default: float, low: float, high: float, *,
               low_open: bool = True, unit: str = "") -> float:
        v = self.data.get(key, default)
        ok = (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
              and (low < v if low_open else low <= v) and v <= high)
        if not ok:
            sep = " " if unit else ""
            bound = "(" if low_open else "["
            raise self.fail(key, f"a number in {bound}{low:g}, {high:g}]{sep}{unit}")
        return float(v)

    def integer(self, key: str, default: int, low: int, high: int) -> int:
        v = self.data.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or not low <= v <= high:
            raise self.fail(key, f"an integer from {low} to {high}")
        return v

    def sign(self, key: str = "sign") -> int:
        v = self.data.get(key, 1)
        if isinstance(v, bool) or v not in (1, -1):
            raise self.fail(key, "1 or -1")
        return int(v)

    def text(self, key: str, default: str, choices: tuple[str, ...] | None = None) -> str:
        v = self.data.get(key, default)
        if not isinstance(v, str) or (choices is not None and v not in choices):
            rule = f"one of {', '.join(repr(c) for c in choices)}" if choices else "a string"
            raise self.fail(key, rule)
        return v


def parse_wiring(data: Mapping[str, Any], *, source: str = "wiring",
                 lab: str | None = None) -> Wiring:
    """Check a wiring table (as read from TOML) and return the :class:`Wiring`.

    Parameters
    ----------
    data : mapping
        The file's content.
    source : str
        Name of the file, for messages.
    lab : str, optional
        The lab the wiring must be for.

    Raises
    ------
    ParameterError
        For anything missing, unknown, of the wrong type or out of range.
    """
    top = _Table(data, "top level", source, ("lab", "sample_time_ms", "board", "motor",
                                              "amplifier", "encoders", "gauge", "limits",
                                              "deadline", "watchdog"))
    file_lab = data.get("lab")
    if file_lab not in LAB_SIGNALS:
        raise ParameterError(f"{source}: lab must be one of {', '.join(LAB_SIGNALS)}; got "
                             f"{file_lab!r}")
    if lab is not None and file_lab != lab:
        raise ParameterError(f"{source} is the wiring of the {file_lab} lab, not of {lab}; use "
                             f"'flexlab rig init --lab {lab}' to write one")
    spec = LAB_SIGNALS[file_lab]
    dt = top.number("sample_time_ms", 1.0, 0.1, 10.0, low_open=False, unit="ms") / 1e3

    board_t = _Table(data.get("board", {}), "board", source, ("type", "identifier"))
    board_type = board_t.text("type", "q2_usb", tuple(BOARDS))
    board = BOARDS[board_type]
    ident = board_t.text("identifier", "0")

    mot = _Table(data.get("motor", {}), "motor", source, ("analog_output", "sign",
                                                          "max_voltage_V"))
    motor = MotorWiring(mot.integer("analog_output", 0, 0, board.analog_outputs - 1),
                        mot.sign(), mot.number("max_voltage_V", 10.0, 0.0, 24.0, unit="V"))

    amp = _Table(data.get("amplifier", {}), "amplifier", source,
                 ("model", "gain", "max_dac_V", "enable_lines", "enable_expiration"))
    lines = amp.data.get("enable_lines", [])
    if (not isinstance(lines, list) or len(set(lines)) != len(lines) or
            any(isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < board.digital
                for v in lines)):
        raise amp.fail("enable_lines", f"a list of distinct digital outputs from 0 to "
                                       f"{board.digital - 1}")
    amplifier = AmplifierWiring(amp.text("model", "VoltPAQ-X1"),
                                amp.number("gain", 1.0, 0.0, 50.0, unit="V/V"),
                                amp.number("max_dac_V", 10.0, 0.0, 10.0, unit="V"),
                                tuple(lines), amp.text("enable_expiration", "low",
                                                       ("low", "tristate")))

    enc_all = data.get("encoders", {})
    if not isinstance(enc_all, Mapping):
        raise ParameterError(f"{source}: [encoders] must hold one table per encoder")
    wanted = spec["encoders"]
    for name in enc_all:
        if name not in wanted:
            raise ParameterError(f"{source}: unknown encoder [encoders.{name}]; the "
                                 f"{file_lab} lab reads {', '.join(wanted)}")
    encoders = []
    for name in wanted:
        if name not in enc_all:
            raise ParameterError(f"{source}: [encoders.{name}] is missing (its channel, sign "
                                 "and resolution)")
        angle = name in _ANGLES
        t = _Table(enc_all[name], f"encoders.{name}", source,
                   ("channel", "sign", "counts_per_rev" if angle else "um_per_count"))
        channel = t.integer("channel", wanted[name], 0, board.encoders - 1)
        if angle:
            cpr = t.integer("counts_per_rev", int(SRV02_IO["encoder_counts_per_rev"]), 4, 2**24)
            encoders.append(EncoderWiring(name, channel, t.sign(), counts_per_rev=cpr))
        else:
            um = t.number("um_per_count", float(IP02_IO["K_EC_m_per_count"]) * 1e6, 0.0, 1000.0,
                          unit="um")
            encoders.append(EncoderWiring(name, channel, t.sign(), m_per_count=um / 1e6))
    channels = [e.channel for e in encoders]
    if len(set(channels)) != len(channels):
        raise ParameterError(f"{source}: two encoders are on channel "
                             f"{max(channels, key=channels.count)}; each needs its own")

    gauge = None
    if spec["gauge"]:
        g = _Table(data.get("gauge", {}), "gauge", source,
                   ("analog_input", "rad_per_V", "offset_V", "sign"))
        gauge = GaugeWiring(spec["gauge"], g.integer("analog_input", 1, 0,
                                                     board.analog_inputs - 1),
                            g.number("rad_per_V", float(SRV02_IO["gauge_rad_per_V"]), 0.0, 1.0,
                                     unit="rad/V"),
                            g.number("offset_V", 0.0, -10.0, 10.0, low_open=False, unit="V"),
                            g.sign())
    elif "gauge" in data:
        raise ParameterError(f"{source}: the {file_lab} lab has no strain gauge; remove [gauge]")

    names = {"alpha_deg": "alpha", "theta_deg": "theta", "x_c_mm": "x_c", "x_2_mm": "x_2",
             "dx_mm": "dx"}
    keys = tuple(k for k, v in names.items() if v in spec["limits"])
    lim = _Table(data.get("limits", {}), "limits", source, keys)
    limits = {}
    for key in keys:
        sig = names[key]
        scale = _DEG if key.endswith("_deg") else 1e-3
        high = 180.0 if key.endswith("_deg") else 500.0
        default = spec["limits"][sig] / scale
        limits[sig] = lim.number(key, default, 0.0, high, unit=key.rsplit("_", 1)[1]) * scale

    dl = _Table(data.get("deadline", {}), "deadline", source,
                ("max_consecutive_misses", "max_late_ms"))
    policy = DeadlinePolicy(dl.integer("max_consecutive_misses", 10, 1, 10_000),
                            dl.number("max_late_ms", 20.0, dt * 1e3, 1000.0, unit="ms") / 1e3)
    wd = _Table(data.get("watchdog", {}), "watchdog", source, ("timeout_ms",))
    timeout = wd.number("timeout_ms", 50.0, 2.0 * dt * 1e3, 500.0, low_open=False,
                        unit="ms") / 1e3
    return Wiring(lab=file_lab, board_type=board_type, board_identifier=ident, sample_time_s=dt,
                  watchdog_timeout_s=timeout, motor=motor, amplifier=amplifier,
                  encoders=tuple(encoders), gauge=gauge, limits=limits, deadline=policy,
                  source=source)
