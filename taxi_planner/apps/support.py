"""What both command lines share: one-line errors with exit codes, and writing JSON."""

import argparse
import json
from collections.abc import Mapping
from typing import NoReturn, TextIO

from ..errors import USER_ERRORS, InputError


def report(exc: BaseException, stream: TextIO) -> int:
    """Print the one-line message for a user and return the process exit code."""
    if isinstance(exc, USER_ERRORS):
        print(f"error: {exc}", file=stream)
        return exc.exit_code
    if isinstance(exc, TimeoutError):
        print(f"error: {exc}", file=stream)
        return 1
    print(f"error: internal error: {type(exc).__name__}: {exc}", file=stream)  # no traceback
    return 1


class OneLineArgumentParser(argparse.ArgumentParser):
    """argparse whose errors are InputErrors: one line and exit code 2, like all bad input."""

    def error(self, message: str) -> NoReturn:
        """The usage error as an InputError (argparse would print usage and exit)."""
        raise InputError(message)


def write_json(data: Mapping[str, object], target: str) -> None:
    """Write data as JSON to the file `target`, or to stdout for `-`."""
    text = json.dumps(data, indent=1)
    if target == "-":
        print(text)
        return
    try:
        with open(target, "w") as fh:
            fh.write(text)
    except OSError as exc:
        raise InputError(f"{target}: cannot write ({exc.strerror})") from None
