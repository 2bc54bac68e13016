"""The simulated world: UAV (Eq. 8-9) and USV (Eq. 6-7, or the Otter's dynamics) plants in the sea, the world's step
and the run core that paces it, the hawk-eye camera's renderer, and the sim, camera and ideal-sensor nodes."""
