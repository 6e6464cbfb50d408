"""Exit codes of the ``hotspots`` command line (design.md 4) and the exceptions that map onto them.

0 success, 1 anything else (an internal error, or outputs of which some could not be made), 2 bad input
(config, arguments, unreadable or unwritable file), 3 a numerical failure the run could not recover from,
130 interrupted.  The library raises these; ``pipeline/cli.py`` alone turns them into messages and exit codes.
"""
EXIT_INPUT = 2
EXIT_NUMERICAL = 3


import numpy as np


class BadInput(Exception):
    """A user error (bad arguments, unreadable or unsuitable input files, unwritable output) that the CLI
    reports as ``error: <message>``, one line, and exit code 2.  The one user-error class of the library
    besides :class:`pipeline.config.ConfigError` (config errors, reported one line per key)."""


class NumericalFailure(RuntimeError):
    """A deterministic run left the admissible set, or too many realizations of an estimator failed
    (:func:`check_failed_fraction`): exit code 3 at the CLI."""


def check_failed_fraction(status, max_failed_fraction, what):
    """The failure rule of every estimator (physics.md 6.7): the runs with ``status`` != 0 are left out and
    counted; NumericalFailure when their fraction of the runs exceeds ``max_failed_fraction``
    (``monte_carlo.max_failed_fraction``), the message naming ``what`` (e.g. "realizations failed at sigma
    index 0"), the fraction and the status codes.  Returns the mask of the runs that did not fail."""
    status = np.asarray(status)
    failed = status != 0
    codes, counts = np.unique(status[failed], return_counts=True)
    check_failed_count(int(failed.sum()), status.size, max_failed_fraction, what,
                       f"; status codes {dict(zip(codes.tolist(), counts.tolist()))}")
    return ~failed


def check_failed_count(n_failed, n, max_failed_fraction, what, detail=""):
    """:func:`check_failed_fraction` from the counts: ``n_failed`` of ``n`` runs failed (``detail`` is
    appended to the message)."""
    frac = n_failed / n if n else 0.0
    if frac > max_failed_fraction:
        raise NumericalFailure(f"{n_failed} of {n} {what} ({frac:.1%} > monte_carlo.max_failed_fraction = "
                               f"{max_failed_fraction}){detail}")


class IncompleteOutput(Exception):
    """Some outputs of a verb were written, others failed unexpectedly (a bug or an unforeseen input): the
    written ones stay, and the CLI reports each failure as an ``error:`` line with its traceback, exit code 1.

    ``failures``: [(one-line message, traceback text)].
    """

    def __init__(self, failures):
        self.failures = list(failures)
        super().__init__("; ".join(msg for msg, _ in self.failures))
