"""Errors shared by the whole project."""


class ConfigError(ValueError):
    """A configuration file or parameter is missing, unreadable or has a bad value; the message names it."""
