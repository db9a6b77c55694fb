"""Co-simulation master for the free-flying dual-arm space robot FMUs (fmpy based)."""

from cosim.fmu import FmuInstance, load_fmu
from cosim.paths import fmu_path

__all__ = ["FmuInstance", "fmu_path", "load_fmu"]
__version__ = "0.1.0"
