"""Exceptions raised by the core when an input breaks a rule of the method."""


class DftcError(ValueError):
    """Base of every error the core raises for a bad value; a ``ValueError``."""


class InvalidParameterError(DftcError):
    """A gain, model constant or setting is outside its documented range."""


class InvalidStateError(DftcError):
    """A state or reference holds a non-finite or absurd value."""


class PreviewError(DftcError):
    """A reference preview is too short or not on the Δt grid."""
