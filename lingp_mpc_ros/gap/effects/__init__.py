"""The library of candidate effects, each a parametric force model of its own.

None of them reads the simulator's effect code: the forms here are chosen independently,
so the diagnosis must find effects whose true form it does not know exactly.
"""

from lingp_mpc_ros.gap.effects.base import CandidateEffect, FittedEffect, autocorrelation_inflation
from lingp_mpc_ros.gap.effects.bias import ConstantBias
from lingp_mpc_ros.gap.effects.body_drag import BodyDrag
from lingp_mpc_ros.gap.effects.downwash import Downwash
from lingp_mpc_ros.gap.effects.ground_effect import GroundEffect
from lingp_mpc_ros.gap.effects.mass_offset import MassOffset
from lingp_mpc_ros.gap.effects.mocap_latency import MocapLatency
from lingp_mpc_ros.gap.effects.motor_lag import MotorLag
from lingp_mpc_ros.gap.effects.rotor_drag import RotorDrag
from lingp_mpc_ros.gap.effects.thrust_scale import ThrustScale


def default_library() -> tuple[CandidateEffect, ...]:
    """One instance of every candidate effect, in report order."""
    return (Downwash(), GroundEffect(), RotorDrag(), BodyDrag(), MotorLag(), ThrustScale(), MassOffset(), ConstantBias(),
            MocapLatency())


__all__ = ["CandidateEffect", "FittedEffect", "autocorrelation_inflation", "default_library", "BodyDrag", "ConstantBias",
           "Downwash", "GroundEffect", "MassOffset", "MocapLatency", "MotorLag", "RotorDrag", "ThrustScale"]
