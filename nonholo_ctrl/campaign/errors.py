"""The error of a campaign specification (shared by the spec and its start distributions)."""


class SpecError(ValueError):
    """A campaign specification that cannot run; the message is one line naming the bad entry."""
