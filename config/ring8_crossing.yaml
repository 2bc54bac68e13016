# Eight USVs onto a ring around the UAV (radius 6.53 m, neighbours 5 m apart), camera in the loop. They start on a
# ring of 14 m facing its centre, each a quarter turn from its slot, so that each path crosses its two neighbours'.
# Hull colours are the defaults for eight hulls.
# A ROS 2 params file: each node can also be started by hand with `--ros-args --params-file config/ring8_crossing.yaml`.
/bringup:
  ros__parameters:
    perception: camera       # camera | ideal
    band_m: 0.005            # headline convergence band (paper: +/-0.005 m); the camera reaches it too

/**:
  ros__parameters:
    use_sim_time: true
    n_usv: 8
    flight_plan.kind: sine   # the UAV's flight plan P_A = (t, sin t), for the sim and the planner
    flight_plan.amplitude_m: 1.0
    flight_plan.omega_radps: 1.0
    uav.r1: 0.1              # the UAV's tracking law (Eq. 10-11), for the sim and the planner
    uav.r2: 0.6
    uav.r3: 3.0
    uav.r4: 2.0
    formation.slots_m: [-6.533, 0.0, -4.619, -4.619, 0.0, -6.533, 4.619, -4.619,
                        6.533, 0.0, 4.619, 4.619, 0.0, 6.533, -4.619, 4.619]   # x, y of USV 1, 2, ... from the UAV
    formation.adjacency: [0, 1, 1, 0, 0, 0, 0, 0, 0,
                          0, 0, 0, 1, 0, 0, 0, 0, 0,
                          0, 0, 0, 0, 1, 0, 0, 0, 0,
                          0, 0, 0, 0, 0, 1, 0, 0, 0,
                          0, 0, 0, 0, 0, 0, 1, 0, 0,
                          0, 0, 0, 0, 0, 0, 0, 1, 0,
                          0, 0, 0, 0, 0, 0, 0, 0, 1,
                          0, 0, 0, 0, 0, 0, 0, 0, 0,
                          0, 0, 0, 0, 0, 0, 0, 0, 0]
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
    appearance.marker_rgb: [255, 255, 255]
    appearance.sea_rgb: [28, 72, 118]

/sim:
  ros__parameters:
    use_sim_time: false      # the sim publishes /clock
    step_s: 0.05
    duration_s: 59.0
    pacing: lockstep
    lockstep_timeout_s: 1.0   # wall time before an unanswered step is re-sent
    usv_initial_poses: [0.0, -14.0, 1.571,
                        9.899, -9.899, 2.356,
                        14.0, 0.0, 3.142,
                        9.899, 9.899, -2.356,
                        0.0, 14.0, -1.571,
                        -9.899, 9.899, -0.785,
                        -14.0, 0.0, 0.0,
                        -9.899, -9.899, 0.785]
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
