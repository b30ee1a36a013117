"""Serving the studio page on a local port (``flexlab studio``).

Each browser tab that opens the page gets its own
:class:`~flexlab.interactive.page.StudioPage` (its own session and tuning log).
"""

from __future__ import annotations

import webbrowser
from collections.abc import Callable
from typing import Any

__all__ = ["make_server", "serve"]


def make_server(lab, *, port: int = 0, address: str = "127.0.0.1", params=None,
                log_path=None) -> Any:
    """A Bokeh server (not started) serving the studio of ``lab`` at ``/``.

    ``port=0`` picks a free port; ``server.port`` is the one it listens on.  Only
    connections from ``address`` (the local machine by default) are accepted.
    """
    import socket

    import panel as pn

    from flexlab.interactive.page import StudioPage

    if not port:  # a free port now, so that the page's websocket origin can name it
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
            sock.bind((address, 0))
            port = sock.getsockname()[1]

    def page():
        return StudioPage(lab, params=params, log_path=log_path)

    title = f"flexlab studio · {getattr(lab, 'title', lab)}"
    server = pn.io.server.get_server({"/": page}, port=port, address=address, show=False,
                                     start=False, title=title, verbose=False,
                                     websocket_origin=[f"{address}:{port}", f"localhost:{port}"])
    return server


def serve(lab, *, port: int = 0, address: str = "127.0.0.1", open_browser: bool = True,
          params=None, log_path=None, ready: Callable[[str], None] | None = None) -> None:
    """Serve the studio until Ctrl-C; ``ready(url)`` is called once it listens."""
    server = make_server(lab, port=port, address=address, params=params, log_path=log_path)
    url = f"http://{address}:{server.port}/"
    server.start()
    if ready is not None:
        ready(url)
    if open_browser:
        server.io_loop.add_callback(lambda: webbrowser.open(url))
    try:
        server.io_loop.start()
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
