"""vsfs: the Virtual Slip Force Sensor for walking-biped logs."""

__version__ = "0.1.0"
