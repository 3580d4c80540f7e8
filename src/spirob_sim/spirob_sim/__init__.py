"""MuJoCo simulator of SpiRob: MJCF from the description, scenarios, bag datasets, sim node, rendered camera."""
