"""Build core objects from checked node parameters (the ``ros__parameters`` of a node)."""

from __future__ import annotations

from dftc_ros.core.continuous import ContinuousGains, SampledContinuousFTSLaw
from dftc_ros.core.discrete import DiscreteFTSLaw, DiscreteGains
from dftc_ros.core.model import State, VehicleModel
from dftc_ros.core.params import check_settings
from dftc_ros.core.plant import Disturbance, LGVIPlant
from dftc_ros.core.trajectory import Trajectory, from_settings


def model_from(values: dict) -> VehicleModel:
    """The VehicleModel of a plant or controller parameter set."""
    return VehicleModel(values['mass'], values['dt'], values['gravity'])


def law_from(values: dict):
    """The law that an ``fts_controller`` parameter set selects (``scheme``)."""
    values = check_settings('fts_controller', values)
    model = model_from(values)
    if values['scheme'] == 'continuous':
        return SampledContinuousFTSLaw(
            model, ContinuousGains(values['P_r'], values['kappa_t'], values['p']),
            values['max_thrust'], values['max_tilt'])
    return DiscreteFTSLaw(
        model, DiscreteGains(values['P'], values['beta'], values['kappa'], values['p']),
        values['max_thrust'], values['max_tilt'])


def plant_from(values: dict) -> tuple[LGVIPlant, State]:
    """The LGVI plant and initial state of an ``lgvi_plant`` parameter set."""
    values = check_settings('lgvi_plant', values)
    disturbance = Disturbance(values['disturbance_force'], values['disturbance_amplitude'],
                              values['disturbance_frequency'])
    return (LGVIPlant(model_from(values), disturbance),
            State(values['initial_position'], values['initial_velocity']))


def trajectory_from(values: dict) -> Trajectory:
    """The trajectory of a ``trajectory_publisher`` parameter set."""
    return from_settings(check_settings('trajectory_publisher', values))
