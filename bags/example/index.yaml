hga_campaign_index:
  version: 1
  campaign: example
  log_time_base: sim
  segments:
  - name: cruise_start
    kind: cruise
    calibration_number: 0
    start_days_from_launch: 18.999282407407406
    end_days_from_launch: 19.001597222222223
    start_log_time_ns: 1641538000000000
    end_log_time_ns: 1641738000000000
    message_count: 511
    topics:
      /clock: 199
      /diagnostics: 12
      /ground/agc/s_band: 17
      /ground/agc/x_band: 17
      /ground/calibration/correction: 0
      /ground/calibration/estimate: 1
      /ground/calibration/status: 0
      /ground/navigation: 7
      /parameter_events: 7
      /rosout: 23
      /spacecraft/aps/telemetry: 63
      /spacecraft/attitude/telemetry: 63
      /truth/aps: 52
      /truth/attitude: 49
      /truth/parameters: 1
    repeated_latched: {}
    closed: true
    sessions: 1
  - name: cal01_day019
    kind: pass
    calibration_number: 1
    start_days_from_launch: 19.001574074074075
    end_days_from_launch: 19.01585648148148
    start_log_time_ns: 1641738000000000
    end_log_time_ns: 1642970000000000
    message_count: 8154
    topics:
      /clock: 1232
      /diagnostics: 145
      /ground/agc/s_band: 246
      /ground/agc/x_band: 246
      /ground/calibration/correction: 1
      /ground/calibration/estimate: 8
      /ground/calibration/status: 1221
      /ground/navigation: 124
      /parameter_events: 0
      /rosout: 2
      /spacecraft/aps/telemetry: 1232
      /spacecraft/attitude/telemetry: 1232
      /truth/aps: 1232
      /truth/attitude: 1232
      /truth/parameters: 1
    repeated_latched:
      /ground/calibration/estimate: 1
      /ground/navigation: 1
      /truth/parameters: 1
    closed: true
    sessions: 1
  - name: cal02_day019
    kind: pass
    calibration_number: 2
    start_days_from_launch: 19.015706018518518
    end_days_from_launch: 35.01428240740741
    start_log_time_ns: 1642970000000000
    end_log_time_ns: 3025234000000000
    message_count: 8987
    topics:
      /clock: 1356
      /diagnostics: 157
      /ground/agc/s_band: 271
      /ground/agc/x_band: 271
      /ground/calibration/correction: 2
      /ground/calibration/estimate: 9
      /ground/calibration/status: 1355
      /ground/navigation: 138
      /parameter_events: 0
      /rosout: 4
      /spacecraft/aps/telemetry: 1356
      /spacecraft/attitude/telemetry: 1355
      /truth/aps: 1356
      /truth/attitude: 1355
      /truth/parameters: 2
    repeated_latched:
      /ground/calibration/correction: 1
      /ground/calibration/estimate: 1
      /ground/navigation: 1
      /truth/parameters: 1
    closed: true
    sessions: 1
  - name: cruise_day035_after_cal02
    kind: cruise
    calibration_number: 2
    start_days_from_launch: 35.01412037037037
    end_days_from_launch: 35.015208333333334
    start_log_time_ns: 3025234000000000
    end_log_time_ns: 3025314000000000
    message_count: 550
    topics:
      /clock: 80
      /diagnostics: 11
      /ground/agc/s_band: 16
      /ground/agc/x_band: 16
      /ground/calibration/correction: 1
      /ground/calibration/estimate: 1
      /ground/calibration/status: 95
      /ground/navigation: 9
      /parameter_events: 0
      /rosout: 0
      /spacecraft/aps/telemetry: 80
      /spacecraft/attitude/telemetry: 80
      /truth/aps: 80
      /truth/attitude: 80
      /truth/parameters: 1
    repeated_latched:
      /ground/calibration/correction: 1
      /ground/calibration/estimate: 1
      /ground/navigation: 1
      /truth/parameters: 1
    closed: true
    sessions: 1
