"""The commands' messages: one logger, ``vreact``, written to stdout.

What a command reports as it goes (``[experiment] ...``, ``[pack] ...``, ``wrote FILE``)
goes through :func:`note` (INFO) and :func:`detail` (DEBUG); what it was asked for (a
table, a summary, JSON lines) is printed as it is. ``vreact -q CMD`` (or ``CMD -q``) keeps
warnings only, ``-v`` adds the details; progress bars (tqdm, on stderr) are unchanged, and
``--no-progress`` turns them off. From Python, ``vreact.log.set_verbosity(-1 | 0 | 1)``, or
configure the ``vreact`` logger as any other."""

from __future__ import annotations

import logging
import sys

LOGGER = logging.getLogger("vreact")
LEVELS = {-1: logging.WARNING, 0: logging.INFO, 1: logging.DEBUG}


class _Stdout(logging.Handler):
    """Writes to the ``sys.stdout`` of the moment (pytest's capture, a redirect)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            sys.stdout.write(self.format(record) + "\n")
            sys.stdout.flush()
        except BrokenPipeError:
            raise  # the reader went away (`| head`): vreact.cli ends quietly
        except Exception:  # noqa: BLE001 - logging must not raise
            self.handleError(record)


def _ready() -> logging.Logger:
    if not any(isinstance(h, _Stdout) for h in LOGGER.handlers):
        LOGGER.addHandler(_Stdout())
        LOGGER.propagate = False
        if LOGGER.level == logging.NOTSET:
            LOGGER.setLevel(logging.INFO)
    return LOGGER


def set_verbosity(v: int) -> None:
    """-1: warnings only (``-q``); 0: the usual messages; 1: details too (``-v``)."""
    _ready().setLevel(LEVELS[max(-1, min(1, int(v)))])


def note(msg: str) -> None:
    _ready().info(msg)


def detail(msg: str) -> None:
    _ready().debug(msg)


def warn(msg: str) -> None:
    _ready().warning(msg)
