"""dftc_ros: discrete-time finite-time-stable position tracking control for ROS 2 Jazzy."""

from importlib import metadata as _metadata

try:
    #: The version of package.xml (setup.py reads it from there).
    __version__ = _metadata.version('dftc_ros')
except _metadata.PackageNotFoundError:  # pragma: no cover - run from a source tree
    __version__ = '0+unknown'
