"""The simulators: a synthetic walking biped (LIPM), its truth, sensor clocks, TF, and its logs in every
input format (docs/ARCHITECTURE.md); `physics/` is the MuJoCo walking biped of the physics bench."""
