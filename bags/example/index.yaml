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
    message_count: 762
    topics:
      /clock: 47
      /diagnostics: 33
      /ground/agc/s_band: 23
      /ground/agc/x_band: 23
      /ground/calibration/correction: 0
      /ground/calibration/estimate: 1
      /ground/calibration/status: 116
      /ground/navigation: 12
      /parameter_events: 14
      /rosout: 24
      /spacecraft/aps/telemetry: 117
      /spacecraft/attitude/telemetry: 117
      /truth/aps: 117
      /truth/attitude: 117
      /truth/parameters: 1
    repeated_latched: {}
    closed: true
    sessions: 1
  - name: cal01_day019
    kind: pass
    calibration_number: 1
    start_days_from_launch: 19.0
    end_days_from_launch: 34.99861111111111
    start_log_time_ns: 1641600000000000
    end_log_time_ns: 3023880000000000
    message_count: 8182
    topics:
      /clock: 1237
      /diagnostics: 143
      /ground/agc/s_band: 247
      /ground/agc/x_band: 247
      /ground/calibration/correction: 1
      /ground/calibration/estimate: 8
      /ground/calibration/status: 1220
      /ground/navigation: 126
      /parameter_events: 0
      /rosout: 4
      /spacecraft/aps/telemetry: 1237
      /spacecraft/attitude/telemetry: 1237
      /truth/aps: 1237
      /truth/attitude: 1237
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
    end_days_from_launch: 35.0
    start_log_time_ns: 3023880000000000
    end_log_time_ns: 3024000000000000
    message_count: 823
    topics:
      /clock: 121
      /diagnostics: 14
      /ground/agc/s_band: 24
      /ground/agc/x_band: 24
      /ground/calibration/correction: 1
      /ground/calibration/estimate: 2
      /ground/calibration/status: 137
      /ground/navigation: 13
      /parameter_events: 0
      /rosout: 1
      /spacecraft/aps/telemetry: 121
      /spacecraft/attitude/telemetry: 121
      /truth/aps: 121
      /truth/attitude: 121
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
    end_days_from_launch: 35.014398148148146
    start_log_time_ns: 3024000000000000
    end_log_time_ns: 3025244000000000
    message_count: 8217
    topics:
      /clock: 1243
      /diagnostics: 145
      /ground/agc/s_band: 249
      /ground/agc/x_band: 249
      /ground/calibration/correction: 2
      /ground/calibration/estimate: 8
      /ground/calibration/status: 1218
      /ground/navigation: 125
      /parameter_events: 0
      /rosout: 3
      /spacecraft/aps/telemetry: 1243
      /spacecraft/attitude/telemetry: 1244
      /truth/aps: 1243
      /truth/attitude: 1244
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
    start_days_from_launch: 35.01409722222222
    end_days_from_launch: 35.01537037037037
    start_log_time_ns: 3025244000000000
    end_log_time_ns: 3025328000000000
    message_count: 590
    topics:
      /clock: 85
      /diagnostics: 12
      /ground/agc/s_band: 16
      /ground/agc/x_band: 16
      /ground/calibration/correction: 1
      /ground/calibration/estimate: 1
      /ground/calibration/status: 111
      /ground/navigation: 9
      /parameter_events: 0
      /rosout: 0
      /spacecraft/aps/telemetry: 85
      /spacecraft/attitude/telemetry: 84
      /truth/aps: 85
      /truth/attitude: 84
      /truth/parameters: 1
    repeated_latched:
      /ground/calibration/correction: 1
      /ground/calibration/estimate: 1
      /ground/navigation: 1
      /truth/parameters: 1
    closed: true
    sessions: 1
