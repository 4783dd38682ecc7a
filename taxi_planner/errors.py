"""Errors the core raises for users: each carries a one-line message that says where, its
kind (the batch's error_kind) and the process exit code of the command-line tools."""


class InputError(ValueError):
    """Bad input: file, key, pose index or position s named in the message (exit code 2)."""

    kind, exit_code = "input", 2


class InfeasibleError(RuntimeError):
    """A valid route that no plan can follow; the message is the diagnosis (exit code 3)."""

    kind, exit_code = "infeasible", 3


class VerificationError(RuntimeError):
    """The solver returned a plan that fails the independent checks; never published."""

    kind, exit_code = "verification", 4


USER_ERRORS = (InputError, InfeasibleError, VerificationError)  # anything else is internal
