"""pysim: the pitch-plane plant simulator of a launch vehicle.

Modules: :mod:`pysim.vehicle` (vehicle data sets), :mod:`pysim.program`
(pitch program), :mod:`pysim.wind` (gust profiles), :mod:`pysim.sensors`
(sensor layer), :mod:`pysim.plant` (the LTV pitch plant of the seed paper).
"""

from pysim.errors import AlvapError, ConfigError, VehicleFileError
from pysim.vehicle import Vehicle, default_vehicle_path, load_vehicle

__all__ = [
    "AlvapError",
    "ConfigError",
    "Vehicle",
    "VehicleFileError",
    "default_vehicle_path",
    "load_vehicle",
]
