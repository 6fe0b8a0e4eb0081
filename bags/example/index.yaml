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
    message_count: 881
    topics:
      /clock: 107
      /diagnostics: 65
      /ground/agc/s_band: 24
      /ground/agc/x_band: 24
      /ground/calibration/acquisition: 0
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
    end_days_from_launch: 19.014131944444443
    start_log_time_ns: 1641600000000000
    end_log_time_ns: 1642821000000000
    message_count: 8187
    topics:
      /clock: 1221
      /diagnostics: 236
      /ground/agc/s_band: 244
      /ground/agc/x_band: 244
      /ground/calibration/acquisition: 0
      /ground/calibration/correction: 1
      /ground/calibration/estimate: 8
      /ground/calibration/status: 1222
      /ground/navigation: 123
      /parameter_events: 0
      /rosout: 3
      /spacecraft/aps/telemetry: 1221
      /spacecraft/attitude/telemetry: 1221
      /truth/aps: 1221
      /truth/attitude: 1221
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
    start_days_from_launch: 19.01414351851852
    end_days_from_launch: 35.0
    start_log_time_ns: 1642822000000000
    end_log_time_ns: 3024000000000000
    message_count: 826
    topics:
      /clock: 123
      /diagnostics: 21
      /ground/agc/s_band: 24
      /ground/agc/x_band: 24
      /ground/calibration/acquisition: 0
      /ground/calibration/correction: 1
      /ground/calibration/estimate: 2
      /ground/calibration/status: 122
      /ground/navigation: 14
      /parameter_events: 0
      /rosout: 2
      /spacecraft/aps/telemetry: 123
      /spacecraft/attitude/telemetry: 123
      /truth/aps: 122
      /truth/attitude: 123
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
    end_days_from_launch: 35.014143518518516
    start_log_time_ns: 3024000000000000
    end_log_time_ns: 3025222000000000
    message_count: 8187
    topics:
      /clock: 1221
      /diagnostics: 234
      /ground/agc/s_band: 244
      /ground/agc/x_band: 244
      /ground/calibration/acquisition: 0
      /ground/calibration/correction: 2
      /ground/calibration/estimate: 8
      /ground/calibration/status: 1222
      /ground/navigation: 123
      /parameter_events: 0
      /rosout: 3
      /spacecraft/aps/telemetry: 1221
      /spacecraft/attitude/telemetry: 1221
      /truth/aps: 1222
      /truth/attitude: 1221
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
    start_days_from_launch: 35.014143518518516
    end_days_from_launch: 35.01475694444444
    start_log_time_ns: 3025222000000000
    end_log_time_ns: 3025275000000000
    message_count: 366
    topics:
      /clock: 54
      /diagnostics: 11
      /ground/agc/s_band: 11
      /ground/agc/x_band: 11
      /ground/calibration/acquisition: 0
      /ground/calibration/correction: 1
      /ground/calibration/estimate: 1
      /ground/calibration/status: 54
      /ground/navigation: 6
      /parameter_events: 0
      /rosout: 0
      /spacecraft/aps/telemetry: 54
      /spacecraft/attitude/telemetry: 54
      /truth/aps: 54
      /truth/attitude: 54
      /truth/parameters: 1
    repeated_latched:
      /ground/calibration/correction: 1
      /ground/calibration/estimate: 1
      /ground/navigation: 1
      /truth/parameters: 1
    closed: true
    sessions: 1
