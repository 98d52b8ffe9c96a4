"""The simulators: a synthetic walking biped (LIPM), its truth, sensor clocks, TF, and its logs in every
input format; `physics/` the MuJoCo walking biped with real contact (docs/ARCHITECTURE.md)."""
