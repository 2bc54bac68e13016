# Harsh: the Otter's dynamics (Fossen 3-DOF, thrusters, autopilot), a physical random sea and a turning current, and
# an imperfect camera; the formation's outer loop set for a hull that turns at most ~0.3 rad/s and cannot move
# sideways. See docs/experiments/harsh.md.
# A ROS 2 params file: each node can also be started by hand with `--ros-args --params-file config/harsh.yaml`.
/bringup:
  ros__parameters:
    perception: camera       # camera | ideal
    band_m: 0.1              # headline convergence band: the goal set for this scenario

/**:
  ros__parameters:
    use_sim_time: true
    n_usv: 4
    # The UAV's flight plan P_A = (t, A sin(omega t)), for the sim and the planner: gentler than the paper's
    # (t, sin t), whose 1 m turn radius is below the Otter's ~3.3 m: 1 / (A omega^2) = 8 m, 0.1 rad/s at 1 m/s.
    flight_plan.kind: sine
    flight_plan.amplitude_m: 2.5
    flight_plan.omega_radps: 0.2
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
    v_min_mps: -0.5          # the Otter backs up (66.7 N astern per propeller) rather than turning round
    v_max_mps: 1.5
    w_max_radps: 0.3         # the Otter's steady turn rate at full differential thrust (test_fossen)
    lookahead_m: 1.0         # l of T (Eq. 7): ahead of the hull's pivot point (0.45 u ahead of the centre)
    camera.width_px: 512
    camera.height_px: 512
    camera.perspective_angle_deg: 100.0
    camera.near_m: 15.0
    camera.far_m: 35.0
    camera.gimbal_stabilised: true
    appearance.hull_rgb: [220, 40, 40, 40, 200, 60, 235, 205, 30, 210, 60, 210]
    appearance.marker_rgb: [255, 255, 255]
    appearance.sea_rgb: [28, 72, 118]
    # A physical sea, for the sim and the camera alike: the hulls ride the waves' orbital motion (RMS 0.19 m/s at
    # the surface; the first-order wave force) and move relative to it and the current, take the second-order
    # drift force, and the camera sees the waves' slopes.
    sea.spectrum: jonswap
    sea.hs_m: 0.3
    sea.tp_s: 3.0
    sea.gamma: 3.3
    sea.direction_rad: 0.5
    sea.spread_rad: 0.5
    sea.components: 32
    sea.seed: 1
    sea.current_mps: [0.1, 0.05]
    sea.current_variation_mps: 0.05
    sea.current_period_s: 120.0

/sim:
  ros__parameters:
    use_sim_time: false      # the sim publishes /clock
    step_s: 0.05
    duration_s: 90.0         # the formation passes under the footbridge at 33-41 s; 50 s to hold after
    pacing: lockstep
    lockstep_timeout_s: 1.0   # wall time before an unanswered step is re-sent
    usv_initial_poses: [-20.0, -2.5, 0.0, -20.0, 7.5, 0.0, -20.0, -7.5, 0.0, -20.0, 2.5, 0.0]
    uav.altitude_m: 30.0
    uav.model: rigid_body    # the quadrotor of Eq. (8) (PX4 X500 parameters), under its cascaded controller
    usv_dynamics: fossen     # fossen.* keep the Otter's parameters (hawkeye_sim/fossen.py)

/planner:
  ros__parameters:
    apf.a: 0.5
    apf.b: 5.0
    apf.c: 0.15
    crab_time_constant_s: 1.0   # put the hull centre, not the look-ahead point, on the slot while crabbing
    feedforward_lead_s: 0.4     # the Otter's surge lag (63 % of a speed step in 0.41 s)

/**/controller:
  ros__parameters:
    lambda1: 1.0
    lambda2: 3.0
    delta: 3.0
    alpha: 10.0
    omega: 50000.0
    r0: 0.5                  # reaching gains below the autopilot's ~3 rad/s surge bandwidth
    pi0: 0.5
    terminal_step_fraction: 0.02  # the terminal term's gain at most 0.4 1/s near E = 0: the hull lags
    predict_horizon_s: 5.0   # sail on dead reckoning while unseen (under the footbridge), for at most 5 s
    wave_filter.peak_period_s: 3.7   # the period the hulls meet: T_p = 3 s waves overtaking them at 1 m/s
    wave_filter.wave_noise: 1.0
    wave_filter.bias_noise: 0.5
    wave_filter.command_lag_s: 0.4        # the Otter's surge lag, so the filter tells its answer from the waves
    wave_filter.surge_compensation: 0.8   # take 80 % of the waves' motion along the heading off the speed command
    wave_filter.compensation_lead_s: 0.5  # predicted this far ahead: about the hull's lag

/camera:
  ros__parameters:
    light_gain_rgb: [0.8, 0.7, 0.55]    # a warm, dim light (late afternoon)
    light_variation: 0.1                # +/-10 % over light_period_s (clouds)
    light_period_s: 30.0
    noise_std_dn: 2.0                   # sensor noise, rgb8 units
    gimbal_jitter_rad: 0.0002           # residual roll/pitch of the gimbal (commercial gimbals: +/-0.01 deg)
    wave_texture_contrast: 1.0          # the sea's slopes shade the water
    sun_azimuth_rad: -1.5708            # sun in the south, 57 deg up: its glitter 19 m south of nadir
    sun_elevation_rad: 1.0
    glint_peak_dn: 1000.0               # glints saturate to white
    glint_roughness: 0.05
    exposure_s: 0.01                    # motion blur over a 10 ms exposure
    occluder_polygon_m: [30.0, -30.0, 32.0, -30.0, 32.0, 30.0, 30.0, 30.0]   # a 2 m footbridge deck across the path
    occluder_height_m: 4.0

/detector:
  ros__parameters:
    detector.local_sea: true            # unmix against the sea around each hull (waves shade it)
    detector.reject_glint: true
    detector.min_area_ratio: 0.9        # a partly hidden hull is reported missing, not misplaced
