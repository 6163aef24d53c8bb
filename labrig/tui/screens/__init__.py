"""One screen per area of the terminal UI: rig, record, calibrate, track, review (and help)."""
