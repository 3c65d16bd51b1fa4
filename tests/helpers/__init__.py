"""Python helpers for the SITL tests: start a real `sitl` process, talk to it with pymavlink."""
