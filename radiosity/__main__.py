import signal
import sys


def _starting(signum, frame):
    """SIGINT or SIGTERM while the command line is still being imported: nothing is written yet, so
    the run ends as an interrupted one (status 130), without a traceback."""
    sys.exit(130)


if __name__ == "__main__":  # not when a worker process of a local Dask cluster imports it
    for _sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(_sig, _starting)

from radiosity.cli import entry  # noqa: E402  (after the handlers: an interruption during the imports is one too)

if __name__ == "__main__":
    entry()
