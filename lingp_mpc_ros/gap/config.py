"""Parameters of the gap diagnosis (``params/gap.yaml``, node ``gap_diagnosis``)."""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping, Optional

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.params import build_dataclass, node_params

_GROUND_Z = (("neural_swarm", 0.05), ("nanobench", 0.05), ("imrclab", 0.0), ("sim", 0.0), ("mcap", 0.0))


@dataclasses.dataclass(frozen=True)
class GapParams:
    """How the diagnosis prepares data, finds regions, selects effects. Defaults equal ``params/gap.yaml``.

    Attributes
    ----------
    min_thrust_fraction, max_contact_fraction
        Airborne filter: thrust above ``min_thrust_fraction * m g`` and z residual below
        ``max_contact_fraction * m g`` (a larger one is the ground holding the drone up).
    ground_z_m
        Ground-plane height (m) in each source's frame, as ``((source, z), ...)``.
    nominal_lag_sources
        Sources whose logged thrust is the static thrust model of the command: the nominal model
        passes it through the vehicle type's known motor lag (``motor_tau_s``, params/vehicles.yaml).
    split_block_s, test_fraction, seed
        Held-out split: time blocks of ``split_block_s`` (s), a seeded ``test_fraction`` of them held out.
    region_min_support, region_min_magnitude_g, region_min_z, max_regions, region_max_share
        A region is reported when it holds this many rows (and at most ``region_max_share`` of
        all rows), its median differs from the rest by this many gram-force and by this many
        robust standard errors; at most ``max_regions``.
    where_lowpass_s
        Window (s) of the centred moving average the region search runs on (0: the raw residual).
    structure_bins, structure_min_support
        Library-free additive model: bins per feature and minimum rows per bin.
    significant_gap_fraction, significant_gap_rms_g
        A gap is significant when the library-free model (or the library) explains at least
        this held-out fraction and the structured part has at least this RMS (gram-force).
    penalty_per_effect, min_effect_z, max_effects
        Forward selection: each added effect must raise the held-out explained fraction by
        ``penalty_per_effect`` and have a gain at least ``min_effect_z`` standard errors from 0.
    unexplained_verdict_fraction, partly_verdict_fraction
        If the unexplained share of the structured residual exceeds the first, say nothing
        explains it; above the second, "partly explained".
    consequence_horizon_s, consequence_quantile
        Effects are ranked by how much each cuts this quantile (over the held-out start rows) of
        the open-loop position error over this horizon (s; the controller's, 0.2-0.5 s).
    horizons_steps
        k of the k-step open-loop prediction errors.
    sim_rerun
        Re-run tracked flights in the simulator with the fitted effects (before/after), at
        the rates of params/timing.yaml.
    rerun_margin_s, rerun_min_span_s
        The re-run flies the span every drone is airborne, less this margin at each end (s);
        a shorter span than ``rerun_min_span_s`` (s) is skipped, with the reason in the report.
    rerun_physics_rate_hz
        Physics rate (Hz) of the re-run (a multiple of the control rate of params/timing.yaml).
    rerun_copy_spacing_m
        The re-runs fly as copies of the swarm in one simulation, this far apart along x (m).
    transfer_max_inflation
        On another flight, a gain below ``min_effect_z`` whose variance the effect's other gains inflate
        more than this factor is left out (:mod:`lingp_mpc_ros.gap.transfer`).
    """

    min_thrust_fraction: float = 0.5
    min_height_m: float = 0.01
    max_contact_fraction: float = 0.5
    ground_z_m: tuple = _GROUND_Z
    nominal_lag_sources: tuple = ("neural_swarm", "nanobench")
    split_block_s: float = 4.0
    test_fraction: float = 0.3
    seed: int = 0
    region_min_support: int = 40
    region_min_magnitude_g: float = 0.8
    region_min_z: float = 4.0
    max_regions: int = 12
    region_max_share: float = 0.7
    where_lowpass_s: float = 0.3
    structure_bins: int = 12
    structure_min_support: int = 30
    significant_gap_fraction: float = 0.05
    significant_gap_rms_g: float = 0.15
    penalty_per_effect: float = 0.02
    min_effect_z: float = 4.0
    max_effects: int = 3
    unexplained_verdict_fraction: float = 0.5
    partly_verdict_fraction: float = 0.2
    consequence_horizon_s: float = 0.3
    consequence_quantile: float = 0.99
    horizons_steps: tuple = (1, 10, 25)
    sim_rerun: bool = True
    rerun_margin_s: float = 1.0
    rerun_min_span_s: float = 2.0
    rerun_physics_rate_hz: float = 100.0
    rerun_copy_spacing_m: float = 100.0
    transfer_max_inflation: float = 2.0

    def __post_init__(self) -> None:
        if isinstance(self.ground_z_m, Mapping):
            object.__setattr__(self, "ground_z_m", tuple((str(k), float(v)) for k, v in self.ground_z_m.items()))
        object.__setattr__(self, "nominal_lag_sources", tuple(str(s) for s in self.nominal_lag_sources))
        if not 0.0 < self.test_fraction < 1.0:
            raise ParameterError(f"gap.test_fraction: got {self.test_fraction}, expected in (0, 1)")
        for name in ("split_block_s", "region_min_magnitude_g", "consequence_horizon_s", "region_max_share",
                     "rerun_physics_rate_hz", "rerun_copy_spacing_m",
                     "transfer_max_inflation"):
            if not float(getattr(self, name)) > 0:
                raise ParameterError(f"gap.{name}: got {getattr(self, name)}, expected > 0")
        for name in ("penalty_per_effect", "min_effect_z", "significant_gap_fraction", "significant_gap_rms_g",
                     "where_lowpass_s", "rerun_margin_s", "rerun_min_span_s"):
            if float(getattr(self, name)) < 0:
                raise ParameterError(f"gap.{name}: got {getattr(self, name)}, expected >= 0")
        if not self.horizons_steps or any(int(k) < 1 for k in self.horizons_steps):
            raise ParameterError(f"gap.horizons_steps: got {self.horizons_steps}, expected integers >= 1")
        if not 0.0 < self.consequence_quantile <= 1.0:
            raise ParameterError(f"gap.consequence_quantile: got {self.consequence_quantile}, expected in (0, 1]")
        if not 0.0 <= self.partly_verdict_fraction <= self.unexplained_verdict_fraction:
            raise ParameterError(f"gap.partly_verdict_fraction: got {self.partly_verdict_fraction}, expected in "
                                 f"[0, unexplained_verdict_fraction = {self.unexplained_verdict_fraction}]")
        if int(self.max_effects) < 1 or int(self.structure_bins) < 2:
            raise ParameterError("gap.max_effects must be >= 1 and gap.structure_bins >= 2")

    def ground_z_of(self, source: str) -> float:
        """Ground height (m) for a flight-data source; 0 for a source not listed."""
        return float(dict(self.ground_z_m).get(source, 0.0))


def load_gap_params(path: str = "gap.yaml", node_name: str = "gap_diagnosis",
                    overrides: Optional[Mapping[str, Any]] = None) -> GapParams:
    """Read :class:`GapParams` from a params file, with optional overrides."""
    block = dict(node_params(path, node_name))
    block.update(overrides or {})
    return build_dataclass(GapParams, block, f"{path}:/{node_name}")
