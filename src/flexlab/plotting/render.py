"""Render a figure once to SVG (for the HTML and the PDF) and PNG (for ``figures/``).

A figure built with a layout engine (``layout="constrained"``) is laid out once and
then frozen, so that the second format does not pay for the layout again.

Examples
--------
>>> from flexlab.plotting.style import styled_figure
>>> fig, (ax,) = styled_figure()
>>> _ = ax.plot([0, 1], [0, 1])
>>> out = render_figure(fig, name="line")
>>> out.png[:4] == b"\\x89PNG" and out.svg.lstrip().startswith("<?xml")
True
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from pathlib import Path

from matplotlib.figure import Figure

from flexlab.plotting.style import PNG_DPI, figure_style


@dataclass(frozen=True)
class RenderedFigure:
    """A figure rendered to PNG bytes and SVG text, and where they were written.

    Attributes
    ----------
    name : str
        File stem (``fig3_validation_step``).
    png : bytes
        PNG at ``dpi``.
    svg : str
        The SVG document as matplotlib writes it.
    dpi : int
        Resolution of the PNG.
    width_in, height_in : float
        Size of the figure.
    png_path, svg_path : Path or None
        Files written, if a folder was given.
    """

    name: str
    png: bytes
    svg: str
    dpi: int
    width_in: float
    height_in: float
    png_path: Path | None = None
    svg_path: Path | None = None

    def to_dict(self) -> dict[str, object]:
        """Name, size and files (not the image data)."""
        return {"name": self.name, "dpi": self.dpi, "width_in": self.width_in,
                "height_in": self.height_in,
                "png": None if self.png_path is None else str(self.png_path),
                "svg": None if self.svg_path is None else str(self.svg_path)}


def freeze_layout(fig: Figure) -> None:
    """Run ``fig``'s layout engine once, then keep the positions it found."""
    if fig.get_layout_engine() is None:
        return
    with figure_style():
        fig.draw_without_rendering()
    fig.set_layout_engine("none")


class PngCache:
    """PNG files of earlier renders by the hash of their SVG: a figure whose SVG is the same
    is the same figure, so its PNG need not be drawn again.

    The SVG is deterministic (``svg.hashsalt``, no date), so rebuilding a report from the
    same data finds every figure here (:meth:`from_folder` reads a report's ``figures/``).

    Examples
    --------
    >>> cache = PngCache()
    >>> cache.put("<svg/>", 200, b"\\x89PNG...")
    >>> cache.get("<svg/>", 200)
    b'\\x89PNG...'
    """

    def __init__(self) -> None:
        self._found: dict[str, bytes | Path] = {}

    @staticmethod
    def key(svg: str, dpi: int) -> str:
        """The cache key of an SVG at a PNG resolution."""
        import hashlib

        return hashlib.sha256(f"{dpi}\n{svg}".encode()).hexdigest()

    @classmethod
    def from_folder(cls, folder: str | os.PathLike, *, dpi: int = PNG_DPI) -> PngCache:
        """The PNG files of ``folder`` next to an SVG of the same stem (none if missing)."""
        cache = cls()
        folder = Path(folder)
        if folder.is_dir():
            for svg in folder.glob("*.svg"):
                png = svg.with_suffix(".png")
                if png.is_file():
                    cache._found[cls.key(svg.read_text(encoding="utf-8"), dpi)] = png
        return cache

    def get(self, svg: str, dpi: int) -> bytes | None:
        """The PNG of ``svg`` at ``dpi``, or ``None``."""
        hit = self._found.get(self.key(svg, dpi))
        if isinstance(hit, Path):
            try:
                hit = hit.read_bytes()
            except OSError:
                return None
        return hit

    def put(self, svg: str, dpi: int, png: bytes) -> None:
        """Remember ``png`` as the PNG of ``svg`` at ``dpi``."""
        self._found[self.key(svg, dpi)] = png

    def __len__(self) -> int:
        return len(self._found)


def render_figure(fig: Figure, *, name: str, folder: str | os.PathLike | None = None,
                  dpi: int = PNG_DPI, cache: PngCache | None = None) -> RenderedFigure:
    """Render ``fig`` to SVG and PNG (and write ``folder/name.png``, ``.svg``).

    Parameters
    ----------
    fig : Figure
    name : str
        File stem.
    folder : path, optional
        Where to write the two files (nothing is written without it).
    dpi : int
        PNG resolution (default :data:`~flexlab.plotting.style.PNG_DPI`).
    cache : PngCache, optional
        Earlier renders: a figure whose SVG is found there keeps its PNG (not drawn again).

    Returns
    -------
    RenderedFigure
    """
    freeze_layout(fig)
    with figure_style():
        sbuf = io.StringIO()
        fig.savefig(sbuf, format="svg", metadata={"Date": None, "Creator": None})
        svg = sbuf.getvalue()
        png = cache.get(svg, dpi) if cache is not None else None
        if png is None:
            buf = io.BytesIO()
            # zlib level 1: a sixth of the drawing time saved for files about 15 % larger
            fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None},
                        pil_kwargs={"compress_level": 1})
            png = buf.getvalue()
            if cache is not None:
                cache.put(svg, dpi, png)
    png_path = svg_path = None
    if folder is not None:
        folder = Path(folder)
        png_path, svg_path = folder / f"{name}.png", folder / f"{name}.svg"
        png_path.write_bytes(png)
        svg_path.write_text(svg, encoding="utf-8")
    w, h = fig.get_size_inches()
    return RenderedFigure(name=name, png=png, svg=svg, dpi=dpi, width_in=float(w),
                          height_in=float(h), png_path=png_path, svg_path=svg_path)


def _render_pickled(data: bytes, name: str, folder: str | None, dpi: int,
                    cache: PngCache | None = None) -> RenderedFigure:
    """Worker side of :class:`FigureRenderer`: unpickle a figure and render it (a PNG found
    in ``cache`` by the figure's SVG is kept, not drawn again)."""
    import pickle

    return render_figure(pickle.loads(data), name=name, folder=folder, dpi=dpi, cache=cache)


class PendingFigure:
    """A figure being rendered: :meth:`result` waits for its :class:`RenderedFigure`."""

    def __init__(self, name: str, future=None, done: RenderedFigure | None = None) -> None:
        self.name = name
        self._future = future
        self._done = done

    def result(self) -> RenderedFigure:
        """The rendered figure (waits for the worker if needed)."""
        if self._done is None:
            self._done = self._future.result()
            self._future = None
        return self._done

    @property
    def svg(self) -> str:
        """The SVG text (waits)."""
        return self.result().svg

    @property
    def png(self) -> bytes:
        """The PNG bytes (waits)."""
        return self.result().png


def default_workers() -> int:
    """Worker processes worth using: 2 where processes fork cheaply (Linux), else 0."""
    import multiprocessing as mp

    cores = os.cpu_count() or 1
    return min(2, cores) if cores > 1 and "fork" in mp.get_all_start_methods() else 0


class FigureRenderer:
    """Render figures to PNG and SVG, in worker processes when that pays.

    Building a figure (its artists) stays in the caller; the drawing, which is most of
    the cost, goes to ``workers`` forked processes (the figure travels pickled, a few
    milliseconds). With ``workers=0``, or if a figure cannot be pickled, it is drawn
    in this process, and ``cache`` (:class:`PngCache`) spares the PNG of a figure drawn
    before. Use as a context manager, or call :meth:`close`.

    Examples
    --------
    >>> from flexlab.plotting.style import styled_figure
    >>> with FigureRenderer(None, workers=0) as renderer:
    ...     fig, (ax,) = styled_figure()
    ...     pending = renderer.submit(fig, name="empty")
    >>> pending.result().name
    'empty'
    """

    def __init__(self, folder: str | os.PathLike | None, *, workers: int | None = None,
                 dpi: int = PNG_DPI, cache: PngCache | None = None) -> None:
        self.folder = None if folder is None else str(folder)
        self.dpi = dpi
        self.cache = cache
        self.workers = default_workers() if workers is None else int(workers)
        self._pool = None
        self._pending: list[PendingFigure] = []

    def _executor(self):
        if self._pool is None and self.workers > 0:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            self._pool = ProcessPoolExecutor(self.workers, mp_context=mp.get_context("fork"))
        return self._pool

    def submit(self, fig: Figure, *, name: str) -> PendingFigure:
        """Start rendering ``fig`` as ``name``; returns at once (or after, when serial)."""
        import pickle

        pool = self._executor()
        if pool is not None:
            freeze_layout(fig)
            try:
                data = pickle.dumps(fig)
            except Exception:  # an artist that does not pickle: draw it here
                data = None
            if data is not None:
                pending = PendingFigure(name, pool.submit(_render_pickled, data, name,
                                                          self.folder, self.dpi, self.cache))
                self._pending.append(pending)
                return pending
        pending = PendingFigure(name, done=render_figure(fig, name=name, folder=self.folder,
                                                         dpi=self.dpi, cache=self.cache))
        self._pending.append(pending)
        return pending

    def wait(self) -> list[RenderedFigure]:
        """Wait for every figure submitted so far; returns them in order."""
        return [p.result() for p in self._pending]

    def close(self) -> None:
        """Wait for the figures and stop the workers."""
        try:
            self.wait()
        finally:
            if self._pool is not None:
                self._pool.shutdown()
                self._pool = None

    def __enter__(self) -> FigureRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
