//! The ArduCopter-compatible MAVLink front end.
