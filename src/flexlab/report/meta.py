"""Who hands the report in, and what produced it: the title block, the footer, the options.

The title block comes from options (``--student``, ``--group``, ``--course``,
``--instructor``, ``--date``) or from a small TOML file; an option given on the
command line wins over the file::

    # report.toml
    student = "Ada Lovelace"
    group = "B3"
    course = "MECH 467 Control Systems Laboratory"
    instructor = "Dr. N. Wiener"
    date = "2026-12-15"

Examples
--------
>>> tb = TitleBlock(student="Ada Lovelace", group="B3")
>>> tb.merged(TitleBlock(group="C1", course="MECH 467")).fields()[:3]
[('Student', 'Ada Lovelace'), ('Group', 'C1'), ('Course', 'MECH 467')]
"""

from __future__ import annotations

import datetime as _dt
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from flexlab.errors import DataError

_TITLE_FIELDS = ("student", "group", "course", "instructor", "date")


@dataclass(frozen=True)
class TitleBlock:
    """The title block of a hand-in: every field optional (a blank line is printed)."""

    student: str | None = None
    group: str | None = None
    course: str | None = None
    instructor: str | None = None
    date: str | None = None

    def merged(self, other: TitleBlock) -> TitleBlock:
        """This block with the fields ``other`` sets replaced by ``other``'s."""
        return replace(self, **{f.name: getattr(other, f.name) for f in fields(other)
                                if getattr(other, f.name) is not None})

    def fields(self) -> list[tuple[str, str | None]]:
        """(label, value) pairs in print order."""
        return [(name.capitalize(), getattr(self, name)) for name in _TITLE_FIELDS]

    def to_dict(self) -> dict[str, str | None]:
        """The fields by name."""
        return {name: getattr(self, name) for name in _TITLE_FIELDS}

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], *, source: str = "title block") -> TitleBlock:
        """A block from a mapping; an unknown key or a non-text value is a :class:`DataError`."""
        table = data.get("title", data) if isinstance(data.get("title"), Mapping) else data
        unknown = sorted(set(table) - set(_TITLE_FIELDS))
        if unknown:
            raise DataError(f"{source}: unknown field(s) {', '.join(unknown)}; the title block "
                            f"has {', '.join(_TITLE_FIELDS)}")
        values = {}
        for key, value in table.items():
            if isinstance(value, (_dt.date, _dt.datetime)):
                value = value.isoformat()
            if not isinstance(value, (str, int)):
                raise DataError(f"{source}: {key} must be text; got {value!r}")
            values[key] = str(value)
        return cls(**values)


def load_title_block(path: str | os.PathLike) -> TitleBlock:
    """Read a title block from a TOML file (top-level keys or a ``[title]`` table).

    Raises
    ------
    DataError
        The file is missing, is not TOML, or has an unknown field.
    """
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise DataError(f"title block file {p} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"cannot read title block file {p}: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise DataError(f"title block file {p} is not valid TOML: {exc}") from None
    return TitleBlock.from_mapping(data, source=str(p))


@dataclass(frozen=True)
class Footer:
    """What produced the report: printed at its end and at the foot of each printed page."""

    flexlab_version: str
    built: str
    lab: str | None = None
    rig: str | None = None
    seed: int | None = None

    def text(self) -> str:
        """One line: ``flexlab 0.1.0 · rotary-flexible-link · virtual rig, seed 0 · ...``."""
        parts = [f"flexlab {self.flexlab_version}"]
        if self.lab:
            parts.append(self.lab)
        if self.rig:
            parts.append(f"{self.rig} rig" + (f", seed {self.seed}" if self.seed is not None
                                              else ""))
        parts.append(f"built {self.built}")
        return " · ".join(parts)

    def to_dict(self) -> dict[str, Any]:
        """The fields by name."""
        return {"flexlab_version": self.flexlab_version, "built": self.built, "lab": self.lab,
                "rig": self.rig, "seed": self.seed}


def footer_from_results(results: Mapping[str, Any], *, built: str | None = None) -> Footer:
    """The footer of a lab's ``results`` (version, lab, rig kind and seed)."""
    import flexlab

    rig = results.get("rig") or {}
    seed = rig.get("seed")
    return Footer(flexlab_version=str(results.get("flexlab_version", flexlab.__version__)),
                  built=built or _dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z"),
                  lab=results.get("lab"), rig=rig.get("kind"),
                  seed=int(seed) if isinstance(seed, int) else None)


@dataclass(frozen=True)
class ReportOptions:
    """Options of a report build.

    Attributes
    ----------
    title_block : TitleBlock
        Student, group, course, instructor, date.
    hide_truth : bool
        Leave out the virtual rig's true parameters and everything computed from them
        (identification errors); results.json keeps them.
    pdf : bool
        Also write ``report.pdf``.
    built : str, optional
        Build date printed in the footer (default: now).
    """

    title_block: TitleBlock = field(default_factory=TitleBlock)
    hide_truth: bool = False
    pdf: bool = False
    built: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """The options as results or a log would record them."""
        return {"title_block": self.title_block.to_dict(), "hide_truth": self.hide_truth,
                "pdf": self.pdf}
