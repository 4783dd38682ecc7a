"""Errors the core raises for users: each carries a one-line message that says where."""

import argparse


class InputError(ValueError):
    """Bad input: file, key, pose index or position s named in the message (exit code 2)."""


class InfeasibleError(RuntimeError):
    """A valid route that no plan can follow; the message is the diagnosis (exit code 3)."""


class VerificationError(RuntimeError):
    """The solver returned a plan that fails the independent checks; never published."""


EXIT_CODES = ((InputError, 2), (InfeasibleError, 3), (VerificationError, 4))


def report(exc: BaseException, stream) -> int:
    """Print the one-line message for a user and return the process exit code."""
    for kind, code in EXIT_CODES:
        if isinstance(exc, kind):
            print(f"error: {exc}", file=stream)
            return code
    if isinstance(exc, TimeoutError):
        print(f"error: {exc}", file=stream)
        return 1
    print(f"error: internal error: {type(exc).__name__}: {exc}", file=stream)  # no traceback
    return 1


class OneLineArgumentParser(argparse.ArgumentParser):
    """argparse whose errors are InputErrors: one line and exit code 2, like all bad input."""

    def error(self, message):
        raise InputError(message)
