hga_campaign_index:
  version: 1
  campaign: example
  log_time_base: sim
  segments:
  - name: cruise_start
    kind: cruise
    calibration_number: 0
    start_days_from_launch: 0.0
    end_days_from_launch: 19.0
    start_log_time_ns: 0
    end_log_time_ns: 1641600000000000
    message_count: 879
    topics:
      /clock: 129
      /diagnostics: 41
      /ground/agc/s_band: 24
      /ground/agc/x_band: 24
      /ground/calibration/correction: 0
      /ground/calibration/estimate: 1
      /ground/calibration/status: 120
      /ground/navigation: 13
      /parameter_events: 10
      /rosout: 32
      /spacecraft/aps/telemetry: 121
      /spacecraft/attitude/telemetry: 121
      /truth/aps: 121
      /truth/attitude: 121
      /truth/parameters: 1
    repeated_latched: {}
    closed: true
    sessions: 1
  - name: cal01_day019
    kind: pass
    calibration_number: 1
    start_days_from_launch: 19.0
    end_days_from_launch: 19.014351851851853
    start_log_time_ns: 1641601000000000
    end_log_time_ns: 1642840000000000
    message_count: 8199
    topics:
      /clock: 1240
      /diagnostics: 145
      /ground/agc/s_band: 248
      /ground/agc/x_band: 248
      /ground/calibration/correction: 1
      /ground/calibration/estimate: 8
      /ground/calibration/status: 1220
      /ground/navigation: 125
      /parameter_events: 0
      /rosout: 3
      /spacecraft/aps/telemetry: 1240
      /spacecraft/attitude/telemetry: 1240
      /truth/aps: 1240
      /truth/attitude: 1240
      /truth/parameters: 1
    repeated_latched:
      /ground/calibration/estimate: 1
      /ground/navigation: 1
      /truth/parameters: 1
    closed: true
    sessions: 1
  - name: cruise_day019_after_cal01
    kind: cruise
    calibration_number: 1
    start_days_from_launch: 19.01412037037037
    end_days_from_launch: 35.00001157407407
    start_log_time_ns: 1642840000000000
    end_log_time_ns: 3024001000000000
    message_count: 837
    topics:
      /clock: 123
      /diagnostics: 14
      /ground/agc/s_band: 24
      /ground/agc/x_band: 24
      /ground/calibration/correction: 1
      /ground/calibration/estimate: 2
      /ground/calibration/status: 141
      /ground/navigation: 14
      /parameter_events: 0
      /rosout: 2
      /spacecraft/aps/telemetry: 123
      /spacecraft/attitude/telemetry: 122
      /truth/aps: 123
      /truth/attitude: 122
      /truth/parameters: 2
    repeated_latched:
      /ground/calibration/correction: 1
      /ground/calibration/estimate: 1
      /ground/navigation: 1
      /truth/parameters: 1
    closed: true
    sessions: 1
  - name: cal02_day035
    kind: pass
    calibration_number: 2
    start_days_from_launch: 35.0
    end_days_from_launch: 35.01430555555555
    start_log_time_ns: 3024001000000000
    end_log_time_ns: 3025236000000000
    message_count: 8168
    topics:
      /clock: 1235
      /diagnostics: 143
      /ground/agc/s_band: 247
      /ground/agc/x_band: 247
      /ground/calibration/correction: 2
      /ground/calibration/estimate: 8
      /ground/calibration/status: 1220
      /ground/navigation: 124
      /parameter_events: 0
      /rosout: 3
      /spacecraft/aps/telemetry: 1234
      /spacecraft/attitude/telemetry: 1235
      /truth/aps: 1234
      /truth/attitude: 1235
      /truth/parameters: 1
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
    end_days_from_launch: 35.0152662037037
    start_log_time_ns: 3025236000000000
    end_log_time_ns: 3025319000000000
    message_count: 576
    topics:
      /clock: 83
      /diagnostics: 11
      /ground/agc/s_band: 17
      /ground/agc/x_band: 17
      /ground/calibration/correction: 1
      /ground/calibration/estimate: 1
      /ground/calibration/status: 100
      /ground/navigation: 9
      /parameter_events: 0
      /rosout: 0
      /spacecraft/aps/telemetry: 84
      /spacecraft/attitude/telemetry: 84
      /truth/aps: 84
      /truth/attitude: 84
      /truth/parameters: 1
    repeated_latched:
      /ground/calibration/correction: 1
      /ground/calibration/estimate: 1
      /ground/navigation: 1
      /truth/parameters: 1
    closed: true
    sessions: 1
