from flexlab.plotting.render import FigureRenderer, PngCache
from flexlab.plotting.style import styled_figure


def _figure():
    fig, (ax,) = styled_figure()
    ax.plot([0, 1, 2], [0, 1, 0])
    return fig


def test_a_cached_png_is_kept_when_the_figure_is_drawn_in_a_worker(tmp_path):
    """Worker processes look the SVG up in the cache as the caller's process does: a
    figure drawn the same keeps the earlier PNG (here a marker standing for it)."""
    with FigureRenderer(None, workers=0) as renderer:
        first = renderer.submit(_figure(), name="f").result()
    cache = PngCache()
    cache.put(first.svg, first.dpi, b"earlier PNG")
    for workers in (0, 1):
        with FigureRenderer(tmp_path, workers=workers, cache=cache) as renderer:
            again = renderer.submit(_figure(), name="f").result()
        assert again.svg == first.svg
        assert again.png == b"earlier PNG"
        assert (tmp_path / "f.png").read_bytes() == b"earlier PNG"
