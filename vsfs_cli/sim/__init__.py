"""The simulators: `physics/` is the MuJoCo walking biped (the LIPM one is vsfs_cli.simulate)."""
