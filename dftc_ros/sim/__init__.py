"""The ``dftc_sim`` program: runs scenarios offline (core only) or over ROS 2 topics."""

from dftc_ros.core.errors import DftcError


class RunFailedError(DftcError):
    """A run that did not complete (a node died, a time-out, an incomplete bag): exit code 1."""


class UsageError(DftcError):
    """A mistake on the command line or in a file: reported in one line, exit code 2."""
