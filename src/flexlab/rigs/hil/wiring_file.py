"""Wiring files: read and check one, write a commented one (``flexlab rig init``).

A file that exists is never overwritten by :func:`write_wiring` unless asked; an
update (after ``rig check``) keeps the previous file beside the new one.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from flexlab.errors import MissingDependencyError, ParameterError
from flexlab.rigs.hil.wiring import BOARDS, LAB_SIGNALS, Wiring, default_wiring, parse_wiring

__all__ = ["load_wiring", "rig_init", "update_wiring", "wiring_toml", "write_wiring"]

_TITLES = {"rotary-flexible-link": "rotary flexible link (SRV02 + FLEXGAGE)",
           "rotary-flexible-joint": "rotary flexible joint (SRV02 + ROTFLEX)",
           "linear-flexible-joint": "linear flexible joint (IP02 + LFJC-E)"}
_SIGNAL_TITLES = {"theta": "servo (load gear) angle", "alpha": "arm angle across the joint",
                  "x_c": "motorized cart (IP02) position", "x_2": "load cart (LFJC-E) position"}


def _toml_reader():
    try:
        import tomllib
    except ImportError:  # Python 3.10
        try:
            import tomli as tomllib  # type: ignore[no-redef]
        except ImportError:
            raise MissingDependencyError("reading wiring files on Python 3.10 needs the 'tomli' "
                                         "package: pip install tomli") from None
    return tomllib


def load_wiring(path: str | os.PathLike, *, lab: str | None = None) -> Wiring:
    """Read and check a wiring file.

    Parameters
    ----------
    path : path-like
        The TOML file.
    lab : str, optional
        The lab it must be for.

    Raises
    ------
    ParameterError
        A missing or unreadable file, invalid TOML, or any bad value (one line, naming
        the file, the table and the key).
    """
    p = Path(path)
    tomllib = _toml_reader()
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ParameterError(f"wiring file {p} not found; write one with 'flexlab rig init "
                             f"--lab {lab or 'LAB'} --out {p}'") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"cannot read the wiring file {p}: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{p}: not valid TOML: {exc}") from None
    return parse_wiring(data, source=str(p), lab=lab)


def _num(v: float) -> str:
    return repr(round(float(v), 12))


def wiring_toml(w: Wiring) -> str:
    """The wiring as a commented TOML file (what ``rig init`` writes).

    Examples
    --------
    >>> from flexlab.rigs.hil.wiring import default_wiring, parse_wiring
    >>> import tomllib
    >>> w = default_wiring("rotary-flexible-joint")
    >>> parse_wiring(tomllib.loads(wiring_toml(w))) == w
    True
    """
    a, m = w.amplifier, w.motor
    positive = {"theta": "counter-clockwise (seen from above)",
                "x_c": "away from the motor end", "x_2": "away from the motor end"}
    motion = positive.get(w.encoders[0].signal, "counter-clockwise")
    out = [
        f"# flexlab wiring of the {_TITLES[w.lab]} on a Quanser HIL board.",
        "# Written by 'flexlab rig init'; confirm it on the bench with",
        f"#   flexlab rig check --lab {w.lab} --wiring THIS_FILE",
        "# Units are in the names: angles in degrees, lengths in mm, times in ms.",
        "# Signs: every reading is positive " + motion + ", and a positive",
        "# motor voltage moves the servo or cart that way.",
        "",
        f'lab = "{w.lab}"',
        f"sample_time_ms = {_num(w.sample_time_s * 1e3)}  # the board's clock paces the loop",
        "",
        "[board]",
        f'type = "{w.board_type}"  # {", ".join(f"{k} ({v.title})" for k, v in BOARDS.items())}',
        f'identifier = "{w.board_identifier}"  # "0": the first board of that type',
        "",
        "[motor]",
        f"analog_output = {m.analog_output}  # DAC channel to the amplifier's command input",
        f"sign = {m.sign}  # -1 if a positive voltage moves it the wrong way",
        f"max_voltage_V = {_num(m.max_voltage_V)}  # motor voltage never exceeds this",
        "",
        "[amplifier]",
        f'model = "{a.model}"',
        f"gain = {_num(a.gain)}  # K_AMP (V/V): the DAC gets motor volts / gain; 1 for a "
        "VoltPAQ-X1, 3 for a VoltPAQ-X2 or a UPM set to 3",
        f"max_dac_V = {_num(a.max_dac_V)}  # the DAC command is clipped here too",
        f"enable_lines = [{', '.join(str(v) for v in a.enable_lines)}]  # digital outputs "
        "that enable it (set high on open, low on close); [] if it has none",
        f'enable_expiration = "{a.enable_expiration}"  # their state if the watchdog '
        'expires: "low", or "tristate" (the Q8 series accepts only that)',
    ]
    for e in w.encoders:
        out += ["", f"[encoders.{e.signal}]  # {_SIGNAL_TITLES[e.signal]}",
                f"channel = {e.channel}", f"sign = {e.sign}"]
        if e.counts_per_rev is not None:
            out.append(f"counts_per_rev = {e.counts_per_rev}  # 4096 (4X, standard encoder); "
                       "8192 for the high-resolution one")
        else:
            note = ("IP02 cart encoder" if e.signal == "x_c" else
                    "assumed equal to the IP02's; measure it with the ruler "
                    "(rig check) as the lab asks")
            out.append(f"um_per_count = {_num(e.m_per_count * 1e6)}  # {note}")
    if w.gauge is not None:
        g = w.gauge
        out += ["", "[gauge]  # FLEXGAGE strain gauge: link deflection alpha",
                f"analog_input = {g.analog_input}",
                f"rad_per_V = {_num(g.rad_per_V)}  # calibration; unverified default, "
                "measured by 'rig check' with a ruler",
                f"offset_V = {_num(g.offset_V)}  # reading with the link straight, measured "
                "by 'rig check'",
                f"sign = {g.sign}"]
    units = {"theta": ("theta_deg", 180 / 3.141592653589793),
             "alpha": ("alpha_deg", 180 / 3.141592653589793), "x_c": ("x_c_mm", 1e3),
             "x_2": ("x_2_mm", 1e3), "dx": ("dx_mm", 1e3)}
    out += ["", "[limits]  # |reading| beyond one: 0 V in that very sample, run stopped"]
    for sig in LAB_SIGNALS[w.lab]["limits"]:
        key, scale = units[sig]
        note = "  # x_2 - x_c, the spring's stretch" if sig == "dx" else ""
        out.append(f"{key} = {_num(round(w.limits[sig] * scale, 9))}{note}")
    d = w.deadline
    out += ["", "[deadline]  # a sample is late when its output went out after the next sample",
            f"max_consecutive_misses = {d.max_consecutive_misses}  # stop after this many in a "
            "row ...",
            f"max_late_ms = {_num(d.max_late_s * 1e3)}  # ... or at one sample later than this",
            "", "[watchdog]",
            f"timeout_ms = {_num(w.watchdog_timeout_s * 1e3)}  # not reloaded for this long: "
            "the board itself sets 0 V and disables the amplifier", ""]
    return "\n".join(out)


def write_wiring(w: Wiring, path: str | os.PathLike, *, overwrite: bool = False) -> Path:
    """Write ``w`` as a commented TOML file (refusing to replace a file unless ``overwrite``)."""
    p = Path(path)
    if p.exists() and not overwrite:
        raise ParameterError(f"{p} already exists; choose another --out or remove it first")
    if not p.parent.is_dir():
        raise ParameterError(f"cannot write {p}: the folder {p.parent} does not exist")
    tmp = p.with_name(f".{p.name}.part")
    try:
        tmp.write_text(wiring_toml(w), encoding="utf-8")
        os.replace(tmp, p)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise ParameterError(f"cannot write {p}: {exc.strerror or exc}") from None
    return p


def update_wiring(w: Wiring, path: str | os.PathLike) -> tuple[Path, Path | None]:
    """Replace a wiring file by ``w``, keeping the old one as ``NAME.before-check-DATE``.

    Returns
    -------
    path, backup
        The file written and where the previous one went (``None`` if there was none).
    """
    p = Path(path)
    backup = None
    if p.exists():
        backup = p.with_name(f"{p.name}.before-check-{time.strftime('%Y%m%d-%H%M%S')}")
        n = 1
        while backup.exists():
            n += 1
            backup = p.with_name(f"{p.name}.before-check-{time.strftime('%Y%m%d-%H%M%S')}-{n}")
        backup.write_bytes(p.read_bytes())
    return write_wiring(w, p, overwrite=True), backup


def rig_init(lab: str, out: str | os.PathLike | None = None, *, board: str = "q2_usb",
             amplifier: str = "VoltPAQ-X1") -> Path:
    """``flexlab rig init --lab L [--out FILE]``: write the default wiring of a lab.

    Parameters
    ----------
    lab : str
        Lab id.
    out : path-like, optional
        Where to write (default ``wiring-<lab>.toml`` in the current folder); an
        existing file is refused.
    board, amplifier : str
        See :func:`flexlab.rigs.hil.wiring.default_wiring`.

    Returns
    -------
    Path
        The file written.
    """
    w = default_wiring(lab, board=board, amplifier=amplifier)
    return write_wiring(w, out if out is not None else f"wiring-{lab}.toml")
