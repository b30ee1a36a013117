"""Checks and housekeeping of an output folder (used by :mod:`.outputs`).

Each refusal of :func:`check_target` is an :class:`~flexlab.errors.OutputError` with
one line that names the folder, the reason and what to do; the checks change nothing
on disk.  :func:`keep_earlier_result` moves an earlier result (only the files its
marker lists, and partial files of an interrupted write) into a folder of its own.
"""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path
from typing import Any

from flexlab.errors import OutputError
from flexlab.fileio import TEMP_FILE_PATTERN, FolderLock, writable_folder

__all__ = ["check_target", "earlier_destination", "free_bytes", "keep_earlier_result",
           "read_marker", "stale_temporary_folders"]

#: Files a desktop puts into folders by itself; they do not make a folder "the user's".
_IGNORED = frozenset({".DS_Store", "Thumbs.db", "desktop.ini"})
#: What flexlab 0.1.0 wrote (it had no marker).
_LEGACY = frozenset({"results.json", "report.html", "figures", "data"})
_NOTHING = "(nothing was written)"


def check_target(path: Path, *, given: Path, marker_name: str, lock_name: str,
                 earlier_name: str, reserve_name: str = ".flexlab-reserve",
                 locked_by_us: bool = False) -> tuple[str, dict[str, Any] | None]:
    """Refuse a folder flexlab may not write; else its state and the earlier marker.

    ``locked_by_us`` skips the test for another run's lock (the caller holds it).

    Returns
    -------
    state, marker
        ``"new"``, ``"empty"``, ``"earlier result"`` or ``"interrupted result"``, and
        the marker of the earlier result (None for a new or empty folder).

    Raises
    ------
    OutputError
        See :mod:`flexlab.report.outputs` for the rules.
    """
    if path.is_symlink() and not path.exists():
        raise OutputError(f"--out {given} is a broken symbolic link; remove it or choose "
                          f"another --out {_NOTHING}")
    real = path.resolve()
    cwd = Path.cwd().resolve()
    if real == cwd or real in cwd.parents:
        what = "the current folder" if real == cwd else "a folder that contains the current one"
        raise OutputError(f"--out {given} is {what}; a run writes into a folder of its own: "
                          f"give e.g. --out flexlab-out {_NOTHING}")
    if real == Path.home().resolve() or real == Path(real.anchor):
        what = "the root folder" if real == Path(real.anchor) else "your home folder"
        raise OutputError(f"--out {given} is {what}; a run writes into a folder of its own: "
                          f"give e.g. --out {Path(given) / 'flexlab-out'} {_NOTHING}")
    if path.exists() and not path.is_dir():
        raise OutputError(f"output path {given} exists and is not a folder; choose another "
                          f"--out {_NOTHING}")
    if not path.exists():
        ancestor = _nearest_existing(real)
        if not ancestor.is_dir():
            raise OutputError(f"cannot create the output folder {given}: {ancestor} is a file, "
                              f"not a folder {_NOTHING}")
        problem = writable_folder(ancestor)
        if problem:
            raise OutputError(f"cannot create the output folder {given}: {ancestor} {problem}; "
                              f"choose another --out {_NOTHING}")
        return "new", None
    if os.path.ismount(real):
        raise OutputError(f"--out {given} is a mount point (a whole disk or file system); a run "
                          f"writes into a folder of its own: give e.g. --out "
                          f"{Path(given) / 'flexlab-out'} {_NOTHING}")
    st = real.stat()
    if hasattr(os, "geteuid") and st.st_uid != os.geteuid():
        raise OutputError(f"output folder {given} belongs to another user (uid {st.st_uid}); "
                          f"flexlab writes only into your own folders: choose another --out "
                          f"{_NOTHING}")
    problem = writable_folder(real)
    if problem:
        raise OutputError(f"output folder {given} {problem}; choose another --out {_NOTHING}")
    holder = None if locked_by_us else FolderLock(real, lock_name).holder()
    if holder is not None:
        pid, host = holder.get("pid") or "?", holder.get("host") or "?"
        raise OutputError(f"another flexlab run (pid {pid} on {host}, started "
                          f"{holder.get('started_utc') or '?'}) is writing into {given}; wait "
                          "for it to finish or choose another --out")
    ours = {lock_name, reserve_name}  # left by a killed run: not the user's
    entries = sorted(n for n in os.listdir(real) if n not in _IGNORED and n not in ours)
    if not entries:
        return "empty", None
    marker_path = real / marker_name
    if not marker_path.exists():
        raise OutputError(_foreign_message(given, entries, marker_name))
    marker = read_marker(marker_path)
    if marker is None or marker.get("kind") != "lab-run":
        raise OutputError(f"output folder {given} has a damaged or unknown flexlab marker "
                          f"({marker_name}); move the folder away or choose another --out "
                          f"{_NOTHING}")
    earlier = real / earlier_name
    made = any(str(e).split("/")[0] == earlier_name for e in marker.get("earlier_runs", []))
    if earlier.exists() and not made:
        raise OutputError(f"output folder {given} has a {earlier_name} entry that flexlab did "
                          f"not make; rename it or choose another --out {_NOTHING}")
    return ("interrupted result" if marker.get("state") == "running" else "earlier result",
            marker)


def _foreign_message(given: Path, entries: list[str], marker_name: str) -> str:
    if set(entries) <= _LEGACY and "results.json" in entries:
        return (f"output folder {given} holds an older flexlab result without the "
                f"{marker_name} marker that marks the folders flexlab may write into; move it "
                f"away or choose another --out {_NOTHING}")
    shown = ", ".join(entries[:5]) + (f" and {len(entries) - 5} more" if len(entries) > 5 else "")
    return (f"output folder {given} is not empty and holds no earlier flexlab results (no "
            f"{marker_name} marker; it has {shown}); choose another --out {_NOTHING}")


def free_bytes(path: Path) -> int:
    """Free space (bytes) on the disk that holds ``path`` or would hold it."""
    try:
        return int(shutil.disk_usage(_nearest_existing(path)).free)
    except OSError:
        return 0


def read_marker(path: Path) -> dict[str, Any] | None:
    """The content of a marker file, or None if it is missing or damaged."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and data.get("flexlab_output") == 1 else None


def stale_temporary_folders(path: Path) -> list[str]:
    """Notes about temporary folders that killed runs of flexlab 0.1.0 left beside ``path``.

    They may hold the data of that run, so they are reported, not deleted.
    """
    parent = path.parent
    if not parent.is_dir():
        return []
    name = re.escape(path.name)
    pattern = re.compile(rf"^\.{name}\.([A-Za-z0-9_]{{8}}\.part|old-\d+)$")
    notes = []
    try:
        entries = sorted(os.listdir(parent))
    except OSError:
        return []
    for entry in entries:
        p = parent / entry
        if pattern.match(entry) and p.is_dir() and not p.is_symlink():
            size = sum(f.stat().st_size for f in p.rglob("*") if f.is_file())
            notes.append(f"{p} ({size / 1e6:.1f} MB) is a temporary folder an interrupted "
                         "earlier run left; it may hold that run's data: look inside, then "
                         "move or delete it")
    return notes


def earlier_destination(earlier: Path, marker: dict[str, Any], *, interrupted: bool) -> Path:
    """``earlier/<start time of the earlier run, UTC>[-interrupted]`` (a new name)."""
    stamp = str(marker.get("started_utc") or "unknown-time").replace(":", "-")
    stamp = re.sub(r"[^0-9A-Za-z_.-]", "-", stamp.replace("+00-00", "Z"))
    stamp += "-interrupted" if interrupted else ""
    dest, n = earlier / stamp, 2
    while dest.exists():
        dest, n = earlier / f"{stamp}-{n}", n + 1
    return dest


def keep_earlier_result(root: Path, marker: dict[str, Any], keep: Path, *, marker_name: str,
                        earlier_name: str) -> list[str]:
    """Move the files an earlier result's marker lists (and its partial files) to ``keep``.

    Files the marker does not list stay where they are; folders left empty by the move
    are removed.  Returns the moved paths (relative to ``root``).

    Raises
    ------
    OSError
        A file could not be moved (those moved before stay in ``keep``).
    """
    listed = [str(f) for f in marker.get("files", []) if _relative_inside(f, earlier_name)]
    folders = {Path(f).parent for f in listed} | {Path(".")}
    partial = [(Path(d) / n).as_posix() for d in sorted(folders) if (root / d).is_dir()
               for n in os.listdir(root / d) if TEMP_FILE_PATTERN.match(n)]
    moved = []
    for rel in [*listed, *partial, marker_name]:
        src = root / rel
        if not src.is_file():
            continue
        dst = keep / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        os.replace(src, dst)
        moved.append(rel)
    for d in sorted(folders, key=lambda p: len(p.parts), reverse=True):
        if d != Path(".") and (root / d).is_dir() and not any((root / d).iterdir()):
            (root / d).rmdir()
    return moved


def _relative_inside(rel: str, earlier_name: str) -> bool:
    p = Path(rel)
    return not p.is_absolute() and ".." not in p.parts and p.parts[:1] != (earlier_name,)


def _nearest_existing(path: Path) -> Path:
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    return p
