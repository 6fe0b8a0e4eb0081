recorder:
  ros__parameters:
    output_dir: /work/main/bags
    campaign: example
    exclude: /lockstep/*
mission_clock:
  ros__parameters:
    start_days_from_launch: 18.99861111111111
    end_days_from_launch: 149.0
    speedup: 60.0
    step_s: 1.0
    lockstep: true
    wait_for_nodes: navigation,attitude_control,aps_emulator,dss14_agc,calibration
navigation:
  ros__parameters:
    seed: 0
    lockstep: true
attitude_control:
  ros__parameters:
    seed: 0
    lockstep: true
aps_emulator:
  ros__parameters:
    seed: 0
    lockstep: true
dss14_agc:
  ros__parameters:
    seed: 0
    lockstep: true
calibration:
  ros__parameters:
    seed: 0
    lockstep: true
    short_points: 6
    short_dwell_s: 150.0
    max_calibrations: 2
    state_file: /work/main/bags/example/calibration_state.json
    resume: false
