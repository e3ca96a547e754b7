"""HES: an open heavy-duty vehicle CO2 simulator (the model of the Korean HES paper).

    import hes
    result = hes.simulate()                      # embedded default truck and demonstration cycle
    result = hes.simulate("truck.json", "k-whvc.csv", payload_fraction=0.5)
    result.summary["co2_g_per_km"], result.phases["urban"], result.steps  # dict, dict, DataFrame
"""
from ._core import InputError, version
from .api import Result, default_cycle_text, default_vehicle_text, load_cycle, load_vehicle, simulate
from . import cycles, road_loads
from .certification import Certificate, certify

__version__ = version()
__all__ = ["InputError", "Result", "simulate", "load_vehicle", "load_cycle", "default_vehicle_text",
           "default_cycle_text", "__version__"]
from .api import PreparedVehicle, prepare  # noqa: E402  (batch entry: one prepared vehicle, many runs)

__all__ += ["prepare", "PreparedVehicle"]
__all__ += ["certify", "Certificate", "cycles", "road_loads"]
from .batch_runs import batch, sweep  # noqa: E402
from .validation import validate  # noqa: E402

__all__ += ["batch", "sweep", "validate"]
