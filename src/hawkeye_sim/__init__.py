"""Simulated world: UAV (Eq. 9) and USV (Eq. 6-7) plants, hawk-eye renderer, sim, camera and ideal-sensor nodes."""
