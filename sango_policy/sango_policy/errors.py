"""User-facing errors of the policy package (bad model files, incompatible spaces)."""


class PolicyError(Exception):
    """A model or policy cannot be used; the message names the file and the reason."""
