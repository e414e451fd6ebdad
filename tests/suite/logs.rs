//! MCAP log round trip (written by the log module's author).
