# Parameters of every node of the graph, for `ros2 run hga_pointing <exe>
# --ros-args --params-file share/hga_pointing/config/graph.yaml` on a normal
# ROS 2 install.  hga-campaign writes a file of the same form per campaign
# (bags/<campaign>/params.yaml) from hga_pointing/cli/orchestrator.py.
# World files: empty = the shipped config/*.yaml.
/**:
  ros__parameters:
    seed: 0
    truth_file: ""
    schedule_file: ""
    prior_file: ""
    models_file: ""
    mission_file: ""
mission_clock:
  ros__parameters:
    start_days_from_launch: 18.99861   # 120 s before calibration 1 (day 19)
    end_days_from_launch: 149.0
    step_s: 1.0
    speedup: 360.0
calibration:
  ros__parameters:
    short_points: 0                    # 0: the memo's full patterns
    short_dwell_s: 60.0
    max_calibrations: 0                # 0: the whole schedule
    state_file: "calibration_state.json"
    resume: true
