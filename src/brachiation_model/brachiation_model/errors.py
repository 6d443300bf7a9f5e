"""Typed exceptions of the brachiation robot model.

Every error raised on purpose by :mod:`brachiation_model` derives from :class:`ModelError`, so a
node can catch the whole family at once, log it, publish a status and keep running. The concrete
classes also derive from :class:`ValueError`, so generic callers that expect a ``ValueError`` for a
bad argument keep working.
"""

__all__ = ['ModelError', 'ModelParameterError', 'ModelInputError']


class ModelError(Exception):
    """Base class of every error raised deliberately by the model package."""


class ModelParameterError(ModelError, ValueError):
    """A physical parameter (mass, length, inertia, friction, gravity) is invalid.

    The message always names the offending field and its value.
    """


class ModelInputError(ModelError, ValueError):
    """A state, angle or input vector has the wrong shape or non-finite entries."""
