"""The live view of a run in the browser (``dea sweep --live``, ``dea view RUN.h5``): a subscriber of the run,
served on 127.0.0.1 with a token by a process of its own, whose Stop button takes the path of Ctrl-C. Its
plotting library (uPlot) ships inside the package: it needs nothing more installed."""

from .envelope import Envelope
from .feed import LiveFeed
from .mirror import Mirror
from .server import LiveServer
from .view import LiveView, view_run

__all__ = ["Envelope", "LiveFeed", "LiveServer", "LiveView", "Mirror", "view_run"]
