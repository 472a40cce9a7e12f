"""The simulator's exceptions, a branch of the repository's one root :class:`~lingp_mpc_ros.errors.LingpError`."""

from lingp_mpc_ros.errors import LingpError, ParameterError


class SimBridgeError(LingpError):
    """Root of every error raised on purpose by :mod:`sim_bridge`."""


class SimConfigError(SimBridgeError, ParameterError):
    """A simulator parameter is missing or out of range; the message names it."""
