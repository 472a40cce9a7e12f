"""The repository's root exception and its few specialisations."""


class LingpError(Exception):
    """Root of every error raised on purpose by :mod:`lingp_mpc_ros` and :mod:`sim_bridge`.

    Catching it catches the simulator's errors too (:class:`sim_bridge.errors.SimBridgeError`
    derives from it); tests/foundation/test_error_root.py checks every exception class.
    """


class ParameterError(LingpError, ValueError):
    """A parameter has a wrong name, type or value.

    The message names the parameter, the value received and what is allowed.
    """


class DataError(LingpError, ValueError):
    """Input data (a flight log, a bag, a sample set) is malformed or unusable."""
