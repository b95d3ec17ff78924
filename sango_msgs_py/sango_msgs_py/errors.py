"""The one error type of the message layer: a message that cannot be used, and why."""


class MessageError(ValueError):
    """A malformed message (NaN, wrong frame, empty, out of range); the text says why."""
