"""Exit codes of the ``hotspots`` command line (design.md 4) and the exceptions that map onto them.

0 success, 1 anything else (an internal error, or outputs of which some could not be made), 2 bad input
(config, arguments, unreadable or unwritable file), 3 a numerical failure the run could not recover from,
130 interrupted.  The library raises these; ``pipeline/cli.py`` alone turns them into messages and exit codes.
"""
EXIT_INPUT = 2
EXIT_NUMERICAL = 3


class BadInput(Exception):
    """A user error that is reported as one line and exit code 2."""


class NumericalFailure(RuntimeError):
    """A deterministic run left the admissible set (exit code 3 at the CLI)."""


class IncompleteOutput(Exception):
    """Some outputs of a verb were written, others failed unexpectedly (a bug or an unforeseen input): the
    written ones stay, and the CLI reports each failure as an ``error:`` line with its traceback, exit code 1.

    ``failures``: [(one-line message, traceback text)].
    """

    def __init__(self, failures):
        self.failures = list(failures)
        super().__init__("; ".join(msg for msg, _ in self.failures))
