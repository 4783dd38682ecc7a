"""Errors the core raises for users: each carries a one-line message that says where."""


class InputError(ValueError):
    """Bad input: file, key, pose index or position s named in the message (exit code 2)."""


class InfeasibleError(RuntimeError):
    """A valid route that no plan can follow; the message is the diagnosis (exit code 3)."""


class VerificationError(RuntimeError):
    """The solver returned a plan that fails the independent checks; never published."""

