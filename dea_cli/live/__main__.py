"""The live page's server process (``python -m dea_cli.live FD``): ``LiveView`` starts it, FD its socket."""

import sys
from multiprocessing.connection import Connection

from .server import serve

sys.exit(serve(Connection(int(sys.argv[1]))))
