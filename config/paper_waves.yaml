# The paper scenario under random waves, camera in the loop (the paper's Fig. 14): paper.yaml plus the sea.*.
# A ROS 2 params file: each node can also be started by hand with `--ros-args --params-file config/paper_waves.yaml`.
/bringup:
  ros__parameters:
    perception: camera       # camera | ideal
    band_m: 0.005            # headline convergence band (paper: +/-0.005 m); the camera reaches it too

/**:
  ros__parameters:
    use_sim_time: true
    n_usv: 4
    flight_plan.kind: sine   # the UAV's flight plan P_A = (t, sin t), for the sim and the planner
    flight_plan.amplitude_m: 1.0
    flight_plan.omega_radps: 1.0
    uav.r1: 0.1              # the UAV's tracking law (Eq. 10-11), for the sim and the planner
    uav.r2: 0.6
    uav.r3: 3.0
    uav.r4: 2.0
    formation.slots_m: [-5.0, -5.0, -10.0, 10.0, -10.0, -10.0, -5.0, 5.0]
    formation.adjacency: [0, 1, 1, 0, 0,
                          0, 0, 1, 1, 0,
                          0, 1, 0, 0, 1,
                          0, 1, 0, 0, 1,
                          0, 0, 1, 1, 0]
    v_min_mps: 0.0
    v_max_mps: 1.5
    w_max_radps: 10.0
    lookahead_m: 0.1         # l of T (Eq. 7); see docs/design.md, "Readings of the paper's loose parts"
    camera.width_px: 512
    camera.height_px: 512
    camera.perspective_angle_deg: 100.0
    camera.near_m: 15.0
    camera.far_m: 35.0
    camera.gimbal_stabilised: true
    appearance.hull_rgb: [220, 40, 40, 40, 200, 60, 235, 205, 30, 210, 60, 210]
    appearance.marker_rgb: [255, 255, 255]
    appearance.sea_rgb: [28, 72, 118]
    # Random sea (the paper's Fig. 14 analogue): a JONSWAP sea drifts each USV with its surface orbital
    # velocity, rescaled to a 0.1 m/s amplitude for the kinematic plant (RMS |d| = 0.1 / sqrt(2) m/s).
    # Under /** so that the camera draws the same sea.
    sea.spectrum: jonswap
    sea.hs_m: 0.5
    sea.tp_s: 3.0
    sea.gamma: 3.3
    sea.direction_rad: 0.5
    sea.spread_rad: 0.5
    sea.components: 32
    sea.seed: 1
    sea.velocity_amplitude_mps: 0.1

/sim:
  ros__parameters:
    use_sim_time: false      # the sim publishes /clock
    step_s: 0.05
    duration_s: 60.0
    pacing: lockstep
    lockstep_timeout_s: 1.0   # wall time before an unanswered step is re-sent
    usv_initial_poses: [-20.0, -2.5, 0.0, -20.0, 7.5, 0.0, -20.0, -7.5, 0.0, -20.0, 2.5, 0.0]
    uav.altitude_m: 30.0

/planner:
  ros__parameters:
    apf.a: 0.5
    apf.b: 5.0
    apf.c: 0.15

/**/controller:
  ros__parameters:
    lambda1: 1.0
    lambda2: 3.0
    delta: 3.0
    alpha: 10.0
    omega: 50000.0
    r0: 2.0
    pi0: 1.0
    terminal_step_fraction: 0.5   # see docs/design.md, "The terminal term's step limit"

/camera:
  ros__parameters:
    wave_texture_contrast: 1.0   # the camera sees the waves: their slopes shade the water

/detector:
  ros__parameters:
    detector.local_sea: true     # unmix each hull against the sea around it
