"""Calibration planning: predicted pointing knowledge of a schedule, and schedules that improve it (pure)."""
