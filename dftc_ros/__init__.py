"""dftc_ros: discrete-time finite-time-stable position tracking control for ROS 2 Jazzy."""


def __getattr__(name):
    # __version__ on demand: importing the package stays instant (a node's first Ctrl-C
    # window is its imports), and importlib.metadata is read only by who asks.
    if name == '__version__':
        from importlib import metadata
        try:
            return metadata.version('dftc_ros')       # package.xml's, through setup.py
        except metadata.PackageNotFoundError:      # pragma: no cover - a bare source tree
            return '0+unknown'
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
