"""A node's runtime failure, as both node CLIs report it (``python -m emulator``, ``python -m controller``).

Once the bus is open, an exception from the node's loop (or from the plant behind it) ends the run
like this: the frame log is flushed and closed first (no recorded frame is lost), then one line
``error: <what> failed ...: <reason>`` goes to stderr (the traceback too with ``--debug``), the
``--summary`` file is written with an ``error`` field, an ``error`` event goes to the status channel
(:mod:`common.status`), and the exit code is 1.
"""

from __future__ import annotations

import json
import sys
import traceback
from pathlib import Path
from typing import Any

import can

from .status import StatusWriter

__all__ = ["EXIT_FAILURE", "close_log", "one_line", "report_failure"]

#: Exit code of a runtime failure.
EXIT_FAILURE = 1


def one_line(exc: BaseException) -> str:
    """The exception's text on one line (lines joined by `` | ``; its type when it has no text)."""
    text = " | ".join(line.strip() for line in str(exc).splitlines() if line.strip())
    return text or type(exc).__name__


def close_log(listener: can.Listener | None, failure: Exception | None) -> Exception | None:
    """Stop the log writer (flushes and closes its file); returns the run's failure, which is the
    writer's own when the run had none (e.g. the disk filled up)."""
    if listener is None:
        return failure
    try:
        listener.stop()
    except Exception as exc:
        return failure or exc
    return failure


def report_failure(
    message: str,
    exc: BaseException,
    *,
    status: StatusWriter,
    debug: bool = False,
    summary_file: str | None = None,
    summary: dict[str, Any] | None = None,
) -> int:
    """Report a runtime failure (see the module docstring); returns :data:`EXIT_FAILURE`.

    :param message: one line naming what failed and why (without ``error:``).
    :param summary: what the node knows of its run; written to ``summary_file`` with ``error`` added.
    """
    sys.stderr.write(f"error: {message}\n")
    if debug:
        traceback.print_exception(exc, file=sys.stderr)
    sys.stderr.flush()
    if summary_file:
        doc = {**(summary or {}), "error": message}
        try:
            Path(summary_file).write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
        except OSError as write_exc:
            sys.stderr.write(f"error: --summary {summary_file}: cannot write it: {write_exc.strerror}\n")
    status.emit("error", message=message, exit_code=EXIT_FAILURE)
    status.close()
    return EXIT_FAILURE
